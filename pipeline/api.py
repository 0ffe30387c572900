"""The public Python entry points, one function per thing a user does.

Every sub-command of ``pipeline`` is one of these calls; the rooms below do the
work (``study`` reads YAML, ``execution`` runs, ``storage`` keeps results,
``report`` draws). Heavy rooms (the compiled model, matplotlib) are imported
inside the functions that need them, so ``pipeline list`` starts in a blink.

Examples
--------
>>> from pipeline.api import simulate_point, load_study, run_study, build_report
>>> result = simulate_point({"rock.wob_kn": 100})  # doctest: +SKIP
>>> outcome = run_study(load_study("freq_sweep"), jobs=2)  # doctest: +SKIP
>>> build_report("freq_sweep")  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pipeline.errors import PipelineError
from pipeline.storage import (
    find_results,
    part_files,
    query_results,
    read_headline,
    read_manifest,
    run_statuses,
    study_dir,
    summary_statuses,
)
from pipeline.study import StudySpec, load_study
from pipeline.study.strings import load_config, normalize_overrides

if TYPE_CHECKING:
    from pipeline.execution.paper import PaperResults
    from pipeline.execution.point import PointResult
    from pipeline.execution.runner import StudyOutcome
    from pipeline.model.modal import ModalFrequencies
    from pipeline.model.parameters import ModelParams
    from pipeline.model.stability import StabilityResult
    from pipeline.model.stability_rgd import RgdStability
    from pipeline.report import ReportOutput
    from pipeline.report.documents.paper_tables import PaperTable

__all__ = [
    "ModalComparison",
    "ParameterRow",
    "StudyState",
    "build_report",
    "write_study_index",
    "compare_modes",
    "load_config",
    "load_study",
    "parameter_rows",
    "paper_table",
    "query_study",
    "run_study",
    "save_history",
    "simulate_point",
    "stability_point",
    "study_states",
    "write_paper",
]


#: Natural frequencies per block that reports mark on frequency axes.
REPORTED_MODES = 4


@dataclass(frozen=True)
class ParameterRow:
    """One parameter as ``pipeline params`` lists it."""

    name: str  #: dotted name, as in YAML, ``--set`` and the results' columns
    default: float | int | str
    unit: str
    allowed: str  #: the choices, or the range the model accepts
    meaning: str


def parameter_rows() -> list[ParameterRow]:
    """Every parameter: dotted name, default, unit, allowed values, one line of meaning,
    as its field declares them (:func:`pipeline.model.parameters.declare`)."""
    from pipeline.model.parameters import PARAMETERS

    return [
        ParameterRow(spec.name, spec.default, spec.unit, spec.allowed, spec.meaning)
        for spec in PARAMETERS.values()
    ]


def simulate_point(
    overrides: Mapping[str, object] | None = None, *, memory_budget_gib: float | None = 2.0
) -> PointResult:
    """Run one simulation of the reference point with dotted-name ``overrides``.

    Bad parameter names or values raise :class:`pipeline.errors.ParameterError`; a run
    whose outputs would not fit ``memory_budget_gib`` (None: no check) is refused with it
    before it starts, as a study's run is.

    Examples
    --------
    >>> result = simulate_point({"rock.wob_kn": 100, "excitation.amplitude_kn": 25})
    >>> result.metrics["rop_mean_m_h"]  # doctest: +SKIP
    """
    from pipeline.errors import ParameterError
    from pipeline.execution.point import simulate_params
    from pipeline.model.parameters import build_params
    from pipeline.study.budget import over_budget

    params = build_params(normalize_overrides(overrides or {}))
    if memory_budget_gib is not None and (reason := over_budget(params, memory_budget_gib)):
        raise ParameterError(reason.replace("--max-run-memory", "the budget"))
    return simulate_params(params)


def stability_point(
    overrides: Mapping[str, object] | None = None,
) -> StabilityResult | RgdStability:
    """Linearize the reference point with dotted-name ``overrides`` at its steady state.

    Returns the eigenvalues of the torsional system, the leading one's growth rate,
    frequency and mode, and the critical WOBs at the same speed and gains (see
    :mod:`pipeline.model.stability`); ``result.as_dict()`` is the JSON of
    ``pipeline stability --json``. Bad parameter names or values raise
    :class:`pipeline.errors.ParameterError`.

    Examples
    --------
    >>> result = stability_point({"rock.wob_kn": 100})
    >>> result.stable, result.critical_wob_kn  # doctest: +SKIP
    """
    from pipeline.model.parameters import build_params
    from pipeline.model.stability import analyze

    params = build_params(normalize_overrides(overrides or {}))
    if params.bit.law == "rgd":  # the delayed characteristic equation (model.md §11, under RGD)
        from pipeline.model.stability_rgd import analyze_rgd

        return analyze_rgd(params)
    return analyze(params)


def save_history(path: Path | str, result: PointResult) -> Path:
    """Every sample of every stored history of ``result`` as one Parquet file.

    Written atomically (temporary file, then rename); raises ``OSError`` when ``path``
    cannot be written.
    """
    from pipeline.model.result import TIMESERIES_NAMES
    from pipeline.storage.history import write_history

    return write_history(path, result.timeseries, TIMESERIES_NAMES)


@dataclass(frozen=True)
class ModalComparison:
    """The first modes of both fields, finite-element and exact, for ``params``."""

    params: ModelParams
    fem: ModalFrequencies
    exact: ModalFrequencies


def compare_modes(overrides: Mapping[str, object], count: int) -> ModalComparison:
    """First ``count`` axial and torsional frequencies of the reference point with ``overrides``."""
    from pipeline.model.modal import exact_frequencies, fem_frequencies
    from pipeline.model.parameters import build_params

    params = build_params(normalize_overrides(overrides))
    return ModalComparison(params, fem_frequencies(params, count), exact_frequencies(params, count))


def run_study(spec: StudySpec, **options: Any) -> StudyOutcome:
    """Run every run of ``spec`` not stored yet; see :func:`pipeline.execution.runner.run_study`
    (every kind of study: an optimization runs its evaluations)."""
    from pipeline.execution.runner import run_study as run

    return run(spec, **options)


def _executor(spec: StudySpec) -> Any:
    """How ``spec``'s kind runs (:data:`pipeline.execution.kinds.EXECUTORS`)."""
    from pipeline.execution.kinds import EXECUTORS

    return EXECUTORS[spec.kind]


