"""Build a study's report: ``results/<study>/report.html`` and ``report.pdf`` in one pass.

Figures are drawn in worker processes (:mod:`pipeline.report.output.render`) while this
process lays out and writes the text and table pages (:mod:`pipeline.report.output.text_pdf`),
then draws the figures left.
The PDF runs: title page, contents (with page numbers), grid, figures by section
(two to a sheet where they fit), tables, provenance.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from datetime import datetime
from pathlib import Path
from typing import Any

import matplotlib

from pipeline import storage as _storage
from pipeline.report.data.results import StudyData, load_study_data, shown_value
from pipeline.report.figures.bifurcation import band_table, is_sweep
from pipeline.report.figures.style import RC_PARAMS
from pipeline.report.output.html import Section, encode_png, render_html
from pipeline.report.output.interactive import PLOTLY_JS, copy_plotly, interactive_maps
from pipeline.report.output.pdf import (
    PageRef,
    assemble,
    pair_count,
    pair_figures,
    table_page,
    table_pages,
    text_page,
    text_pages,
)
from pipeline.report.output.render import FigureRendering, long_lived_frozen
from pipeline.report.output.text_pdf import write_pdf
from pipeline.report.pages.kinds import study_pages
from pipeline.report.pages.plan import figure_sections
from pipeline.report.words.findings import study_findings
from pipeline.report.words.glossary import glossary_table
from pipeline.report.words.headline import report_headline
from pipeline.report.words.labels import counted, display_factor
from pipeline.report.words.tables import (
    Table,
    axis_stats_tables,
    best_runs_table,
    failed_runs_table,
    grid_table,
    provenance_rows,
)

FINDINGS_INTRO = (
    "What the runs show, computed from the summary: regime boundaries along each axis "
    "through the reference point, where each regime occurs over the whole map (and under "
    "each of the study's other conditions), the reference point itself, the best run under "
    "the study's objective, and the runs whose numbers cannot be believed."
)
GLOSSARY_INTRO = (
    "What each metric and flag in this report means, and the thresholds and limits that "
    "decide a run's regime, whether it is believed and whether it may be recommended."
)
#: ``progress(done, total, title)``: called as each figure is drawn.
Progress = Callable[[int, int, str], None]


@dataclass(frozen=True)
class ReportOutput:
    """What :func:`build_report` wrote."""

    html: Path
    pdf: Path
    n_figures: int
    n_pdf_pages: int
    #: the study's answer in three to five sentences (:func:`.headline_sentences`)
    headline: tuple[str, ...] = ()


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
    progress: Progress | None = None,
    workers: int | None = None,
    linear: Mapping[str, Any] | None = None,
    out_dir: str | Path | None = None,
    physics: Callable[[], tuple[Mapping[str, Sequence[float]], Mapping[str, Any] | None]]
    | None = None,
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
    progress
        Called with (figures drawn, figures in all, title) after each figure.
    workers
        Processes drawing the figures (default: one per core, at most 4; 1: this one).
    linear
        The linear stability boundary over the study's maps and each run's growth rate
        (:func:`pipeline.execution.linear_maps.linear_overlay`), drawn over the runs.
    out_dir
        Folder to write the report into instead of the results directory (created if
        needed; the results directory is then only read).
    physics
        Returns ``(natural_frequencies, linear)`` in place of those two arguments; called
        once the study's results are read, so that whatever computes them (another
        process) goes on meanwhile.

    Raises
    ------
    ResultsCorruptedError
        If the results are missing or unreadable.
    """
    directory = resolve_study_dir(study, results_root)
    with matplotlib.rc_context(RC_PARAMS):  # type: ignore[arg-type]
        data = load_study_data(directory)
        if physics is not None:
            natural_frequencies, linear = physics()
        if natural_frequencies:
            modes = {k: tuple(float(w) for w in v) for k, v in natural_frequencies.items()}
            data = replace(data, natural_frequencies=modes)
        if linear:
            data = replace(data, linear=_linear_in_display_units(dict(linear)))
        with long_lived_frozen():  # the modules and the study's data: not garbage
            return _build(data, progress, workers, None if out_dir is None else Path(out_dir))


