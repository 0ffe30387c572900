"""Running sequential sweeps: one chain per worker, each run from the previous run's end.

A chain's runs depend on each other, so a chain runs in order inside one worker
task and the chains run in parallel. Each finished chain is committed as one
part. Every ok row stores the state it ended in (``sweep_state``, JSON), so a
rerun resumes each chain at its first run not stored as ok, from the stored
state before it; a chain whose run fails stops there (the rest stay pending, and
a rerun retries from the failed run).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.execution.backends import execution_context, run_unordered
from pipeline.execution.progress import Progress
from pipeline.execution.records import RunRecord, run_one
from pipeline.storage import read_parts, retract, write_runs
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


def run_chain(
    task: ChainTask,
    time_limit_s: float | None,
    keep_timeseries: bool,
    timeseries_dt_s: float,
) -> list[RunRecord]:
    """Run one chain in order, carrying the state; stops after the first failed run."""
    from pipeline.execution.point import simulate_params
    from pipeline.model.continuation import carried_state, start_state

    state = None if task.state is None else np.array(task.state)
    records: list[RunRecord] = []
    for run in task.runs:
        if state is None:
            state = start_state(run.params, task.sweep.start)
        captured: dict[str, Any] = {}
        step = _continuing(simulate_params, state, captured)
        record = run_one(
            run,
            time_limit_s=time_limit_s,
            simulate=step,
            keep_timeseries=keep_timeseries,
            timeseries_dt_s=timeseries_dt_s,
        )
        place = task.sweep.steps[run.run_id]
        extra: dict[str, object] = {
            "sweep_chain": place.chain,
            "sweep_step": place.step,
            "sweep_branch": place.branch,
            "sweep_state": "",
        }
        if record.ok:
            state = carried_state(captured["result"].simulation)
            extra["sweep_state"] = json.dumps([float(v) for v in state])
        records.append(dataclasses.replace(record, extra=extra))
        if not record.ok:
            break
    return records


def execute_chains(
    spec: StudySpec,
    tasks: list[ChainTask],
    directory: Path,
    bar: Progress,
    failures: list[tuple[str, str]],
    *,
    jobs: int,
    backend: str,
    scheduler: str | None,
    fail_fast: bool,
    run_timeout_s: float | None,
    max_failures: int,
) -> int:
    """Run the chains in parallel and commit each as it ends; returns the runs computed."""
    computed = 0
    with execution_context(backend, jobs, scheduler) as workers:
        arguments = [(t, run_timeout_s, spec.timeseries, spec.timeseries_dt_s) for t in tasks]
        results = run_unordered(run_chain, arguments, workers)
        try:
            for records in results:
                histories = {r.run_id: r.timeseries for r in records if r.timeseries is not None}
                write_runs(directory, [r.row() for r in records], histories or None)
                computed += len(records)
                failed = [(r.run_id, r.error) for r in records if not r.ok]
                failures.extend(failed[: max(0, max_failures - len(failures))])
                bar.update(len(records), len(failed))
                if fail_fast and failed:
                    break
        finally:
            results.close()
    return computed
