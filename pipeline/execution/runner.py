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
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from pipeline import storage  # its modules (pyarrow) load when first used, after the workers start
from pipeline.errors import PipelineError, SimulationError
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
from pipeline.execution.progress import Progress
from pipeline.execution.provenance import environment, study_provenance, utc_now
from pipeline.execution.records import (
    RunRecord,
    SimulateFn,
    failed_record,
    run_chunk,
    run_one,
)
from pipeline.execution.settling import count_unsettled, unsettled_warning
from pipeline.execution.supervise import shielded, supervised_chunks, terminate_as_interrupt
from pipeline.metrics.names import METRICS_VERSION
from pipeline.study.budget import run_memory_bytes
from pipeline.study.types import RunSpec, StudySpec

__all__ = ["RunRecord", "StudyOutcome", "run_one", "run_study"]

#: Failure messages an outcome keeps for the command line to show.
MAX_FAILURES_KEPT = 20


@dataclass(frozen=True)
class StudyOutcome:
    """Counts of a study after one invocation (``ok + failed + pending == total``)."""

    name: str
    directory: Path
    total: int  #: runs in the study
    ok: int  #: stored ok runs of the study
    failed: int  #: stored failed runs of the study
    skipped: int  #: runs already stored before this invocation (resumed)
    computed: int  #: runs computed by this invocation
    elapsed_s: float
    dry_run: bool = False
    failures: tuple[tuple[str, str], ...] = ()  #: (run_id, error) of this invocation
    unsettled: int = 0  #: stored ok runs whose window did not settle (flagged, not failed)
    set_aside: int = 0  #: stored runs moved out because they no longer belong to the study
    set_aside_dir: Path | None = None  #: where they went (``<study>/stale/<UTC time>/``)
    notes: tuple[str, ...] = ()  #: things the user should know (shared folder, --jobs capped)

    @property
    def pending(self) -> int:
        """Runs not stored yet (after fail-fast, an interruption or a dry run)."""
        return self.total - self.ok - self.failed

    @property
    def exit_status(self) -> int:
        """0 if no run of the study failed, else 1."""
        return 1 if self.failed else 0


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


def _dry_run(spec: StudySpec, directory: Path, force: bool, out: TextIO) -> StudyOutcome:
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


def _commit(directory: Path, records: list[RunRecord], timeseries_dt_s: float) -> None:
    """Store a finished chunk; ``timeseries_dt_s`` 0 records that histories were not kept."""
    histories = {r.run_id: r.timeseries for r in records if r.timeseries is not None}
    storage.write_runs(
        directory,
        [r.row() for r in records],
        histories or None,
        timeseries_dt_s=timeseries_dt_s,
        metrics_version=METRICS_VERSION,
    )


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


