"""One study session, whatever the study's kind: lock, repair, stale runs, commit,
summary and manifest, written once.

:func:`run_session` holds the study folder's lock for the whole invocation; repairs
what a killed writer left; stores the study file; sets aside the stored runs that no
longer belong (another study file, model or metrics version, histories' step); forgets
what ``--force`` / ``--retry-failed`` ask to recompute; lets the kind's executor
(:mod:`pipeline.execution.kinds`) plan and run; maps an unexpected error to one
:class:`~pipeline.errors.SimulationError` line; and, shielded from signals whatever
happened, compacts the parts into the summary and writes the manifest with this
invocation's counts. :meth:`Session.commit` is the one path by which a finished batch
of runs is stored (its histories' step and the metrics version recorded in the part).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, TextIO

from pipeline import storage  # its modules (pyarrow) load when first used, after the workers start
from pipeline.errors import PipelineError, SimulationError
from pipeline.execution.progress import Progress
from pipeline.execution.provenance import environment, study_provenance, utc_now
from pipeline.execution.records import RunRecord, SimulateFn
from pipeline.execution.settling import count_unsettled
from pipeline.execution.supervise import shielded, terminate_as_interrupt
from pipeline.metrics.names import METRICS_VERSION
from pipeline.study.types import StudySpec

#: Failure messages an outcome keeps for the command line to show.
MAX_FAILURES_KEPT = 20


@dataclass(frozen=True)
class Options:
    """How one invocation runs a study (the ``pipeline study`` options)."""

    results_root: Path = Path("results")
    jobs: int = 2
    backend: str = "loky"
    scheduler: str | None = None
    force: bool = False
    retry_failed: bool = False
    fail_fast: bool = False
    run_timeout_s: float | None = 600.0
    progress: bool = True
    simulate: SimulateFn | None = None

    def provenance(self) -> dict[str, Any]:
        """The options a manifest records, in their order."""
        return {
            "backend": self.backend,
            "scheduler": self.scheduler,
            "jobs": self.jobs,
            "force": self.force,
            "fail_fast": self.fail_fast,
            "run_timeout_s": self.run_timeout_s,
        }


@dataclass
class Session:
    """One invocation of a study, while it holds the folder's lock."""

    spec: StudySpec
    directory: Path
    options: Options
    order: list[str]  #: run ids of the study, in the summary's order (an executor may extend it)
    total: int  #: runs the study counts (an optimization: its budget and reference)
    bar: Progress
    replacing: bool = False  #: --force recomputes every run into parts that supersede the old
    done_before: int | None = None  #: runs stored before this invocation, when known up front
    computed: int = 0
    failures: list[tuple[str, str]] = field(default_factory=list)
    manifest: dict[str, Any] = field(default_factory=dict)  #: blocks an executor adds
    work: Any = None  #: what the executor planned (the runs to do, chains, its store)
    lines: list[str] = field(default_factory=list)  #: what the command line prints after

    @property
    def parent_pid(self) -> int | None:
        """The pid workers die with (None for a dask scheduler's workers: not ours)."""
        import os

        return None if self.options.scheduler else os.getpid()

    def write(
        self,
        rows: Sequence[Mapping[str, object]],
        histories: Mapping[str, Mapping[str, Any]] | None = None,
    ) -> None:
        """Store ``rows`` (and their histories) as one part: the one commit path."""
        spec = self.spec
        storage.write_runs(
            self.directory,
            rows,
            histories or None,
            timeseries_dt_s=spec.timeseries_dt_s if spec.timeseries else 0.0,
            metrics_version=METRICS_VERSION,
        )

    def commit(
        self, records: Sequence[RunRecord], rows: Sequence[Mapping[str, object]] | None = None
    ) -> None:
        """Store a finished batch of runs (``rows``: their rows, if not ``record.row()``),
        count them, keep their failures and move the progress on."""
        if not records:
            return
        histories = {r.run_id: r.timeseries for r in records if r.timeseries is not None}
        self.write([r.row() for r in records] if rows is None else rows, histories)
        self.computed += len(records)
        failed = [(r.run_id, r.error) for r in records if not r.ok]
        self.failures.extend(failed[: max(0, MAX_FAILURES_KEPT - len(self.failures))])
        self.bar.update(len(records), len(failed), records)


