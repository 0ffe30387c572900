"""The outcome of one time integration: sampled histories plus solver status.

The helpers every integration path shares live here too, so each failure is
detected once, by the path that meets it, and worded once: the output times,
the wall-clock budget (:class:`Deadline`) and the failed result.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pipeline.model.parameters import RAD_S_TO_RPM, SECONDS_PER_HOUR, ModelParams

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
    "bit_lift_mm",  # the bit's height above the hole bottom (0 on bottom, always for a locked bit)
    "friction_torque_knm",  # the wall friction's torque on the whole string (0 without friction)
)

#: Each history's stored unit as a factor on the SI quantity the integrators sample
#: (rad/s → RPM, N m → kN m, N → kN, m/s → m/h, m → mm): both integrator families, the
#: scipy reference (``DrillStringODE.outputs``) and the compiled kernels, scale by it.
HISTORY_SCALES: dict[str, float] = {
    "t_s": 1.0,
    "top_rpm": RAD_S_TO_RPM,
    "bit_rpm": RAD_S_TO_RPM,
    "top_angle_rad": 1.0,
    "bit_angle_rad": 1.0,
    "torque_top_knm": 1e-3,
    "tob_knm": 1e-3,
    "wob_kn": 1e-3,
    "hook_kn": 1e-3,
    "rop_m_h": SECONDS_PER_HOUR,
    "penetration_m": 1.0,
    "bit_lift_mm": 1e3,
    "friction_torque_knm": 1e-3,
}

#: Columns of :attr:`SimulationResult.contact_events`, one row per lift-off or touch-down.
CONTACT_EVENT_COLUMNS = ("t_s", "kind", "bit_speed_m_s", "impulse_n_s")
#: ``kind`` of a lift-off and of a touch-down (an impact) in ``contact_events``.
LIFT_OFF, TOUCH_DOWN = -1.0, 1.0


def no_contact_events() -> np.ndarray:
    """An empty ``contact_events`` table."""
    return np.empty((0, len(CONTACT_EVENT_COLUMNS)))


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
    #: state vector at the last sample (``DrillStringODE`` layout), for runs continued
    #: from where this one ended (sequential sweeps); None for a failed run
    final_state: np.ndarray | None = field(default=None, compare=False, repr=False)
    #: bit lift-offs and touch-downs under ``bit.contact = unilateral``, one row each
    #: (:data:`CONTACT_EVENT_COLUMNS`): time [s], kind (:data:`LIFT_OFF` or
    #: :data:`TOUCH_DOWN`), the bit's downward speed just before [m/s] and the impulse
    #: on the bit [N s] (upward impulses negative; 0 at a lift-off)
    contact_events: np.ndarray = field(default_factory=no_contact_events, compare=False, repr=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def output_times(params: ModelParams) -> np.ndarray:
    """Sample times ``0, dt, 2 dt, …`` up to the duration (included when it lands on the grid)."""
    sim = params.simulation
    count = int(np.floor(sim.duration_s / sim.output_dt_s + 1e-9)) + 1
    return np.arange(count) * sim.output_dt_s


@dataclass(frozen=True)
class Deadline:
    """A run's wall-clock budget, started when the run starts; ``limit_s = None``: none."""

    limit_s: float | None
    started: float = field(default_factory=time.perf_counter)

    def elapsed_s(self) -> float:
        return time.perf_counter() - self.started

    def remaining_s(self) -> float:
        """Seconds left (infinite without a limit)."""
        return np.inf if self.limit_s is None else self.limit_s - self.elapsed_s()

    def expired(self) -> bool:
        return self.remaining_s() < 0.0

    @property
    def message(self) -> str:
        """How a run that ran out of time fails (the one wording, whichever path met it)."""
        return f"TimeoutError: run exceeded its {self.limit_s:g} s wall-time limit"


def failed_result(
    params: ModelParams,
    message: str,
    method: str,
    partial: dict[str, np.ndarray] | None = None,
    *,
    n_steps: int = 0,
    n_rhs: int = 0,
    n_jac: int = 0,
    wall_time_s: float = 0.0,
    contact_events: np.ndarray | None = None,
) -> SimulationResult:
    """A failed run holding whatever was sampled before the failure."""
    series = partial or {name: np.empty(0) for name in TIMESERIES_NAMES}
    return SimulationResult(
        params=params,
        timeseries=series,
        status="failed",
        message=message,
        method=method,
        n_steps=n_steps,
        n_rhs=n_rhs,
        n_jac=n_jac,
        wall_time_s=wall_time_s,
        contact_events=no_contact_events() if contact_events is None else contact_events,
    )
