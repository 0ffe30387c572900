"""Build a study's report: ``results/<study>/report.html`` and ``report.pdf`` in one pass.

Each figure is drawn once, saved as PNG for the page and as a PDF page, then
dropped, so memory stays flat however large the study. The PDF runs: title page,
contents (with page numbers), grid, figures by section, tables, provenance.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from datetime import datetime
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image

from pipeline import storage as _storage
from pipeline.report.data import StudyData, load_study_data
from pipeline.report.html import HtmlFigure, Section, encode_png, render_html
from pipeline.report.pdf import PdfReport, table_pages, text_pages
from pipeline.report.plan import figure_sections
from pipeline.report.study_pages import study_pages
from pipeline.report.style import RC_PARAMS, ReportFigure
from pipeline.report.tables import (
    Table,
    axis_stats_tables,
    best_runs_table,
    failed_runs_table,
    grid_table,
    provenance_rows,
)


@dataclass(frozen=True)
class ReportOutput:
    """What :func:`build_report` wrote."""

    html: Path
    pdf: Path
    n_figures: int
    n_pdf_pages: int


def resolve_study_dir(study: str | Path, results_root: str | Path = "results") -> Path:
    """A results directory from a study name (under ``results_root``) or a directory path.

    The same resolution as ``pipeline query`` (:func:`pipeline.storage.find_results`).
    """
    return _storage.find_results(str(study), Path(results_root))


def build_report(
    study: str | Path,
    results_root: str | Path = "results",
    *,
    natural_frequencies: Mapping[str, Sequence[float]] | None = None,
) -> ReportOutput:
    """Write ``report.html`` and ``report.pdf`` into the study's results directory.

    Parameters
    ----------
    study
        Study name (its results are ``results_root/<study>/``) or a results directory.
    results_root
        Folder holding every study's results.
    natural_frequencies
        ``{"axial": [...], "torsional": [...]}`` [rad/s] of the reference point, marked
        on frequency axes (:func:`pipeline.api.build_report` passes them).

    Raises
    ------
    ResultsCorruptedError
        If the results are missing or unreadable.
    """
    directory = resolve_study_dir(study, results_root)
    with matplotlib.rc_context(RC_PARAMS):  # type: ignore[arg-type]
        data = load_study_data(directory)
        if natural_frequencies:
            modes = {k: tuple(float(w) for w in v) for k, v in natural_frequencies.items()}
            data = replace(data, natural_frequencies=modes)
        return _build(data)


def _meta(manifest: dict[str, Any], *keys: str) -> str:
    """The first of ``keys`` present in the manifest (dotted keys look into nested dicts)."""
    for key in keys:
        value: Any = manifest
        for part in key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        if value not in (None, ""):
            return str(value)
    return "unknown"


def _overview(data: StudyData) -> dict[str, Any]:
    m = data.manifest
    started = _meta(m, "started_utc", "started")
    finished = _meta(m, "finished_utc", "finished")
    version = _meta(m, "package_version", "version")
    commit = _meta(m, "git_commit", "commit")[:12]
    if m.get("git_dirty"):
        commit += ", with uncommitted changes"
    ran = f"from {started} to {finished} with pipeline {version} (git {commit})"
    state = m.get("state")
    notes = []
    if state not in (None, "finished"):
        notes.append(
            f"The last invocation of the study ended in state '{state}'; "
            "the results may be incomplete."
        )
    counts = {
        "total": len(data.summary),
        "ok": int((data.summary["status"] == "ok").sum()),
        "failed": int((data.summary["status"] != "ok").sum()),
    }
    return {
        "title": f"Study report: {data.name}",
        "description": data.description,
        "ran": ran,
        "counts": counts,
        "state_notes": notes,
        "built": datetime.now().astimezone().isoformat(timespec="seconds"),
    }


def _png(fig: ReportFigure) -> tuple[bytes, tuple[int, int]]:
    """The figure's plots as PNG, without the (empty) caption strip."""
    canvas = FigureCanvasAgg(fig.figure)
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba())
    # The layout just found holds for the PDF page too (positions are page fractions):
    # freezing it saves a second constrained-layout pass, the dearest step.
    fig.figure.set_layout_engine("none")
    cut = int(round(fig.body.bbox.y0))  # display coordinates count from the bottom
    pixels = pixels[: pixels.shape[0] - cut]
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="png")
    return buffer.getvalue(), (pixels.shape[1], pixels.shape[0])