def _execute(
    spec: StudySpec,
    todo: list[RunSpec],
    directory: Path,
    bar: Progress,
    failures: list[tuple[str, str]],
    *,
    jobs: int,
    backend: str,
    scheduler: str | None,
    fail_fast: bool,
    run_timeout_s: float | None,
    simulate: SimulateFn | None,
) -> int:
    """Run ``todo`` and commit each finished chunk; returns how many runs were computed."""
    computed = 0

    parent = None if scheduler else os.getpid()  # a dask scheduler's workers are not ours

    def arguments(runs: list[RunSpec]) -> tuple[Any, ...]:
        keep = spec.timeseries
        return (runs, run_timeout_s, simulate, keep, spec.timeseries_dt_s, fail_fast, parent)

    with execution_context(backend, jobs, scheduler) as workers:
        parts = _tapered_chunks(todo, chunk_size(len(todo), workers), workers)
        results = supervised_chunks(  # a dead worker costs retries, not the study
            parts, workers, run_chunk, arguments, failed_record, ahead=1 if fail_fast else 2,
            backend=backend,
        )  # fmt: skip
        try:
            for records in results:
                _commit(directory, records, spec.timeseries_dt_s if spec.timeseries else 0.0)
                computed += len(records)
                failed = [(r.run_id, r.error) for r in records if not r.ok]
                failures.extend(failed[: max(0, MAX_FAILURES_KEPT - len(failures))])
                bar.update(len(records), len(failed))
                if fail_fast and failed:
                    break
        finally:
            results.close()  # cancels the chunks not finished (fail-fast, interrupt, error)
    return computed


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
    directory = storage.study_dir(results_root, spec.name)
    if dry_run:
        return _dry_run(spec, directory, force, out if out is not None else sys.stdout)
    ids = [run.run_id for run in spec.runs]
    started_utc, started = utc_now(), time.perf_counter()
    failures: list[tuple[str, str]] = []
    if directory.is_dir() and not os.access(directory, os.W_OK | os.X_OK):
        return _read_only(spec, directory, force or retry_failed)
    notes: list[str] = []
    if backend == "loky":
        jobs = _fit_jobs(spec, jobs, notes)
        if not _expects_runs(spec, directory, force, retry_failed):
            end_workers()  # any that `pipeline study` started before it read the study
        elif simulate is None:
            start_workers(jobs)  # they start while this process checks and repairs the folder
    shared = _shared_folder(spec, directory)
    if shared:
        notes.append(shared)
    with terminate_as_interrupt(), storage.study_lock(directory):
        versions = environment()  # now, while the workers start, not after the last run
        storage.repair(directory)
        previous = _previous_manifest(directory)
        storage.write_study_file(directory, spec.source_text)
        stale = storage.set_aside_stale(
            directory,
            set(ids),
            spec.timeseries_dt_s if spec.timeseries else None,
            metrics_version=METRICS_VERSION,
        )
        # --force recomputes every run into new parts, which supersede the stored rows as
        # they land: a kill at any moment leaves each run stored (old) or recomputed.
        # Sweeps and optimizations resume from what is stored, so theirs is forgotten first.
        replace_all = force and spec.sweep is None and spec.optimize is None
        if force and not replace_all:
            storage.retract(directory, ids)
        elif retry_failed:
            statuses = storage.run_statuses(directory)
            storage.retract(directory, [i for i in ids if statuses.get(i, "ok") != "ok"])
        done = set() if replace_all else storage.completed_run_ids(directory) & set(ids)
        todo = [run for run in spec.runs if run.run_id not in done]
        if spec.sweep is not None:  # chains resume at their first run not stored as ok
            from pipeline.execution.sweep import chain_tasks, execute_chains

            chains = chain_tasks(spec, directory)
            done = set(ids) - {run.run_id for task in chains for run in task.runs}
        bar = Progress(spec.name, len(ids), len(done), enabled=progress)
        computed, state = 0, "interrupted"  # unless the block below ends otherwise
        try:
            if spec.analysis == "stability":  # linearized only: no simulation, no workers
                from pipeline.execution.linear_maps import execute_stability

                computed = execute_stability(todo, directory, bar)
            elif spec.sweep is not None:
                computed = execute_chains(
                    spec, chains, directory, bar, failures, jobs=jobs, backend=backend,
                    scheduler=scheduler, fail_fast=fail_fast, run_timeout_s=run_timeout_s,
                    max_failures=MAX_FAILURES_KEPT, simulate=simulate,
                )  # fmt: skip
            elif todo:
                computed = _execute(
                    spec, todo, directory, bar, failures, jobs=jobs, backend=backend,
                    scheduler=scheduler, fail_fast=fail_fast, run_timeout_s=run_timeout_s,
                    simulate=simulate,
                )  # fmt: skip
            state = "finished"
        except PipelineError:
            state = "error"
            raise
        except Exception as error:
            state = "error"
            raise SimulationError(
                f"execution stopped ({type(error).__name__}: {error}); the finished runs "
                "are stored, rerun to resume"
            ) from error
        finally:
            with shielded():  # a signal now would leave no manifest: it waits for the writes
                bar.close()
                provenance = study_provenance(
                    spec, started_utc, state, versions, backend=backend, scheduler=scheduler,
                    jobs=jobs, force=force, fail_fast=fail_fast, run_timeout_s=run_timeout_s,
                )  # fmt: skip
                stored = _stored_runs(
                    storage.write_summary_table(directory, provenance, order=ids), ids
                )
                ok = sum(status == "ok" for status, _ in stored)
                failed = sum(status == "failed" for status, _ in stored)
                unsettled = count_unsettled(stored)[0]
                if state != "finished":  # stopped inside the loop: count what it did store
                    computed = max(computed, ok + failed - len(done))
                counts = {
                    "total": len(ids),
                    "ok": ok,
                    "failed": failed,
                    "pending": len(ids) - ok - failed,
                    "skipped": len(done),
                    "computed": computed,
                    "unsettled": unsettled,
                }
                storage.write_manifest(
                    directory, storage.with_sessions(previous, {**provenance, "counts": counts})
                )
    warning = unsettled_warning(spec.name, stored, spec.runs)
    if warning is not None:
        print(warning, file=sys.stderr)
    return StudyOutcome(
        name=spec.name,
        directory=directory,
        total=len(ids),
        ok=ok,
        failed=failed,
        skipped=len(done),
        computed=computed,
        elapsed_s=time.perf_counter() - started,
        failures=tuple(failures),
        unsettled=unsettled,
        set_aside=stale.runs,
        set_aside_dir=stale.directory,
        notes=tuple(notes),
    )


def _stored_runs(summary: Any, ids: list[str]) -> list[tuple[str, object]]:
    """``(status, settled)`` of each of ``ids`` in the summary table (settled None if absent)."""
    wanted = set(ids)
    run_ids, statuses = summary.column("run_id").to_pylist(), summary.column("status").to_pylist()
    settled = (
        summary.column("settled").to_pylist()
        if "settled" in summary.column_names
        else [None] * len(run_ids)
    )
    return [
        (status, flag)
        for run_id, status, flag in zip(run_ids, statuses, settled, strict=True)
        if run_id in wanted
    ]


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
    """Whether this invocation will likely run chunks in loky workers (start them early)."""
    if spec.sweep is not None or spec.analysis == "stability":
        return False
    return runs_expected(directory, spec.source_text, len(spec.runs), force, retry_failed)


def _previous_manifest(directory: Path) -> dict[str, Any] | None:
    """The manifest of the study's earlier invocations, None if none (or unreadable)."""
    try:
        return storage.read_manifest(directory)
    except PipelineError:
        return None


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
