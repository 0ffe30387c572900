"""``simulate(params)``: integrate the drill string and sample its histories."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from pipeline.errors import SimulationError
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import FAST_METHODS, RPM_TO_RAD_S, SCIPY_METHODS, ModelParams
from pipeline.model.result import TIMESERIES_NAMES, SimulationResult

#: What ``simulation.method = default`` means.
DEFAULT_METHOD = "fast"


class _WallClockExceeded(Exception):
    pass


def output_times(params: ModelParams) -> np.ndarray:
    """Sample times ``0, dt, 2 dt, …`` up to the duration (included when it lands on the grid)."""
    sim = params.simulation
    count = int(np.floor(sim.duration_s / sim.output_dt_s + 1e-9)) + 1
    return np.arange(count) * sim.output_dt_s


def resolve_method(params: ModelParams) -> str:
    """The integrator that ``simulation.method`` selects."""
    method = params.simulation.method
    return DEFAULT_METHOD if method == "default" else method


def simulate(
    params: ModelParams, *, throw: bool = True, time_limit_s: float | None = None
) -> SimulationResult:
    """Integrate ``params`` from the initial state over ``simulation.duration_s``.

    Parameters
    ----------
    params : the model, its solver settings and output sampling.
    throw : raise :class:`SimulationError` on failure; else return a result with
        ``status = "failed"`` and the reason in ``message``.
    time_limit_s : wall-clock budget [s]; exceeding it fails the run.
    """
    method = resolve_method(params)
    if method in FAST_METHODS:
        from pipeline.model.fast import simulate_fast

        result = simulate_fast(params, method=method, time_limit_s=time_limit_s)
    elif method in SCIPY_METHODS:
        result = _simulate_scipy(params, method, time_limit_s)
    else:  # parameters.CHOICES keeps this unreachable for validated params
        raise SimulationError(f"unknown integrator {method!r}")
    if throw and not result.ok:
        raise SimulationError(result.message)
    return result


def failed_result(
    params: ModelParams, message: str, method: str, partial: dict[str, np.ndarray] | None = None,
    *, n_steps: int = 0, n_rhs: int = 0, n_jac: int = 0, wall_time_s: float = 0.0,
) -> SimulationResult:
    """A failed run holding whatever was sampled before the failure."""
    series = partial or {name: np.empty(0) for name in TIMESERIES_NAMES}
    return SimulationResult(
        params=params, timeseries=series, status="failed", message=message, method=method,
        n_steps=n_steps, n_rhs=n_rhs, n_jac=n_jac, wall_time_s=wall_time_s,
    )


def _simulate_scipy(
    params: ModelParams, method: str, time_limit_s: float | None
) -> SimulationResult:
    ode = DrillStringODE(params)
    t_eval = output_times(params)
    limit_rad_s = params.simulation.divergence_rpm * RPM_TO_RAD_S
    lay = ode.layout
    started = time.perf_counter()
    deadline = None if time_limit_s is None else started + time_limit_s
    calls = 0

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        nonlocal calls
        calls += 1
        if deadline is not None and calls % 200 == 0 and time.perf_counter() > deadline:
            raise _WallClockExceeded
        return ode.rhs(t, y)

    def diverged(t: float, y: np.ndarray) -> float:
        speeds = y[lay.twist_rate]
        return limit_rad_s - max(abs(speeds[0]), abs(speeds[-1]))

    diverged.terminal = True  # type: ignore[attr-defined]
    options: dict[str, object] = {}
    if method in ("BDF", "Radau", "LSODA"):
        # LSODA takes only dense Jacobians; BDF and Radau take the sparse one.
        options["jac"] = ode.jacobian if method != "LSODA" else (
            lambda t, y: ode.jacobian(t, y).toarray()
        )
    try:
        solution = solve_ivp(
            rhs, (0.0, float(t_eval[-1])), ode.initial_state(), method=method, dense_output=True,
            rtol=params.simulation.rtol, atol=params.simulation.atol, events=diverged, **options,
        )
    except _WallClockExceeded:
        return failed_result(
            params, f"TimeoutError: run exceeded its {time_limit_s:g} s wall-time limit", method,
            n_rhs=calls, wall_time_s=time.perf_counter() - started,
        )
    wall = time.perf_counter() - started
    counters: dict[str, Any] = {"n_steps": int(solution.t.size - 1), "n_rhs": int(solution.nfev),
                                "n_jac": int(solution.njev), "wall_time_s": wall}
    t_done = t_eval[t_eval <= solution.t[-1]]
    # dense_output=True: scipy always builds ``sol``.
    series = ode.outputs(t_done, solution.sol(t_done))
    if solution.status == 1:
        return failed_result(
            params, f"diverged: a rotary speed exceeded {params.simulation.divergence_rpm:g} RPM "
            f"at t = {solution.t_events[0][0]:.3f} s", method, series, **counters)
    if solution.status != 0:
        return failed_result(params, f"solver failed: {solution.message}", method, series,
                             **counters)
    if not all(np.all(np.isfinite(values)) for values in series.values()):
        return failed_result(params, "non-finite state", method, series, **counters)
    return SimulationResult(params=params, timeseries=series, method=method, **counters)
