"""Running a study, of any kind: every run once, in parallel, resumable, each failure a row.

:func:`run_study` checks the options, looks the study's kind up in
:data:`~pipeline.execution.kinds.EXECUTORS`, prints a dry run, caps ``--jobs`` at
what the memory holds, starts (or ends) the loky workers early, and hands the rest to
the one study session (:func:`~pipeline.execution.session.run_session`): lock, repair,
stale runs, the kind's execution with a commit per finished batch, summary, manifest.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, TextIO

from pipeline import storage  # its modules (pyarrow) load when first used, after the workers start
from pipeline.errors import PipelineError
from pipeline.execution.backends import (
    check_backend,
)
from pipeline.execution.kinds import EXECUTORS
from pipeline.execution.pool import (
    WORKER_BASE_BYTES,
    end_workers,
    runs_expected,
    start_workers,
)
from pipeline.execution.records import (
    RunRecord,
    SimulateFn,
    run_one,
)
from pipeline.execution.session import (
    MAX_FAILURES_KEPT,
    Options,
    StudyOutcome,
    run_session,
)
from pipeline.execution.settling import unsettled_warning
from pipeline.study.budget import run_memory_bytes
from pipeline.study.types import StudySpec

__all__ = ["MAX_FAILURES_KEPT", "RunRecord", "StudyOutcome", "run_one", "run_study"]


def run_optimization(spec: StudySpec, **options: Any) -> StudyOutcome:
    """Run the ``optimize`` section of ``spec``: :func:`run_study` of an optimization study
    (the same options; ``force`` recomputes this study's evaluations and reuses none from
    other studies).

    Returns
    -------
    StudyOutcome
        Over the evaluations (and the reference point); ``skipped`` counts the ones
        found stored (here or in another study).
    """
    if spec.kind != "optimize":
        raise PipelineError(f"study {spec.name!r} has no optimize section")
    return run_study(spec, **options)


def _check_options(jobs: int, backend: str, scheduler: str | None, timeout: float | None) -> None:
    if not isinstance(jobs, int) or jobs < 1:
        raise PipelineError(f"--jobs must be an integer >= 1, got {jobs!r}")
    check_backend(backend, scheduler)
    if timeout is not None and not timeout > 0:
        raise PipelineError(f"--run-timeout must be a number of seconds > 0, got {timeout!r}")


def run_study(
    spec: StudySpec,
    *,
    results_root: Path = Path("results"),
    jobs: int = 2,
    backend: str = "loky",
    scheduler: str | None = None,
    force: bool = False,
    retry_failed: bool = False,
    dry_run: bool = False,
    fail_fast: bool = False,
    run_timeout_s: float | None = 600.0,
    progress: bool = True,
    simulate: SimulateFn | None = None,
    out: TextIO | None = None,
) -> StudyOutcome:
    """Run every run of ``spec`` not stored yet under ``results_root/<name>/``.

    Parameters
    ----------
    spec
        The validated study.
    results_root
        Parent of the study's results directory.
    jobs
        Worker processes (loky), or workers of the local dask cluster.
    backend
        ``"loky"`` (joblib processes) or ``"dask"`` (``scheduler`` address, else a
        ``LocalCluster`` started and closed for this call).
    force
        Forget the stored results of the study's runs and recompute them.
    retry_failed
        Forget the study's stored failed runs only, and recompute them.
    dry_run
        Print the runs, how many are done and the axes to ``out``; run and write nothing.
    fail_fast
        Stop at the first failed run; what completed is stored.
    run_timeout_s
        Wall-clock limit of one run [s]; a longer run is recorded as failed.
    progress
        Report progress on stderr (a bar on a terminal, else a line every ~10 % or 30 s).
    simulate
        A :class:`~pipeline.execution.records.SimulateFn`; default the real model.
    out
        Where a dry run prints (default stdout).

    Returns
    -------
    StudyOutcome
        Counts over the study's runs; ``exit_status`` is 0 without failed runs, else 1.

    Raises
    ------
    PipelineError
        Bad options, the study directory locked by another run, or the workers
        lost (:class:`SimulationError`; what finished is stored, a rerun resumes).
    """
    _check_options(jobs, backend, scheduler, run_timeout_s)
    executor = EXECUTORS[spec.kind]
    if retry_failed and not executor.retry_failed:
        raise PipelineError(f"--retry-failed does not apply to a study of kind {spec.kind}")
    directory = storage.study_dir(results_root, spec.name)
    if dry_run:
        return executor.dry_run(spec, directory, force, out if out is not None else sys.stdout)
    if directory.is_dir() and not os.access(directory, os.W_OK | os.X_OK):
        return _read_only(spec, directory, force or retry_failed)
    notes: list[str] = []
    if backend == "loky":
        jobs = _fit_jobs(spec, jobs, notes)
        if not (executor.pooled and _expects_runs(spec, directory, force, retry_failed)):
            end_workers()  # any that `pipeline study` started before it read the study
        elif simulate is None:
            start_workers(jobs)  # they start while this process checks and repairs the folder
    shared = _shared_folder(spec, directory)
    if shared:
        notes.append(shared)
    options = Options(
        results_root=Path(results_root), jobs=jobs, backend=backend, scheduler=scheduler,
        force=force, retry_failed=retry_failed, fail_fast=fail_fast,
        run_timeout_s=run_timeout_s, progress=progress, simulate=simulate,
    )  # fmt: skip
    outcome, stored = run_session(spec, directory, executor, options, notes)
    # The advice names the runs' durations: a kind whose runs are asked as it goes (an
    # optimization) has none planned, and its infeasible unsettled runs are ranked out.
    warning = unsettled_warning(spec.name, stored, spec.runs) if executor.planned else None
    if warning is not None:
        print(warning, file=sys.stderr)
    return outcome


def _read_only(spec: StudySpec, directory: Path, recompute: bool) -> StudyOutcome:
    """A study in a folder this process may not write: fine if complete, else an error."""
    statuses = storage.run_statuses(directory)
    ids = [run.run_id for run in spec.runs]
    stored = [statuses[i] for i in ids if i in statuses]
    if recompute or len(stored) < len(ids):
        todo = "recompute what was asked" if recompute else f"{len(ids) - len(stored)} runs"
        raise PipelineError(
            f"{directory} is not writable, and the study still has {todo} to store; "
            "give --results a folder you can write"
        )
    ok = sum(status == "ok" for status in stored)
    note = f"{directory} is read-only; the study is complete there, nothing was written"
    return StudyOutcome(
        spec.name, directory, len(ids), ok, len(ids) - ok, len(ids), 0, 0.0, notes=(note,)
    )


def _fit_jobs(spec: StudySpec, jobs: int, notes: list[str]) -> int:
    """``jobs`` capped at what the available memory holds; notes when capped or above CPUs."""
    import psutil

    per_worker = WORKER_BASE_BYTES + max((run_memory_bytes(r.params) for r in spec.runs), default=0)
    room = max(1, int(psutil.virtual_memory().available // per_worker))
    cpus = os.cpu_count() or 1
    if jobs > room:
        notes.append(
            f"--jobs {jobs}: the available memory holds {room} workers of about "
            f"{per_worker / 1024**3:.1f} GiB each; using {room}"
        )
        jobs = room
    if jobs > cpus:
        notes.append(f"--jobs {jobs} is more than the {cpus} CPUs; the runs will share them")
    return jobs


def _expects_runs(spec: StudySpec, directory: Path, force: bool, retry_failed: bool) -> bool:
    """Whether this invocation will likely compute runs (its kind's workers start early)."""
    return runs_expected(directory, spec.source_text, len(spec.runs), force, retry_failed)


def _shared_folder(spec: StudySpec, directory: Path) -> str:
    """A note when the folder last ran a different study file of the same name ("" if not)."""
    try:
        previous = storage.read_manifest(directory).get("study_file")
    except PipelineError:
        return ""
    if not previous or spec.path is None:
        return ""
    if Path(previous).resolve() == Path(spec.path).resolve():
        return ""
    stored = storage.study_file_path(directory)
    if stored.is_file() and stored.read_text(encoding="utf-8") == spec.source_text:
        return ""
    return (
        f"{directory} last held the study of {previous}, a different file with the same "
        f"name ({spec.path}); their runs do not mix: those not in {spec.path} are set aside. "
        "Give one of the two files another `name:`"
    )
