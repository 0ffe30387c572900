"""Build a study's report: ``results/<study>/report.html`` and ``report.pdf`` in one pass.

Each figure is drawn once, saved as PNG for the page and as a PDF page, then
dropped, so memory stays flat however large the study.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image

from pipeline import storage as _storage
from pipeline.report.analysis import map_pairs, plan_panels, representative_runs
from pipeline.report.data import StudyData, load_study_data
from pipeline.report.figures import history_figures, sweep_figures
from pipeline.report.html import HtmlFigure, Section, encode_png, render_html
from pipeline.report.labels import pretty_name
from pipeline.report.maps import map_figures
from pipeline.report.pdf import PdfReport
from pipeline.report.style import RC_PARAMS, ReportFigure
from pipeline.report.tables import (
    axis_stats_tables,
    best_runs_table,
    failed_runs_table,
    grid_table,
    provenance_rows,
)

HTML_NAME = "report.html"
PDF_NAME = "report.pdf"


@dataclass(frozen=True)
class ReportOutput:
    """What :func:`build_report` wrote."""

    html: Path
    pdf: Path
    n_figures: int
    n_pdf_pages: int


def resolve_study_dir(study: str | Path, results_root: str | Path = "results") -> Path:
    """A results directory from a study name (under ``results_root``) or a directory path."""
    candidate = Path(study)
    if candidate.is_dir() and (candidate / "summary.parquet").exists():
        return candidate
    finder = getattr(_storage, "study_dir", None)
    if finder is not None:
        return Path(finder(results_root, str(study)))
    return Path(results_root) / str(study)


def build_report(study: str | Path, results_root: str | Path = "results") -> ReportOutput:
    """Write ``report.html`` and ``report.pdf`` into the study's results directory.

    Parameters
    ----------
    study
        Study name (its results are ``results_root/<study>/``) or a results directory.
    results_root
        Folder holding every study's results.

    Raises
    ------
    ResultsCorruptedError
        If the results are missing or unreadable.
    """
    directory = resolve_study_dir(study, results_root)
    with matplotlib.rc_context(RC_PARAMS):  # type: ignore[arg-type]
        data = load_study_data(directory)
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


def _maps(data: StudyData) -> tuple[str, Iterator[ReportFigure]]:
    pairs = map_pairs(data)
    if data.ok.empty:
        return "No run finished, so there is no stability map.", iter(())
    if not pairs:
        return (
            "The study varies fewer than two numeric axes, so there is no stability map.",
            iter(()),
        )
    source = "named in the study file" if data.maps else "every pair of varied numeric axes"
    words = [
        f"Maps over {len(pairs)} axis pair(s), {source}: stick-slip severity, mean ROP, "
        "ROP standard deviation and regime. The stick-slip boundary is the edge between "
        "runs whose regime is stick-slip and the others."
    ]
    for x, y in pairs:
        described = plan_panels(data, x, y).describe()
        if described:
            words.append(f"{pretty_name(x)} × {pretty_name(y)}: {described}")

    def figures() -> Iterator[ReportFigure]:
        for index, (x, y) in enumerate(pairs):
            yield from map_figures(data, x, y, index)

    return " ".join(words), figures()


def _histories(data: StudyData) -> tuple[str, Iterator[ReportFigure]]:
    picks = representative_runs(data)
    if not data.has_timeseries:
        return (
            "This study stored no time series (turned off in the study file), so no time "
            "histories are shown.",
            iter(()),
        )
    if not picks:
        return "No run finished, so there is no time history to show.", iter(())
    histories = data.timeseries([p.run_id for p in picks])
    stored = set(histories["run_id"].astype(str)) if len(histories) else set()
    missing = [p.run_id for p in picks if p.run_id not in stored]
    intro = (
        "Bit and top-drive speed, torques, WOB and ROP of representative runs: "
        + "; ".join(f"{', '.join(p.roles)}: run {p.run_id}" for p in picks)
        + "."
    )
    if missing:
        intro += f" No stored time series for run(s) {', '.join(missing)}."
    return intro, history_figures(data, picks, histories)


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
    html_path = data.directory / HTML_NAME
    pdf_path = data.directory / PDF_NAME
    pdf_tmp = pdf_path.with_name(pdf_path.name + ".tmp")
    grid = grid_table(data)
    sections = [
        Section(
            "grid",
            "Grid",
            f"{len(data.axes)} varied axis/axes and {len(data.fixed)} fixed parameter(s).",
            tables=[grid],
        )
    ]
    counts = overview["counts"]
    with PdfReport(pdf_tmp, overview["title"]) as pdf:
        pdf.add_text_page(
            overview["title"],
            [
                ("", overview["description"]),
                ("Run", f"Ran {overview['ran']}. Report built {overview['built']}."),
                (
                    "Runs",
                    f"{counts['total']} runs: {counts['ok']} finished, {counts['failed']} failed.",
                ),
                *(("Note", note) for note in notes),
            ],
        )
        pdf.add_table(grid, "Grid")
        number = 0
        for section_id, title, (intro, figures) in (
            ("maps", "Stability maps", _maps(data)),
            ("sweeps", "Sweeps", _sweeps(data)),
            ("histories", "Time histories", _histories(data)),
        ):
            section = Section(section_id, title, intro)
            pdf.add_text_page(title, [("", intro)])
            for fig in figures:
                number += 1
                section.figures.append(_render(fig, number, pdf))
            sections.append(section)
        best = best_runs_table(data)
        failed = failed_runs_table(data)
        stats = axis_stats_tables(data)
        sections.append(Section("best-runs", "Best runs", tables=[best]))
        sections.append(
            Section(
                "failed-runs",
                "Failed runs",
                "" if failed.rows else "No run failed.",
                tables=[failed] if failed.rows else [],
            )
        )
        sections.append(Section("axis-stats", "Summary by axis value", tables=stats))
        for section_title, tables in (
            (best.title, [best]),
            ("Failed runs", [failed] if failed.rows else []),
            ("Summary by axis value", stats),
        ):
            for table in tables:
                pdf.add_table(table, section_title)
        provenance = provenance_rows(data)
        pdf.add_text_page("Provenance", [("", "\n".join(f"{k}: {v}" for k, v in provenance))])
        n_pages = pdf.pages
    pdf_tmp.replace(pdf_path)
    render_html(
        html_path,
        sections,
        provenance=provenance,
        study_text=data.study_text,
        notes=notes,
        **overview,
    )
    return ReportOutput(html_path, pdf_path, number, n_pages)


def _sweeps(data: StudyData) -> tuple[str, Iterator[ReportFigure]]:
    axes = data.numeric_axes()
    if not axes:
        return "The study varies no numeric axis, so there is no sweep.", iter(())
    if data.ok.empty:
        return "No run finished, so there is no sweep.", iter(())
    names = ", ".join(pretty_name(a) for a in axes)
    return (
        f"Metrics against each varied numeric axis ({names}), "
        f"one line per combination of the other axes (at most 8 shown; the caption says "
        f"which).",
        sweep_figures(data),
    )
