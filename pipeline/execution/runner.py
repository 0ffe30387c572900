"""Running a study: every run once, in parallel, resumable, each failure a row.

The parent process plans the runs, sends chunks of them to the workers and
commits each finished chunk as one Parquet part (plus its timeseries) before it
looks at the next, so a kill at any moment loses at most the chunks in flight and
a rerun computes exactly the runs no part records. At the end the parts are
compacted into ``summary.parquet`` and ``manifest.json`` says what ran.
"""

from __future__ import annotations

import itertools
import os
import sys
from pathlib import Path
from typing import Any, TextIO

from pipeline import storage  # its modules (pyarrow) load when first used, after the workers start
from pipeline.errors import PipelineError
from pipeline.execution.backends import (
    check_backend,
    chunk_size,
    chunks,
    execution_context,
)
from pipeline.execution.pool import (
    WORKER_BASE_BYTES,
    end_workers,
    runs_expected,
    start_workers,
)
from pipeline.execution.records import (
    RunRecord,
    SimulateFn,
    failed_record,
    run_chunk,
    run_one,
)
from pipeline.execution.session import (
    MAX_FAILURES_KEPT,
    Options,
    Session,
    StudyOutcome,
    run_session,
)
from pipeline.execution.settling import unsettled_warning
from pipeline.execution.supervise import supervised_chunks
from pipeline.study.budget import run_memory_bytes
from pipeline.study.types import RunSpec, StudySpec

__all__ = ["MAX_FAILURES_KEPT", "RunRecord", "StudyOutcome", "run_one", "run_study"]


def _check_options(jobs: int, backend: str, scheduler: str | None, timeout: float | None) -> None:
    if not isinstance(jobs, int) or jobs < 1:
        raise PipelineError(f"--jobs must be an integer >= 1, got {jobs!r}")
    check_backend(backend, scheduler)
    if timeout is not None and not timeout > 0:
        raise PipelineError(f"--run-timeout must be a number of seconds > 0, got {timeout!r}")


def _values_text(values: tuple[Any, ...]) -> str:
    shown = [f"{v:g}" if isinstance(v, float) else str(v) for v in values]
    if len(shown) > 6:
        shown = [*shown[:3], "…", *shown[-2:]]
    return ", ".join(shown)


def dry_run(spec: StudySpec, directory: Path, force: bool, out: TextIO) -> StudyOutcome:
    """Print the runs, how many are done and the axes to ``out``; run and write nothing."""
    ids = {run.run_id for run in spec.runs}
    done = 0 if force else len(storage.completed_run_ids(directory) & ids)
    print(f"[{spec.name}] {len(ids)} runs: {done} already done, {len(ids) - done} to run", file=out)
    if spec.axes:
        print("axes:", file=out)
        for name, values in spec.axes.items():
            print(f"  {name}: {len(values)} values ({_values_text(values)})", file=out)
    else:
        print("axes: none (one run of the base parameters)", file=out)
    print(f"results: {directory}", file=out)
    return StudyOutcome(spec.name, directory, len(ids), 0, 0, done, 0, 0.0, dry_run=True)


def _tapered_chunks(runs: list[RunSpec], size: int, workers: int) -> list[list[RunSpec]]:
    """``runs`` in chunks of ``size``, the runs of the last ``2 * workers`` in half-size ones.

    With equal chunks one worker idles for half a chunk on average while the other
    finishes the last one; halving the last chunks halves that wait, for a few more parts.
    """
    small = size // 2
    if small < 4:
        return chunks(runs, size)
    head = max(0, len(runs) - 2 * workers * size)
    tail = runs[head:]
    count = max(1, -(-len(tail) // small))  # as many as chunks of `small`, of even sizes
    cuts = [len(tail) * i // count for i in range(count + 1)]
    return chunks(runs[:head], size) + [tail[a:b] for a, b in itertools.pairwise(cuts) if b > a]


def execute_chunks(session: Session, todo: list[RunSpec]) -> None:
    """Run ``todo`` in supervised chunks on the workers; commit each finished chunk."""
    spec, options = session.spec, session.options
    fail_fast, parent = options.fail_fast, session.parent_pid

    def arguments(runs: list[RunSpec]) -> tuple[Any, ...]:
        keep = spec.timeseries
        return (runs, options.run_timeout_s, options.simulate, keep, spec.timeseries_dt_s,
                fail_fast, parent)  # fmt: skip

    with execution_context(options.backend, options.jobs, options.scheduler) as workers:
        parts = _tapered_chunks(todo, chunk_size(len(todo), workers), workers)
        results = supervised_chunks(  # a dead worker costs retries, not the study
            parts, workers, run_chunk, arguments, failed_record, ahead=1 if fail_fast else 2,
            backend=options.backend,
        )  # fmt: skip
        try:
            for records in results:
                session.commit(records)
                if fail_fast and any(not r.ok for r in records):
                    break
        finally:
            results.close()  # cancels the chunks not finished (fail-fast, interrupt, error)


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
    from pipeline.execution.kinds import EXECUTORS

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
    warning = unsettled_warning(spec.name, stored, spec.runs)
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
