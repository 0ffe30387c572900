"""The accuracy gate's reference runs, computed two at a time in worker processes.

The references (scipy's ``solve_ivp`` at rtol 1e-8 and 1e-10, through the Python
right-hand side) are most of the slow tests' time and independent of one another: the
gate's module submits every reference its selected tests will ask for at once, to two
spawned processes (spawned, not forked: the test process may hold the threads of earlier
tests' executors), and each test then waits for its own only. A reference asked for
outside that plan is computed in the test's own process. Under ``pytest -n`` the gate's
tests form one ``xdist_group``, so the process that plans their references runs them all.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterable
from concurrent.futures import Future, ProcessPoolExecutor

from pipeline.model.parameters import ModelParams


def reference_metrics(params: ModelParams) -> dict[str, object]:
    """Every metric of ``params`` simulated as given (its method and tolerances)."""
    from pipeline.metrics import compute_metrics
    from pipeline.model.simulate import simulate

    return compute_metrics(simulate(params, throw=True))


class ReferencePool:
    """The metrics of ``planned`` runs, computing in up to ``workers`` processes."""

    def __init__(self, planned: Iterable[ModelParams], workers: int = 2) -> None:
        runs = list(dict.fromkeys(planned))  # each once, in the order asked
        self._pool: ProcessPoolExecutor | None = None
        self._futures: dict[ModelParams, Future[dict[str, object]]] = {}
        if runs:
            self._pool = ProcessPoolExecutor(
                max_workers=max(1, min(workers, os.cpu_count() or 1, len(runs))),
                mp_context=multiprocessing.get_context("spawn"),
            )
            self._futures = {p: self._pool.submit(reference_metrics, p) for p in runs}

    def metrics(self, params: ModelParams) -> dict[str, object]:
        """The metrics of ``params``: from the pool if planned, else computed here."""
        future = self._futures.get(params)
        return future.result() if future is not None else reference_metrics(params)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