def _linear_in_display_units(linear: dict[str, Any]) -> dict[str, Any]:
    """The linear overlay's map axes (computed in SI) in the report's unit system, as
    :func:`~pipeline.report.data.results.load_study_data` scaled the runs."""
    boundaries = []
    for entry in linear.get("boundaries", []):
        fx, fy = display_factor(entry["x"]), display_factor(entry["y"])
        fixed = {k: shown_value(k, v) for k, v in (entry.get("fixed") or {}).items()}
        boundaries.append({**entry, "fixed": fixed,
                           "x_values": [v * fx for v in entry["x_values"]],
                           "y_values": [v * fy for v in entry["y_values"]]})  # fmt: skip
    return {**linear, "boundaries": boundaries}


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
    sessions = m.get("sessions")
    if isinstance(sessions, list) and len(sessions) > 1:
        ran += f", in {len(sessions)} sessions (the first, then {len(sessions) - 1} resumed)"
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


def _build(
    data: StudyData,
    progress: Progress | None = None,
    workers: int | None = None,
    out_dir: Path | None = None,
) -> ReportOutput:
    overview = _overview(data)
    notes = [*overview.pop("state_notes"), *data.notes]
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    html_path, pdf_path = _storage.report_paths(data.directory if out_dir is None else out_dir)
    pages = study_pages(data)  # optimization and sensitivity studies have pages of their own
    grid = pages.grid if pages else grid_table(data)
    grid_intro = (
        f"{counted(len(data.axes), 'varied axis', 'varied axes')} and "
        f"{counted(len(data.fixed), 'fixed parameter')}."
    )
    grid_intro = pages.grid_intro if pages else grid_intro
    figure_parts = pages.figures if pages else figure_sections(data)
    rendering = FigureRendering([make for part in figure_parts for make in part.makers], workers)
    rendering.start()  # the workers draw while this process lays out the tables and text
    failed = failed_runs_table(data)
    table_parts: list[tuple[str, str, str, list[Table]]] = (
        list(pages.tables)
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
    if is_sweep(data):
        table_parts.insert(0, ("bands", "Hysteresis bands", "", [band_table(data)]))
    shown = [grid, *(t for part in table_parts for t in part[3])]
    table_parts.append(("glossary", "Glossary", GLOSSARY_INTRO, [glossary_table(data, shown)]))
    provenance = provenance_rows(data)
    found = study_findings(data) if pages is None else None
    findings = found.sentences() if found is not None else pages.findings  # type: ignore[union-attr]
    headline = report_headline(data, pages, found)
    _storage.atomic_write_text(
        _storage.headline_path(html_path.parent), json.dumps(headline, ensure_ascii=False)
    )
    counts = overview["counts"]
    answer = [("In short" if i == 0 else "", f"• {s}") for i, s in enumerate(headline)]
    title_blocks = [
        *answer,
        ("", overview["description"]),
        ("Run", f"Ran {overview['ran']}. Report built {overview['built']}."),
        ("Runs", f"{counts['total']} runs: {counts['ok']} finished, {counts['failed']} failed."),
        *(("Note", note) for note in notes),
    ]
    parts = (findings, grid, grid_intro, figure_parts, table_parts, provenance)
    n_lead = text_pages(title_blocks) + 1
    contents = _contents(*parts, first_page=n_lead + 1)
    if text_pages(contents) > 1:  # a long contents pushes every page number on
        contents = _contents(*parts, first_page=n_lead + text_pages(contents))
    lead = [text_page(overview["title"], title_blocks), text_page("Contents", contents)]
    if findings:
        lead.append(text_page("Findings", [("", "• " + item) for item in findings]))
    lead.append(table_page(grid, "Grid"))
    trail = [table_page(t, title) for _id, title, _intro, tables in table_parts for t in tables]
    trail.append(text_page("Provenance", _provenance_blocks(provenance), listing=True))
    n_lead = sum(len(pages) for pages in lead)
    text_pdf = write_pdf([page for pages in [*lead, *trail] for page in pages])
    rendered = rendering.finish(progress)
    pdfs = [*rendered.pdfs, text_pdf]
    text_doc = len(pdfs) - 1
    sheets: list[list[PageRef]] = [[(text_doc, i)] for i in range(n_lead)]
    sections = [Section("findings", "Findings", FINDINGS_INTRO, items=findings)] if findings else []
    sections.append(Section("grid", "Grid", grid_intro, tables=[grid]))
    figures = iter(rendered.figures)
    number = 0
    for part in figure_parts:
        section = Section(part.id, part.title, part.intro)
        refs: list[PageRef] = []
        for _make in part.makers:
            figure = next(figures)
            number += 1
            section.figures.append(
                encode_png(
                    figure.png, number, figure.id, figure.title, figure.caption, figure.size_px
                )  # fmt: skip
            )
            refs.append((figure.pdf, figure.page))
        sheets += [[refs[i] for i in group] for group in pair_figures(part.page_flags())]
        sections.append(section)
    n_text = sum(len(pages) for pages in trail) + n_lead
    sheets += [[(text_doc, i)] for i in range(n_lead, n_text)]
    for id_, title, intro, tables in table_parts:
        sections.append(Section(id_, title, intro, tables=tables))
    n_pages = assemble(pdf_path, pdfs, sheets, overview["title"])
    plotly_js = _interactive(data, pages is None, figure_parts, sections, html_path.parent)
    render_html(
        html_path,
        sections,
        plotly_js=plotly_js,
        headline=headline,
        provenance=provenance,
        study_text=data.study_text,
        notes=notes,
        **overview,
    )
    return ReportOutput(html_path, pdf_path, number, n_pages, tuple(headline))


def _interactive(
    data: StudyData, grid: bool, parts: Sequence[Any], sections: list[Section], folder: Path
) -> str:
    """Attach the interactive maps to the maps section of a grid report and put the script
    they load next to the report; its file name, or "" when there is none."""
    maps = next((s for s in sections if s.id == "maps"), None)
    if not grid or maps is None or not maps.figures:
        return ""
    histories = {run: anchor for part in parts for run, anchor in getattr(part, "anchors", ())}
    blocks = interactive_maps(data, histories)
    if not blocks or not copy_plotly(folder):
        return ""
    maps.interactive = blocks
    return PLOTLY_JS


def _contents(
    findings: list[str],
    grid: Table,
    grid_intro: str,
    figure_parts: list[Any],
    table_parts: list[tuple[str, str, str, list[Table]]],
    provenance: list[tuple[str, str]],
    first_page: int,
) -> list[tuple[str, str]]:
    """Contents blocks with the PDF pages of each section, the first starting at ``first_page``."""
    blocks: list[tuple[str, str]] = []
    page = first_page

    def entry(title: str, n_pages: int, intro: str) -> None:
        nonlocal page
        where = f"page {page}" if n_pages == 1 else f"pages {page}–{page + n_pages - 1}"
        blocks.append((f"{title} — {where}" if n_pages else title, intro))
        page += n_pages

    if findings:
        entry("Findings", text_pages([("", "• " + f) for f in findings]), FINDINGS_INTRO)
    entry("Grid", table_pages(grid), grid_intro)
    for part in figure_parts:
        entry(part.title, pair_count(part.page_flags()), part.intro)
    for _id, title, intro, tables in table_parts:
        entry(title, sum(table_pages(t) for t in tables), intro)
    entry(
        "Provenance",
        text_pages(_provenance_blocks(provenance), listing=True),
        "Manifest of the last invocation and the summary's provenance.",
    )
    return blocks


def _provenance_blocks(provenance: list[tuple[str, str]]) -> list[tuple[str, str]]:
    return [("", "\n".join(f"{k}: {v}" for k, v in provenance))]
