"""One simulation point: the model run and its metrics, as users and the runner see it."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pipeline.metrics import compute_metrics, failed_metrics
from pipeline.model.parameters import ModelParams
from pipeline.model.simulate import simulate


@dataclass(frozen=True)
class PointResult:
    """Status, metrics and time histories of one run.

    ``metrics`` maps every name of :data:`pipeline.metrics.METRIC_NAMES` to a
    number (NaN when failed) or, for ``regime``, a string (None when failed);
    ``timeseries`` maps :data:`pipeline.model.result.TIMESERIES_NAMES` to arrays
    sampled every ``simulation.output_dt_s``.
    """

    status: str
    message: str
    metrics: dict[str, float | str | None]
    timeseries: dict[str, np.ndarray]
    params: ModelParams
    wall_time_s: float
    n_steps: int
    n_rhs: int

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def simulate_params(params: ModelParams, *, time_limit_s: float | None = None) -> PointResult:
    """Simulate ``params`` and reduce it to metrics; solver failures become a failed result."""
    started = time.perf_counter()
    result = simulate(params, throw=False, time_limit_s=time_limit_s)
    metrics = compute_metrics(result) if result.ok else failed_metrics()
    return PointResult(
        status=result.status,
        message=result.message,
        metrics=metrics,
        timeseries=result.timeseries,
        params=params,
        wall_time_s=time.perf_counter() - started,
        n_steps=result.n_steps,
        n_rhs=result.n_rhs,
    )