def _planned(spec: StudySpec) -> bool:
    """Whether every run of ``spec`` is known before it runs (an optimization's are not)."""
    return bool(_executor(spec).planned)


def build_report(
    study: str | Path,
    results_root: str | Path = "results",
    *,
    studies_dir: str | Path = "studies",
    progress: Callable[[int, int, str], None] | None = None,
    out_dir: str | Path | None = None,
) -> ReportOutput:
    """Write the study's ``report.html`` and ``report.pdf`` (see :mod:`pipeline.report`),
    then ``results_root/index.html`` listing every study.

    With ``out_dir`` the report goes there instead and nothing under ``results_root``
    is written (not the index either): a study in a folder you may only read can be
    reported. Without it, a study folder that is not writable is an error that says so.

    Frequency axes mark the reference point's natural frequencies, and maps over WOB,
    speed or gains get the linear stability boundary, both computed here (the report
    room computes no physics). ``progress(done, total, title)`` is called as each
    figure is drawn.
    """
    import os

    from pipeline.execution.background import Pending

    directory = find_results(str(study), Path(results_root))  # as the report room resolves it
    if out_dir is None and not os.access(directory, os.W_OK | os.X_OK):
        raise PipelineError(
            f"{directory} is not writable, so the report cannot be written there; "
            "give --out DIR to write report.html and report.pdf into another folder"
        )
    # The physics (scipy, imported and run there) in a second process while this one
    # imports matplotlib and pandas and reads the results: about equal shares of a
    # report's start.
    physics = Pending(lambda: _report_physics(directory))
    try:
        from pipeline.report import build_report as build

        output = build(
            directory,
            results_root=results_root,
            progress=progress,
            out_dir=out_dir,
            physics=physics.result,  # asked for once the results are read
        )
    finally:
        physics.cancel()
    if out_dir is None:
        write_study_index(results_root, studies_dir)
    return output


def _report_physics(directory: Path) -> tuple[dict[str, list[float]], dict[str, Any] | None]:
    """The reference point's natural frequencies and the study's linear overlay."""
    from pipeline.execution.linear_maps import linear_overlay
    from pipeline.model.modal import exact_frequencies
    from pipeline.model.parameters import build_params

    modes = exact_frequencies(build_params({}), REPORTED_MODES)
    frequencies = {"axial": modes.axial_rad_s.tolist(), "torsional": modes.torsional_rad_s.tolist()}
    return frequencies, linear_overlay(directory)


