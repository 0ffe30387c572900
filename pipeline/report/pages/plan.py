"""Which figures each section of the report holds, decided before any is drawn.

A section lists *makers* (callables that build one figure each), so the report
knows its page count up front (for the PDF's contents) and draws one figure at a
time (memory stays flat however large the study).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pandas as pd

from pipeline.report.data.choices import (
    MIN_MAP_VALUES,
    Representative,
    map_pairs,
    plan_panels,
    representative_runs,
    sweep_axes,
    sweep_slices,
)
from pipeline.report.data.results import StudyData
from pipeline.report.figures.bifurcation import bifurcation_figure, is_sweep
from pipeline.report.figures.boundaries import boundary_figure, linear_section_parts
from pipeline.report.figures.histories import history_figure, history_id
from pipeline.report.figures.maps import constant_metrics, map_figure, map_metrics
from pipeline.report.figures.style import ReportFigure
from pipeline.report.figures.sweeps import compared_runs_figure, sweep_figure
from pipeline.report.figures.tradeoff import VIBRATIONS, has_tradeoff, tradeoff_figure
from pipeline.report.words.labels import (
    counted,
    format_number,
    one_or_many,
    pretty_name,
    with_unit,
)

Maker = Callable[[], ReportFigure]


@dataclass(frozen=True)
class FigureSection:
    """A section of figures: its anchor, heading, opening paragraph and figure makers."""

    id: str
    title: str
    intro: str
    makers: tuple[Maker, ...]
    #: Per maker: whether its figure needs a PDF page of its own (small multiples);
    #: the others go two to a sheet. Empty: none does.
    full_page: tuple[bool, ...] = ()
    #: (run id, figure id) of the time histories this section shows: where a click on an
    #: interactive map's cell goes.
    anchors: tuple[tuple[str, str], ...] = ()

    def page_flags(self) -> list[bool]:
        """:attr:`full_page` for every maker."""
        return list(self.full_page) or [False] * len(self.makers)


def figure_sections(data: StudyData) -> list[FigureSection]:
    """The maps, trade-off, stability, sweeps and time-history sections, in order."""
    extra = [s for s in (_linear(data), _bifurcation(data)) if s is not None]
    return [_maps(data), _tradeoff(data), *extra, _sweeps(data), _histories(data)]


def _tradeoff(data: StudyData) -> FigureSection:
    title = "Trade-off: ROP against vibration"
    shown = [v for v in VIBRATIONS if has_tradeoff(data, v)]
    if not shown:
        intro = "Fewer than three finished runs have both mean ROP and severity: no trade-off."
        return FigureSection("tradeoff", title, intro, ())
    intro = (
        "Every finished run by its mean ROP against the torsional vibration (stick-slip "
        "severity) and the axial one (ROP spread); each Pareto front joins the believable "
        "runs that no other beats on both."
    )
    makers = tuple((lambda v=v, k=k: tradeoff_figure(data, k, v)) for k, v in enumerate(shown))
    return FigureSection("tradeoff", title, intro, makers)


def _linear(data: StudyData) -> FigureSection | None:
    intro, entries = linear_section_parts(data)
    if not entries:
        return None
    makers = tuple(_boundary_maker(data, entry, i) for i, entry in enumerate(entries))
    return FigureSection("linear", "Linear stability boundary", intro, makers)


def _boundary_maker(data: StudyData, entry: dict[str, object], index: int) -> Maker:
    return lambda: boundary_figure(data, entry, index)


def _bifurcation(data: StudyData) -> FigureSection | None:
    if not is_sweep(data):
        return None
    intro = (
        "The study sweeps one parameter up and back down, each run starting from the previous "
        "run's end; where the two branches differ the drilling is bistable."
    )
    return FigureSection(
        "bifurcation", "Bifurcation diagram", intro, (lambda: bifurcation_figure(data, 0),)
    )


def _map_maker(data: StudyData, x: str, y: str, index: int, metric: str) -> Maker:
    return lambda: map_figure(data, x, y, index, metric)


def _maps(data: StudyData) -> FigureSection:
    title = "Stability maps"
    pairs = map_pairs(data)
    if data.ok.empty:
        return FigureSection("maps", title, "No run finished, so there is no stability map.", ())
    if not pairs:
        intro = (
            f"The study varies fewer than two numeric axes with {MIN_MAP_VALUES} or more values "
            "each, so there is no stability map."
        )
        return FigureSection("maps", title, intro, ())
    source = "named in the study file" if data.maps else "every pair of varied numeric axes"
    words = [
        f"Maps over {counted(len(pairs), 'axis pair')}, {source}: stick-slip severity, mean ROP, "
        "ROP standard deviation and regime. Black-and-white lines are regime boundaries: "
        "edges between neighbouring runs of different regime."
    ]
    for metric, value in constant_metrics(data).items():
        words.append(
            f"{pretty_name(metric)} is {with_unit(format_number(value), metric)} in every "
            "finished run: no map."
        )
    for x, y in pairs:
        described = plan_panels(data, x, y).describe()
        if described:
            words.append(f"{pretty_name(x)} × {pretty_name(y)}: {described}")
    jobs = [(index, x, y, m) for index, (x, y) in enumerate(pairs) for m in map_metrics(data)]
    makers = tuple(_map_maker(data, x, y, index, m) for index, x, y, m in jobs)
    full = tuple(len(plan_panels(data, x, y).combos) > 1 for _i, x, y, _m in jobs)
    return FigureSection("maps", title, " ".join(words), makers, full)


def _sweep_maker(data: StudyData, axis: str, index: int, where: dict[str, Any]) -> Maker:
    return lambda: sweep_figure(data, axis, index, where)


def _sweeps(data: StudyData) -> FigureSection:
    axes = sweep_axes(data)
    if data.ok.empty:
        return FigureSection("sweeps", "Sweeps", "No run finished, so there is no sweep.", ())
    if not axes:
        intro = (
            "No varied numeric axis has three or more values, so instead of sweeps and maps "
            "the finished runs are compared side by side."
        )
        return FigureSection(
            "sweeps", "Runs compared", intro, (lambda: compared_runs_figure(data, 0),)
        )
    names = ", ".join(pretty_name(a) for a in axes)
    intro = (
        f"Metrics against each varied numeric axis ({names}), one line per combination of "
        "the other axes (at most 8 shown; the caption says which)."
    )
    jobs = [(axis, where) for axis in axes for where in sweep_slices(data, axis)]
    if len(jobs) > len(axes):
        intro += (
            " Where the other axes' combinations are too many for one figure, each figure "
            "holds some of them (its title says which) and its lines are one factor's values."
        )
    makers = tuple(_sweep_maker(data, axis, i, where) for i, (axis, where) in enumerate(jobs))
    return FigureSection("sweeps", "Sweeps", intro, makers)


def _history_maker(data: StudyData, pick: Representative, rows: pd.DataFrame, i: int) -> Maker:
    return lambda: history_figure(data, pick, rows, i)


def _histories(data: StudyData) -> FigureSection:
    title = "Time histories"
    if not data.has_timeseries:
        intro = (
            "This study stored no time series (turned off in the study file), so no time "
            "histories are shown."
        )
        return FigureSection("histories", title, intro, ())
    picks = representative_runs(data)
    if not picks:
        return FigureSection("histories", title, "No run finished, so no history is shown.", ())
    histories = data.timeseries([p.run_id for p in picks])
    ids = histories["run_id"].astype(str)
    intro = (
        "Bit and top-drive speed, torques, WOB and ROP of representative runs: "
        + "; ".join(f"{', '.join(p.roles)}: run {p.run_id}" for p in picks)
        + "."
    )
    missing = [p.run_id for p in picks if not (ids == p.run_id).any()]
    if missing:
        runs = one_or_many(len(missing), "run", "runs")
        intro += f" No stored time series for {runs} {', '.join(missing)}."
    shown = [(i, pick) for i, pick in enumerate(picks) if pick.run_id not in missing]
    makers = tuple(
        _history_maker(data, pick, histories[ids == pick.run_id], i) for i, pick in shown
    )
    anchors = tuple((pick.run_id, history_id(i)) for i, pick in shown)
    return FigureSection("histories", title, intro, makers, anchors=anchors)
