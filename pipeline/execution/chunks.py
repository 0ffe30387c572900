"""Running a study's independent runs: cut into chunks, run on the workers, each finished
chunk committed before the next is looked at (grid and sensitivity studies).

A kill at any moment loses at most the chunks in flight, and a rerun computes exactly
the runs no part records. Also the dry run's listing of such a study.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any, TextIO

from pipeline import storage
from pipeline.execution.backends import chunk_size, chunks, execution_context
from pipeline.execution.eta import SPREAD_MIN_RUNS, spread_order
from pipeline.execution.records import failed_record, run_chunk
from pipeline.execution.session import Session, StudyOutcome
from pipeline.execution.supervise import supervised_chunks
from pipeline.study.types import RunSpec, StudySpec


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


def tapered_chunks(runs: list[RunSpec], size: int, workers: int) -> list[list[RunSpec]]:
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
        session.bar.workers = workers
        # spread over the study: the first runs to finish are a sample of all (for the ETA)
        spread = todo if fail_fast or len(todo) < SPREAD_MIN_RUNS else spread_order(todo)
        parts = tapered_chunks(spread, chunk_size(len(spread), workers), workers)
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
