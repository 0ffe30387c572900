"""How each kind of study runs: the execution room's table, keyed by
:data:`pipeline.study.kinds.KINDS`' names.

Every entry is an :class:`~pipeline.execution.session.Executor` that
:func:`~pipeline.execution.session.run_session` drives: which stored runs belong, the
plan, the execution, and what the manifest and the command line add. ``pipeline study``,
:func:`pipeline.api.run_study` and the worker pool look the kind up here; nothing
branches on a study's sections.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from pipeline import storage
from pipeline.execution.chunks import dry_run, execute_chunks
from pipeline.execution.linear_maps import execute_stability
from pipeline.execution.optimize import OptimizeExecutor
from pipeline.execution.progress import Progress
from pipeline.execution.session import Executor, Session, StudyOutcome
from pipeline.execution.sweep import chain_tasks, execute_chains
from pipeline.study.types import StudySpec


@dataclass(frozen=True)
class Planned:
    """A study whose runs are all known up front, each stored once: the runs not stored
    yet are run in chunks on the workers (grid, sensitivity), linearized in this process
    (stability), or stepped along their chains (sweep)."""

    how: str  #: "chunks", "stability" or "chains"
    noun: str = "runs"
    planned: bool = True
    retry_failed: bool = True

    @property
    def pooled(self) -> bool:
        return self.how == "chunks"

    @property
    def replaces_on_force(self) -> bool:
        return self.how != "chains"  # chains resume at their first run not stored as ok

    def total(self, spec: StudySpec) -> int:
        return len(spec.runs)

    def belonging(self, spec: StudySpec, directory: Path) -> tuple[set[str], float | None]:
        return {run.run_id for run in spec.runs}, spec.timeseries_dt_s if spec.timeseries else None

    def plan(self, session: Session) -> None:
        spec, ids = session.spec, set(session.order)
        done = set() if session.replacing else storage.completed_run_ids(session.directory) & ids
        if self.how == "chains":  # chains resume at their first run not stored as ok
            session.work = chain_tasks(spec, session.directory)
            done = ids - {run.run_id for task in session.work for run in task.runs}
        else:
            session.work = [run for run in spec.runs if run.run_id not in done]
        session.done_before = len(done)
        costed = session.work if self.how == "chunks" else []  # others: ETA from runs per second
        session.bar = Progress(
            spec.name, len(ids), len(done), enabled=session.options.progress, runs=costed
        )

    def execute(self, session: Session) -> None:
        if self.how == "stability":  # linearized only: no simulation, no workers
            execute_stability(session.work, session)
        elif self.how == "chains":
            execute_chains(session, session.work)
        elif session.work:
            execute_chunks(session, session.work)

    def finish(self, session: Session) -> None:
        return None

    def dry_run(self, spec: StudySpec, directory: Path, force: bool, out: TextIO) -> StudyOutcome:
        return dry_run(spec, directory, force, out)


#: Every kind of study, how it runs.
EXECUTORS: dict[str, Executor] = {
    "grid": Planned("chunks"),
    "sweep": Planned("chains"),
    "stability": Planned("stability"),
    "optimize": OptimizeExecutor(),
    "sensitivity": Planned("chunks"),
}