class Executor(Protocol):
    """How a kind of study runs inside a :class:`Session` (:mod:`pipeline.execution.kinds`)."""

    @property
    def noun(self) -> str:
        """What its runs are called in messages ("runs", "evaluations")."""
        ...

    @property
    def pooled(self) -> bool:
        """Its independent runs go to loky workers in chunks (started early)."""
        ...

    @property
    def planned(self) -> bool:
        """Every run is known before it starts (an optimization asks as it goes)."""
        ...

    @property
    def retry_failed(self) -> bool:
        """``--retry-failed`` applies."""
        ...

    @property
    def replaces_on_force(self) -> bool:
        """Under ``--force`` its runs are recomputed into new parts that supersede the
        stored ones as they land (a kill leaves each run stored or recomputed); otherwise
        the stored runs are forgotten first (a sweep or optimization resumes from them)."""
        ...

    def total(self, spec: StudySpec) -> int:
        """The runs the study counts (an optimization: its budget, and its reference point
        when that lies outside the bounds)."""
        ...

    def belonging(self, spec: StudySpec, directory: Path) -> tuple[set[str], float | None]:
        """The stored run ids that belong to the study, and the histories' step they must
        have (None: not checked); the others are set aside."""
        ...

    def plan(self, session: Session) -> None:
        """After the folder is clean: what is done, what to run, the progress bar."""
        ...

    def execute(self, session: Session) -> None:
        """Run what :meth:`plan` found missing, committing each finished batch."""
        ...

    def finish(self, session: Session) -> None:
        """Shielded, after the summary: blocks of the manifest, lines for the user."""
        ...

    def dry_run(self, spec: StudySpec, directory: Path, force: bool, out: TextIO) -> StudyOutcome:
        """Print what an invocation would run to ``out``; run and write nothing."""
        ...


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
    lines: tuple[str, ...] = ()  #: what the kind says after the counts (an optimum found)

    @property
    def pending(self) -> int:
        """Runs not stored yet (after fail-fast, an interruption or a dry run)."""
        return self.total - self.ok - self.failed

    @property
    def exit_status(self) -> int:
        """0 if no run of the study failed, else 1."""
        return 1 if self.failed else 0


def _previous_manifest(directory: Path) -> dict[str, Any] | None:
    """The manifest of the study's earlier invocations, None if none (or unreadable)."""
    try:
        return storage.read_manifest(directory)
    except PipelineError:
        return None


def _stored_runs(summary: Any, ids: Sequence[str]) -> list[tuple[str, object]]:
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


def run_session(
    spec: StudySpec,
    directory: Path,
    executor: Executor,
    options: Options,
    notes: Sequence[str] = (),
) -> tuple[StudyOutcome, list[tuple[str, object]]]:
    """Run one invocation of ``spec`` in ``directory`` with ``executor`` (see module doc).

    Returns the outcome and the ``(status, settled)`` of the study's stored runs.
    """
    started_utc, started = utc_now(), time.perf_counter()
    with terminate_as_interrupt(), storage.study_lock(directory):
        versions = environment()  # now, while the workers start, not after the last run
        storage.repair(directory)
        previous = _previous_manifest(directory)
        storage.write_study_file(directory, spec.source_text)
        belonging, step = executor.belonging(spec, directory)
        stale = storage.set_aside_stale(directory, belonging, step, metrics_version=METRICS_VERSION)
        ids = [run.run_id for run in spec.runs]
        replacing = options.force and executor.replaces_on_force
        if options.force and not replacing:
            storage.retract(directory, ids if executor.planned else list(belonging))
        elif options.retry_failed:
            statuses = storage.run_statuses(directory)
            storage.retract(directory, [i for i in ids if statuses.get(i, "ok") != "ok"])
        placeholder = Progress(spec.name, 0, enabled=False)  # the plan sets the real one
        session = Session(spec, directory, options, list(ids), len(ids), placeholder, replacing)
        executor.plan(session)
        state = "interrupted"  # unless the block below ends otherwise
        try:
            executor.execute(session)
            state = "finished"
        except PipelineError:
            state = "error"
            raise
        except Exception as error:
            state = "error"
            stopped = "optimization" if executor.noun == "evaluations" else "execution"
            raise SimulationError(
                f"{stopped} stopped ({type(error).__name__}: {error}); the finished "
                f"{executor.noun} are stored, rerun to resume"
            ) from error
        finally:
            with shielded():  # a signal now would leave no manifest: it waits for the writes
                session.bar.close()
                provenance = study_provenance(
                    spec, started_utc, state, versions, **options.provenance()
                )
                summary = storage.write_summary_table(directory, provenance, order=session.order)
                stored = _stored_runs(summary, session.order)
                ok = sum(status == "ok" for status, _ in stored)
                failed = sum(status == "failed" for status, _ in stored)
                if session.done_before is None:
                    skipped = ok + failed - session.computed
                else:
                    skipped = session.done_before
                    if state != "finished":  # stopped inside the loop: count what it stored
                        session.computed = max(session.computed, ok + failed - skipped)
                counts = {
                    "total": session.total,
                    "ok": ok,
                    "failed": failed,
                    "pending": session.total - ok - failed,
                    "skipped": skipped,
                    "computed": session.computed,
                    "unsettled": count_unsettled(stored)[0],
                }
                executor.finish(session)
                this = {**provenance, "counts": counts, **session.manifest}
                storage.write_manifest(directory, storage.with_sessions(previous, this))
    outcome = StudyOutcome(
        name=spec.name,
        directory=directory,
        total=session.total,
        ok=ok,
        failed=failed,
        skipped=skipped,
        computed=session.computed,
        elapsed_s=time.perf_counter() - started,
        failures=tuple(session.failures),
        unsettled=int(counts["unsettled"]),
        set_aside=stale.runs,
        set_aside_dir=stale.directory,
        notes=tuple(notes),
        lines=tuple(session.lines),
    )
    return outcome, stored