def metric_definitions() -> dict[str, str]:
    """Every metric (and ratio an objective may bound) with its one-line definition, as the
    reports' glossary words it."""
    from pipeline.report.words.glossary import definitions

    return definitions()


def study_headline(study: str | Path, results_root: str | Path = "results") -> list[str]:
    """The headline sentences of a study's stored results: its answer in three to five
    sentences, as its report opens with them (:mod:`pipeline.report.words.headline`)."""
    from pipeline.report import load_study_data, resolve_study_dir
    from pipeline.report.words.headline import report_headline

    return report_headline(load_study_data(resolve_study_dir(study, results_root)))


def study_run_counts(spec: StudySpec, results_root: Path | str = "results") -> tuple[int, int, int]:
    """(runs of ``spec`` stored, of which failed, runs in all) under ``results_root``.

    An optimization's runs are chosen as it goes: all it stored count, of its budget
    (and an out-of-bounds reference point), as ``pipeline list`` counts them.
    """
    if not _planned(spec):
        state = _asked_state(spec, study_dir(results_root, spec.name))
        return state.stored, state.failed, state.runs or 0
    statuses = run_statuses(study_dir(results_root, spec.name))
    stored = [statuses[run.run_id] for run in spec.runs if run.run_id in statuses]
    return len(stored), sum(status != "ok" for status in stored), len(spec.runs)


def write_study_index(
    results_root: str | Path = "results", studies_dir: str | Path = "studies"
) -> Path:
    """Write ``results_root/index.html``: every study, its state, run counts, report link."""
    from pipeline.report.documents.index import IndexEntry, write_index

    root, entries, seen = Path(results_root), [], set()
    if root.is_dir():
        # From what each study stored (its manifest's counts), not by expanding every
        # study file again: the index is rebuilt by every report and must stay cheap.
        for directory in sorted(p for p in root.iterdir() if p.is_dir()):
            if not part_files(directory):
                continue
            seen.add(directory.name)
            statuses = summary_statuses(directory)
            if statuses is None:  # running or interrupted since its summary: every part
                statuses = run_statuses(directory)
            failed = sum(status != "ok" for status in statuses.values())
            manifest = _manifest(directory)
            total = (manifest.get("counts") or {}).get("total")
            runs = int(total) if isinstance(total, int) else None
            if runs is None:
                state = f"results only ({len(statuses)} stored)"
            elif len(statuses) < runs:
                state = f"partial {len(statuses)} of {runs}"
            else:
                state = "complete"
            last = manifest.get("finished_utc") or _last_run(directory)
            sessions = manifest.get("sessions")
            entries.append(
                IndexEntry(directory.name, state, runs, len(statuses), failed, last and str(last),
                           sessions=len(sessions) if isinstance(sessions, list) else 0,
                           headline=tuple(read_headline(directory)))
            )  # fmt: skip
    for path in sorted(Path(studies_dir).glob("*.yaml")):
        if path.stem not in seen:
            entries.append(IndexEntry(path.stem, "not run", None, 0, 0, None))
    files = (("validation.html", "validation page"), ("metrics.md", "metrics table"))
    for directory in sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        for made in _reference_output(directory):  # what `pipeline paper` wrote there
            links = tuple((f"{directory.name}/{name}", label) for name, label in files
                          if (directory / name).is_file())  # fmt: skip
            entries.append(
                IndexEntry(made.name, made.state, made.runs, made.stored, made.failed,
                           made.last_run_utc, links=links)
            )  # fmt: skip
    return write_index(results_root, sorted(entries, key=lambda e: e.name), studies_dir)


