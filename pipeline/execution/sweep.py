"""Running sequential sweeps: chains in parallel, each run from the previous run's end.

A chain's runs depend on each other, so the chains advance a step at a time: every
live chain's next run is a worker task, and a chain's next step starts from the state
its last step returned. Steps run under the study's worker supervision, so a step that
kills its worker is retried alone and then stored as failed ("worker died: ..."), and
its chain stops there. Each wave of steps is committed as one part. Every ok row
stores the state it ended in (``sweep_state``, JSON), so a rerun resumes each chain at
its first run not stored as ok, from the stored state before it; a chain whose run
fails stops there (the rest stay pending, and a rerun retries from the failed run).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.execution.backends import execution_context
from pipeline.execution.records import RunRecord, failed_record, run_one
from pipeline.execution.session import Session
from pipeline.execution.supervise import exit_with_parent, supervised_chunks
from pipeline.storage import read_parts, retract
from pipeline.study.sweep import SweepSpec
from pipeline.study.types import RunSpec, StudySpec

#: Columns a sweep adds to every stored row.
SWEEP_COLUMNS = ("sweep_chain", "sweep_step", "sweep_branch", "sweep_state")


@dataclasses.dataclass(frozen=True)
class ChainTask:
    """What a worker needs to continue one chain."""

    runs: tuple[RunSpec, ...]  #: the chain's remaining runs, in order
    state: tuple[float, ...] | None  #: carried state before the first (None: the chain's start)
    sweep: SweepSpec


def chain_tasks(spec: StudySpec, directory: Path) -> list[ChainTask]:
    """The unfinished part of every chain; stored rows of the runs to redo are retracted."""
    sweep = spec.sweep
    assert sweep is not None  # noqa: S101 - callers check; a programming error otherwise
    stored = read_parts(directory)
    ok_state: dict[str, str] = {}
    if "sweep_state" in stored.columns:
        ok = stored[stored["status"] == "ok"]
        ok_state = dict(zip(ok["run_id"], ok["sweep_state"], strict=True))
    by_id = {run.run_id: run for run in spec.runs}
    tasks: list[ChainTask] = []
    redo: list[str] = []
    for chain in sweep.chains:
        first = next((i for i, rid in enumerate(chain) if not ok_state.get(rid)), None)
        if first is None:
            continue
        state = None
        if first > 0:
            state = tuple(json.loads(ok_state[chain[first - 1]]))
        redo.extend(rid for rid in chain[first:] if rid in set(stored["run_id"]))
        tasks.append(ChainTask(tuple(by_id[rid] for rid in chain[first:]), state, sweep))
    if redo:
        retract(directory, redo)
    return tasks


def _continuing(simulate: Any, state: np.ndarray, captured: dict[str, Any]) -> Any:
    """A simulate function for :func:`run_one` that starts at ``state`` and keeps its result."""

    def step(params: Any, *, time_limit_s: float | None = None) -> Any:
        result = simulate(params, time_limit_s=time_limit_s, initial_state=state)
        captured["result"] = result
        return result

    return step


def _place_columns(sweep: SweepSpec, run_id: str) -> dict[str, object]:
    """The sweep columns of a step's row; ``sweep_state`` empty until the step ends ok."""
    place = sweep.steps[run_id]
    return {
        "sweep_chain": place.chain,
        "sweep_step": place.step,
        "sweep_branch": place.branch,
        "sweep_state": "",
    }


def run_chain(
    task: ChainTask,
    time_limit_s: float | None,
    keep_timeseries: bool,
    timeseries_dt_s: float,
    simulate: Callable[..., Any] | None = None,
    parent_pid: int | None = None,
) -> list[RunRecord]:
    """Run one chain in order, carrying the state; stops after the first failed run.

    ``simulate(params, time_limit_s=..., initial_state=...)``: the simulation (default
    :func:`~pipeline.execution.point.simulate_params`). In a worker, ``parent_pid`` makes
    the worker exit when the study's process dies.
    """
    from pipeline.execution.point import simulate_params
    from pipeline.model.continuation import carried_state, start_state

    if parent_pid is not None:
        exit_with_parent(parent_pid)
    continued = simulate_params if simulate is None else simulate

    state = None if task.state is None else np.array(task.state)
    records: list[RunRecord] = []
    for run in task.runs:
        if state is None:
            state = start_state(run.params, task.sweep.start)
        captured: dict[str, Any] = {}
        step = _continuing(continued, state, captured)
        record = run_one(
            run,
            time_limit_s=time_limit_s,
            simulate=step,
            keep_timeseries=keep_timeseries,
            timeseries_dt_s=timeseries_dt_s,
        )
        extra = _place_columns(task.sweep, run.run_id)
        if record.ok:
            state = carried_state(captured["result"].simulation)
            extra["sweep_state"] = json.dumps([float(v) for v in state])
        records.append(dataclasses.replace(record, extra=extra))
        if not record.ok:
            break
    return records


def execute_chains(session: Session, tasks: list[ChainTask]) -> None:
    """Advance every chain a step at a time, in parallel; commit each wave of steps.

    A chain stops at its first failed step (the rest stay pending, as a rerun resumes
    them from the failed step).
    """
    spec, options = session.spec, session.options
    parent = session.parent_pid
    live = list(tasks)
    step_of: dict[str, ChainTask] = {}  # run id of a live chain's next step -> its chain

    def arguments(runs: list[RunSpec]) -> tuple[Any, ...]:
        task = dataclasses.replace(step_of[runs[0].run_id], runs=tuple(runs))
        return (task, options.run_timeout_s, spec.timeseries, spec.timeseries_dt_s,
                options.simulate, parent)  # fmt: skip

    def failed(run: RunSpec, reason: str) -> RunRecord:  # a step that killed its worker
        extra = _place_columns(step_of[run.run_id].sweep, run.run_id)
        return dataclasses.replace(failed_record(run, reason), extra=extra)

    with execution_context(options.backend, options.jobs, options.scheduler) as workers:
        while live:
            step_of.clear()
            step_of.update((task.runs[0].run_id, task) for task in live)
            results = supervised_chunks(
                [[task.runs[0]] for task in live], workers, run_chain, arguments, failed,
                ahead=1, backend=options.backend,
            )  # fmt: skip
            following: list[ChainTask] = []
            ended: list[RunRecord] = []
            try:
                for (record,) in results:  # one step a task
                    ended.append(record)
                    task = step_of[record.run_id]
                    if record.ok and len(task.runs) > 1:
                        state = tuple(json.loads(str(record.extra["sweep_state"])))
                        following.append(dataclasses.replace(task, runs=task.runs[1:], state=state))
                    if options.fail_fast and not record.ok:
                        following = []
                        break
            finally:
                results.close()
            # One part per wave of steps: a study of long chains is not thousands of files.
            session.commit(ended)
            live = following
