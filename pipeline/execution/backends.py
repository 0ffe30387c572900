"""Where chunks of runs execute: loky processes or a dask cluster, and how runs are cut.

Both run the same task function in worker processes, and the supervisor
(:mod:`pipeline.execution.supervise`) hands results back as they finish, so the parent
writes each finished chunk at once. Math libraries are pinned to one thread per
worker: a 2-core machine running 2 workers must not start 2 x 2 BLAS or OpenMP threads
(loky's workers get :data:`SINGLE_THREAD_ENV` from the supervisor, dask's from here).
"""

from __future__ import annotations

import contextlib
import logging
import math
from collections.abc import Iterator, Sequence
from typing import TypeVar

from pipeline.errors import PipelineError

BACKENDS = ("loky", "dask")

#: Environment of the workers: one thread per math library.
SINGLE_THREAD_ENV = {
    name: "1"
    for name in (
        "OMP_NUM_THREADS",
        "OPENBLAS_NUM_THREADS",
        "MKL_NUM_THREADS",
        "BLIS_NUM_THREADS",
        "VECLIB_MAXIMUM_THREADS",
        "NUMBA_NUM_THREADS",
        "NUMEXPR_NUM_THREADS",
    )
}

#: Chunks per worker: enough that the workers stay busy to the end and the parent
#: writes parts often, few enough that each task carries many fast runs.
CHUNKS_PER_WORKER = 8
#: Largest chunk, so a long study commits its results at least every this many runs.
MAX_CHUNK_RUNS = 64

T = TypeVar("T")


def chunk_size(n_runs: int, workers: int) -> int:
    """Runs per task: about ``n_runs / (workers * 8)``, between 1 and 64."""
    return max(1, min(MAX_CHUNK_RUNS, math.ceil(n_runs / (max(1, workers) * CHUNKS_PER_WORKER))))


def chunks(items: Sequence[T], size: int) -> list[list[T]]:
    """``items`` cut into consecutive lists of ``size`` (the last may be shorter)."""
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


def check_backend(backend: str, scheduler: str | None) -> None:
    """Raise PipelineError for an unknown backend or a scheduler without dask."""
    if backend not in BACKENDS:
        raise PipelineError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if scheduler and backend != "dask":
        raise PipelineError("--scheduler needs --backend dask")


@contextlib.contextmanager
def _dask_client(jobs: int, scheduler: str | None) -> Iterator[int]:
    try:
        from distributed import Client, LocalCluster
    except ImportError as error:  # pragma: no cover - distributed is a dependency
        raise PipelineError(f"--backend dask needs the `distributed` package: {error}") from None
    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as error:
            raise PipelineError(f"cannot connect to dask scheduler {scheduler}: {error}") from None
        try:
            yield max(1, len(client.scheduler_info().get("workers", {})))
        finally:
            client.close()
        return
    cluster = LocalCluster(
        n_workers=jobs,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # None still takes 8787, and a second cluster then warns
        silence_logs=logging.ERROR,
        env=SINGLE_THREAD_ENV,
        # every death reported at once: the supervisor retries, as on loky
        scheduler_kwargs={"allowed_failures": 0},
    )
    try:
        with Client(cluster):
            yield jobs
    finally:
        cluster.close()


@contextlib.contextmanager
def execution_context(backend: str, jobs: int, scheduler: str | None = None) -> Iterator[int]:
    """The workers of ``backend`` for one study: yields how many to plan for (``jobs`` on
    loky, whose executor the supervisor starts; a dask cluster's workers, started here or
    found at ``scheduler``)."""
    check_backend(backend, scheduler)
    if backend == "loky":
        yield jobs
        return
    with _dask_client(jobs, scheduler) as workers:
        yield workers
