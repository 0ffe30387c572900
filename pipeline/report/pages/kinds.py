"""The pages of studies that are not grids: optimization, global sensitivity, stability.

Their points are continuous (hundreds of distinct values per parameter), so the grid
report's maps, sweeps and per-value tables do not apply; these pages replace them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pipeline.report.data.results import StudyData
from pipeline.report.pages.optimize import optimize_findings, optimize_pages
from pipeline.report.pages.plan import FigureSection
from pipeline.report.pages.sensitivity import sensitivity_findings, sensitivity_pages
from pipeline.report.pages.stability import stability_pages
from pipeline.report.words.labels import counted, format_number, one_or_many, pretty_name, unit_of
from pipeline.report.words.tables import Table, cell_text, failed_runs_table
from pipeline.study.types import StudySpec


@dataclass(frozen=True)
class StudyPages:
    """What replaces the grid report's grid table, figure sections and table parts."""

    grid: Table
    grid_intro: str
    figures: list[FigureSection]
    tables: list[tuple[str, str, str, list[Table]]]
    findings: list[str] = field(default_factory=list)  #: sentences for the Findings page


def _grid(ranges: dict[str, tuple[float, float]], data: StudyData, what: str) -> Table:
    rows = [
        (name, pretty_name(name), unit_of(name) or "–", what,
         f"{format_number(low)} – {format_number(high)}")
        for name, (low, high) in ranges.items()
    ]  # fmt: skip
    for name, value in data.fixed.items():
        if name not in ranges:
            rows.append((name, pretty_name(name), unit_of(name) or "–", "fixed", cell_text(value)))
    return Table(
        "grid-table",
        "Parameters",
        f"Each {what} parameter and its range, then the parameters the study fixes.",
        ("parameter", "name", "unit", "count", "values"),
        ("Parameter", "Name", "Unit", "Kind", "Range or value"),
        tuple(rows),
    )


#: What a kind's pages give: figure sections, table parts, findings, parameter table, intro.
_Parts = tuple[list[Any], list[Any], list[str], Table, str]


def _stability(data: StudyData, spec: StudySpec) -> _Parts:
    figures, tables = stability_pages(data, spec)
    ranges = {
        a: (float(min(v)), float(max(v))) for a, v in spec.axes.items() if not isinstance(v[0], str)
    }
    intro = f"{counted(len(ranges), 'parameter')} varied; every point linearized, none simulated."
    return figures, tables, [], _grid(ranges, data, "varied"), intro


def _optimize(data: StudyData, spec: StudySpec) -> _Parts:
    assert spec.optimize is not None
    figures, tables = optimize_pages(data, spec.optimize)
    n = len(spec.optimize.variables)
    intro = f"{counted(n, 'variable')} searched within {one_or_many(n, 'its', 'their')} bounds."
    grid = _grid(spec.optimize.variables, data, "variable")
    return figures, tables, optimize_findings(data, spec.optimize), grid, intro


def _sensitivity(data: StudyData, spec: StudySpec) -> _Parts:
    assert spec.sensitivity is not None
    figures, tables = sensitivity_pages(data, spec)
    n = len(spec.sensitivity.ranges)
    intro = f"{counted(n, 'parameter')} sampled over {one_or_many(n, 'its range', 'their ranges')}."
    grid = _grid(spec.sensitivity.ranges, data, "sampled")
    return figures, tables, sensitivity_findings(data, spec), grid, intro


#: The pages each kind of study (:data:`pipeline.study.kinds.KINDS`) adds in place of the
#: grid report's maps, sweeps and per-value tables; None: the grid report itself.
KIND_PAGES: dict[str, Callable[[StudyData, StudySpec], _Parts] | None] = {
    "grid": None,
    "sweep": None,
    "stability": _stability,
    "optimize": _optimize,
    "sensitivity": _sensitivity,
}


def study_pages(data: StudyData) -> StudyPages | None:
    """The pages of a study whose kind has its own (:data:`KIND_PAGES`); None for any other."""
    spec = data.spec
    pages = None if spec is None else KIND_PAGES[spec.kind]
    if spec is None or pages is None:
        return None
    failed = failed_runs_table(data)
    failed_part = ("failed-runs", "Failed runs", "" if failed.rows else "No run failed.",
                   [failed] if failed.rows else [])  # fmt: skip
    figures, tables, findings, grid, intro = pages(data, spec)
    return StudyPages(
        grid=grid,
        grid_intro=intro,
        figures=[FigureSection(*part) for part in figures],
        tables=[*tables, failed_part],
        findings=findings,
    )