def query_study(
    name: str,
    sql: str,
    *,
    results_root: Path = Path("results"),
    sandbox: bool = True,
    timeout_s: float | None = 60.0,
) -> Any:
    """Run ``sql`` (DuckDB) over study ``name``'s views ``runs``, ``params`` and ``timeseries``.

    ``runs`` holds every parameter of every run, set by the study or at its default, so
    ``SELECT "rock.wob_kn", count(*) FROM runs GROUP BY 1`` works on any study;
    ``params`` is ``run_id`` with every parameter (the run's whole state point).

    ``name`` may also be a results directory (resolved as by :func:`build_report`).
    Returns a pandas DataFrame, or None for a statement without rows; raises
    PipelineError for missing results or bad SQL. With ``sandbox`` (default) the
    SQL may only read, and only the study's files (see
    :func:`pipeline.storage.query_results`); a query running longer than ``timeout_s``
    seconds (None: no limit) is stopped.
    """
    from pipeline.model.parameters import PARAMETERS

    defaults = {name: spec.default for name, spec in PARAMETERS.items()}
    directory = find_results(name, results_root)
    return query_results(directory, sql, sandbox=sandbox, defaults=defaults, timeout_s=timeout_s)


@dataclass(frozen=True)
class StudyState:
    """A study and how far its results are."""

    name: str
    runs: int | None  #: runs in the study; None if its file is invalid or missing
    stored: int  #: runs of the study stored (ok or failed)
    failed: int
    #: "not run", "partial k of n", "complete", "invalid: ...", "results only (k stored)"
    state: str
    last_run_utc: str | None  #: end of the last invocation (or newest part), ISO UTC
    sessions: int = 0  #: invocations recorded in the manifest (the first plus resumptions)


def _last_run(directory: Path) -> str | None:
    from pipeline.execution.provenance import utc_iso

    finished = _manifest(directory).get("finished_utc")
    if finished:
        return str(finished)
    stamps = [p.stat().st_mtime for p in part_files(directory)]
    return utc_iso(max(stamps)) if stamps else None


def _manifest(directory: Path) -> dict[str, Any]:
    """The study's manifest, {} when it has none or it cannot be read."""
    try:
        return read_manifest(directory)
    except PipelineError:
        return {}


def _sessions(directory: Path) -> int:
    sessions = _manifest(directory).get("sessions")
    return len(sessions) if isinstance(sessions, list) else 0


def _state(name: str, run_ids: list[str] | None, directory: Path) -> StudyState:
    statuses = run_statuses(directory)
    ids = list(statuses) if run_ids is None else run_ids
    stored = [statuses[i] for i in ids if i in statuses]
    failed = sum(status != "ok" for status in stored)
    if run_ids is None:
        state = f"results only ({len(stored)} stored)"
    elif not stored:
        state = "not run"
    elif len(stored) < len(ids):
        state = f"partial {len(stored)} of {len(ids)}"
    else:
        state = "complete"
    runs = None if run_ids is None else len(ids)
    return StudyState(
        name, runs, len(stored), failed, state, _last_run(directory), _sessions(directory)
    )


def _asked_state(spec: StudySpec, directory: Path) -> StudyState:
    """A study whose runs are asked as it goes (an optimization): the count its manifest
    recorded (its budget and an out-of-bounds reference point), the last manifest says
    whether it finished."""
    statuses = run_statuses(directory)
    failed = sum(status != "ok" for status in statuses.values())
    manifest = _manifest(directory)
    counts = manifest.get("counts") or {}
    total = _executor(spec).total(spec)
    finished = manifest.get("state") == "finished" and counts.get("total") == total
    finished = finished and not counts.get("pending")
    if not statuses:
        state = "not run"
    elif finished:
        state = "complete"
    else:
        state = f"partial {min(len(statuses), total)} of {total}"
    return StudyState(
        spec.name, total, len(statuses), failed, state, _last_run(directory), _sessions(directory)
    )


#: The row of ``pipeline list`` for what ``pipeline paper`` (``make paper``) wrote of the
#: study ``{study}`` (its reference experiments, beside the study's own results).
REFERENCE_OUTPUT_ROW = "{study} (make paper)"
#: That row for the reference study ``pipeline paper`` runs by default.
PAPER_OUTPUT_ROW = REFERENCE_OUTPUT_ROW.format(study="paper")
#: The file ``pipeline paper`` writes into a study's folder, which marks its output.
REFERENCE_OUTPUT_FILE = "metrics.json"


