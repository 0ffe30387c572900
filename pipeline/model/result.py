"""The outcome of one time integration: sampled histories plus solver status."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.model.parameters import ModelParams

#: Sampled histories of every result, in this order, all of equal length.
TIMESERIES_NAMES = (
    "t_s",
    "top_rpm",
    "bit_rpm",
    "top_angle_rad",
    "bit_angle_rad",
    "torque_top_knm",
    "tob_knm",
    "wob_kn",
    "hook_kn",
    "rop_m_h",
    "penetration_m",
)


@dataclass(frozen=True)
class SimulationResult:
    """Time histories sampled every ``simulation.output_dt_s`` and how the solver fared.

    ``timeseries`` maps each of :data:`TIMESERIES_NAMES` to a 1-D float array of
    the same length (a failed run holds what was computed before the failure,
    possibly nothing). ``status`` is ``"ok"`` or ``"failed"``.
    """

    params: ModelParams
    timeseries: dict[str, np.ndarray]
    status: str = "ok"
    message: str = ""
    method: str = ""
    n_steps: int = 0  #: accepted steps
    n_rhs: int = 0  #: right-hand-side evaluations
    n_jac: int = 0  #: Jacobian evaluations
    wall_time_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "ok"