def _render(fig: ReportFigure, number: int, pdf: PdfReport) -> HtmlFigure:
    png, size = _png(fig)
    pdf.add_report_figure(fig, f"Figure {number}. {fig.title}. {fig.caption}")
    return encode_png(png, number, fig.id, fig.title, fig.caption, size)


def _build(data: StudyData) -> ReportOutput:
    overview = _overview(data)
    notes = [*overview.pop("state_notes"), *data.notes]
    html_path, pdf_path = _storage.report_paths(data.directory)
    pages = study_pages(data)  # optimization and sensitivity studies have pages of their own
    grid = pages.grid if pages else grid_table(data)
    grid_intro = f"{len(data.axes)} varied axis/axes and {len(data.fixed)} fixed parameter(s)."
    grid_intro = pages.grid_intro if pages else grid_intro
    figure_parts = pages.figures if pages else figure_sections(data)
    failed = failed_runs_table(data)
    table_parts: list[tuple[str, str, str, list[Table]]] = (
        pages.tables
        if pages
        else [
            ("best-runs", "Best runs", "", [best_runs_table(data)]),
            (
                "failed-runs",
                "Failed runs",
                "" if failed.rows else "No run failed.",
                [failed] if failed.rows else [],
            ),
            ("axis-stats", "Summary by axis value", "", axis_stats_tables(data)),
        ]
    )
    provenance = provenance_rows(data)
    counts = overview["counts"]
    title_blocks = [
        ("", overview["description"]),
        ("Run", f"Ran {overview['ran']}. Report built {overview['built']}."),
        ("Runs", f"{counts['total']} runs: {counts['ok']} finished, {counts['failed']} failed."),
        *(("Note", note) for note in notes),
    ]
    parts = (grid, grid_intro, figure_parts, table_parts, provenance)
    n_lead = text_pages(title_blocks) + 1
    contents = _contents(*parts, first_page=n_lead + 1)
    if text_pages(contents) > 1:  # a long contents pushes every page number on
        contents = _contents(*parts, first_page=n_lead + text_pages(contents))
    with PdfReport(pdf_path, overview["title"]) as pdf:
        pdf.add_text_page(overview["title"], title_blocks)
        pdf.add_text_page("Contents", contents)
        pdf.add_table(grid, "Grid")
        sections = [Section("grid", "Grid", grid_intro, tables=[grid])]
        number = 0
        for part in figure_parts:
            section = Section(part.id, part.title, part.intro)
            for make in part.makers:
                number += 1
                section.figures.append(_render(make(), number, pdf))
            sections.append(section)
        for id_, title, intro, tables in table_parts:
            sections.append(Section(id_, title, intro, tables=tables))
            for table in tables:
                pdf.add_table(table, title)
        pdf.add_text_page("Provenance", _provenance_blocks(provenance))
        n_pages = pdf.pages
    render_html(
        html_path,
        sections,
        provenance=provenance,
        study_text=data.study_text,
        notes=notes,
        **overview,
    )
    return ReportOutput(html_path, pdf_path, number, n_pages)


def _contents(
    grid: Table,
    grid_intro: str,
    figure_parts: list[Any],
    table_parts: list[tuple[str, str, str, list[Table]]],
    provenance: list[tuple[str, str]],
    first_page: int,
) -> list[tuple[str, str]]:
    """Contents blocks with the PDF pages of each section, the grid starting at ``first_page``."""
    blocks: list[tuple[str, str]] = []
    page = first_page

    def entry(title: str, n_pages: int, intro: str) -> None:
        nonlocal page
        where = f"page {page}" if n_pages == 1 else f"pages {page}–{page + n_pages - 1}"
        blocks.append((f"{title} — {where}" if n_pages else title, intro))
        page += n_pages

    entry("Grid", table_pages(grid), grid_intro)
    for part in figure_parts:
        entry(part.title, len(part.makers), part.intro)
    for _id, title, intro, tables in table_parts:
        entry(title, sum(table_pages(t) for t in tables), intro)
    entry(
        "Provenance",
        text_pages(_provenance_blocks(provenance)),
        "Manifest of the last invocation and the summary's provenance.",
    )
    return blocks


def _provenance_blocks(provenance: list[tuple[str, str]]) -> list[tuple[str, str]]:
    return [("", "\n".join(f"{k}: {v}" for k, v in provenance))]