def _reference_output(directory: Path) -> list[StudyState]:
    """What ``pipeline paper`` wrote into a study's folder (beside the study's own results,
    under other file names): its experiments, figures and validation page; none if not."""
    import json

    from pipeline.execution.provenance import utc_iso

    metrics = directory / REFERENCE_OUTPUT_FILE
    if not metrics.is_file():
        return []
    try:
        runs = json.loads(metrics.read_text(encoding="utf-8")).get("runs") or []
    except (OSError, ValueError, AttributeError):
        runs = []
    failed = sum(isinstance(r, dict) and r.get("status") not in (None, "ok") for r in runs)
    figures = len(list(directory.glob("*.png")))
    made = [f"{figures} figures", "metrics.md/json"]
    if (directory / "validation.html").is_file():
        made.append("validation.html")
    state = "written: " + ", ".join(made)
    return [
        StudyState(REFERENCE_OUTPUT_ROW.format(study=directory.name), len(runs), len(runs),
                   failed, state, utc_iso(metrics.stat().st_mtime))
    ]  # fmt: skip


def study_states(results_root: Path, studies_dir: Path) -> list[StudyState]:
    """Every study of ``studies_dir/*.yaml``, then every other study with results."""
    states: list[StudyState] = []
    seen: set[str] = set()
    for path in sorted(Path(studies_dir).glob("*.yaml")):
        try:
            spec = load_study(path)
        except PipelineError as error:
            states.append(StudyState(path.stem, None, 0, 0, f"invalid: {error}", None))
            seen.add(path.stem)
            continue
        seen.add(spec.name)
        if not _planned(spec):
            states.append(_asked_state(spec, study_dir(results_root, spec.name)))
            continue
        ids = [run.run_id for run in spec.runs]
        states.append(_state(spec.name, ids, study_dir(results_root, spec.name)))
        states.extend(_reference_output(study_dir(results_root, spec.name)))
    if Path(results_root).is_dir():
        for directory in sorted(p for p in Path(results_root).iterdir() if p.is_dir()):
            if directory.name not in seen and part_files(directory):
                states.append(_state(directory.name, None, directory))
    return states


def paper_table(results: PaperResults) -> PaperTable:
    """The metrics table of the paper study's runs, in table order."""
    from pipeline.execution.paper import ROP_LAWS, table_order
    from pipeline.report.documents.paper_tables import PaperRow, PaperTable

    exp1 = results.run(1, ROP_LAWS[0]).result
    rows = tuple(
        PaperRow(
            experiment=run.experiment,
            name=run.name,
            rop_law=run.rop_law,
            run_id=run.run_id,
            status=run.result.status,
            message=run.result.message,
            overrides=run.overrides,
            metrics=run.result.metrics,
        )
        for run in table_order(results)
    )
    return PaperTable(
        study=results.study.name,
        excitation_rad_s=results.excitation_rad_s,
        window_start_s=results.window_start_s,
        duration_s=exp1.params.simulation.duration_s,
        rows=rows,
    )


def write_paper(
    out_dir: Path | str, *, studies_dir: Path = Path("studies")
) -> tuple[PaperResults, list[Path]]:
    """Run ``studies/paper.yaml`` and write its figures, ``metrics.md`` and ``metrics.json``.

    Returns the results and the files written; raises ``OSError`` when ``out_dir``
    cannot be written and StudySpecError for a paper study that lacks an experiment.
    """
    from pipeline.execution.paper import ROP_LAWS, histories, run_paper
    from pipeline.report.documents.paper_figures import save_paper_figures
    from pipeline.report.documents.paper_tables import write_tables

    results = run_paper(studies_dir=studies_dir)
    base = results.run(1, ROP_LAWS[0]).result.params
    written = save_paper_figures(
        out_dir,
        [(law, histories(results.by_law(law))) for law in ROP_LAWS],
        [(c.wob_kn, c.speed_rad_s, c.torque_knm) for c in results.curves],
        window_start_s=results.window_start_s,
        eps_rad_s=base.rock.eps_rad_s,
        operating_rpm=base.top_drive.target_rpm,
    )
    written += write_tables(paper_table(results), out_dir)
    written.append(write_validation(out_dir))
    return results, written


def write_validation(out_dir: Path | str) -> Path:
    """Run the validation cases and write ``out_dir/validation.html`` (see docs/model.md)."""
    from dataclasses import asdict

    from pipeline.execution.validation import run_validation
    from pipeline.report.documents.validation import write_validation_page

    found = run_validation()
    runs = {name: asdict(run) for name, run in found.runs.items()}
    return write_validation_page(out_dir, runs, found.target_rop_m_h)
