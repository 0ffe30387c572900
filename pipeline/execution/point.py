"""One simulation point: the model's result and its metrics, as users and the runner see it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.metrics import compute_metrics, failed_metrics
from pipeline.model.parameters import ModelParams
from pipeline.model.result import SimulationResult
from pipeline.model.simulate import simulate


@dataclass(frozen=True)
class PointResult:
    """A simulation and the metrics computed from it.

    ``metrics`` maps every name of :data:`pipeline.metrics.METRIC_NAMES` to a
    number (NaN when failed) or, for ``regime``, a string (None when failed). The
    rest is the model's :class:`~pipeline.model.result.SimulationResult`, read
    through the properties below rather than copied.
    """

    simulation: SimulationResult
    metrics: dict[str, float | str | None]

    @property
    def status(self) -> str:
        """``"ok"`` or ``"failed"``."""
        return self.simulation.status

    @property
    def ok(self) -> bool:
        return self.simulation.ok

    @property
    def message(self) -> str:
        """Why the run failed ("" when ok)."""
        return self.simulation.message

    @property
    def params(self) -> ModelParams:
        return self.simulation.params

    @property
    def timeseries(self) -> dict[str, np.ndarray]:
        """:data:`~pipeline.model.result.TIMESERIES_NAMES` sampled every ``output_dt_s``."""
        return self.simulation.timeseries

    @property
    def n_steps(self) -> int:
        return self.simulation.n_steps

    @property
    def n_rhs(self) -> int:
        return self.simulation.n_rhs

    @property
    def wall_time_s(self) -> float:
        """Time the integration took [s]."""
        return self.simulation.wall_time_s


def simulate_params(
    params: ModelParams,
    *,
    time_limit_s: float | None = None,
    initial_state: np.ndarray | None = None,
) -> PointResult:
    """Simulate ``params`` and reduce it to metrics; solver failures become a failed result.

    ``initial_state``: start there instead of the model's initial state (sequential sweeps).
    """
    result = simulate(params, throw=False, time_limit_s=time_limit_s, initial_state=initial_state)
    return PointResult(result, compute_metrics(result) if result.ok else failed_metrics())
