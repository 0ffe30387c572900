"""``simulate(params)``: integrate the drill string and sample its histories."""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.errors import SimulationError
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.methods import FAST_METHODS, INTEGRATORS, SCIPY_METHODS
from pipeline.model.parameters import RPM_TO_RAD_S, ModelParams
from pipeline.model.result import Deadline, SimulationResult, failed_result, output_times

#: What ``simulation.method = default`` means.
DEFAULT_METHOD = "fast"


def scipy_solver(method: str) -> type:
    """scipy's ``OdeSolver`` class of a registered reference method (imported when first used:
    a worker running the compiled path never loads scipy.integrate)."""
    import scipy.integrate

    solver: type = getattr(scipy.integrate, INTEGRATORS[method].kernel)
    return solver


def resolve_method(params: ModelParams) -> str:
    """The integrator that ``simulation.method`` selects."""
    method = params.simulation.method
    return DEFAULT_METHOD if method == "default" else method


def simulate(
    params: ModelParams,
    *,
    throw: bool = True,
    time_limit_s: float | None = None,
    initial_state: np.ndarray | None = None,
) -> SimulationResult:
    """Integrate ``params`` from the initial state over ``simulation.duration_s``.

    Parameters
    ----------
    params : the model, its solver settings and output sampling.
    throw : raise :class:`SimulationError` on failure; else return a result with
        ``status = "failed"`` and the reason in ``message``.
    time_limit_s : wall-clock budget [s]; exceeding it fails the run (its histories so
        far kept), checked within about a quarter of a second on the compiled path and
        after every step on scipy's.
    initial_state : state vector at t = 0 (``DrillStringODE`` layout); default the
        model's initial state (``simulation.initial_rpm``, no twist).
    """
    if initial_state is not None:
        _check_initial_state(params, initial_state)
    deadline = Deadline(time_limit_s)
    method = resolve_method(params)
    if method in FAST_METHODS:
        from pipeline.model.fast import simulate_fast  # numba loads only when a run needs it

        result = simulate_fast(
            params, method=method, deadline=deadline, initial_state=initial_state
        )
    elif method in SCIPY_METHODS:
        result = _simulate_scipy(params, method, deadline, initial_state)
    else:  # parameters.CHOICES keeps this unreachable for validated params
        raise SimulationError(f"unknown integrator {method!r}")
    if throw and not result.ok:
        raise SimulationError(result.message)
    return result


def _check_initial_state(params: ModelParams, state: np.ndarray) -> None:
    size = 2 * (2 * params.string.n_elements + 1) + 1
    shape = np.shape(state)
    if shape != (size,) or not np.all(np.isfinite(state)):
        raise SimulationError(
            f"initial_state must hold {size} finite numbers for {params.string.n_elements} "
            f"elements, got shape {shape}"
        )


def _simulate_scipy(
    params: ModelParams,
    method: str,
    deadline: Deadline,
    initial_state: np.ndarray | None = None,
) -> SimulationResult:
    """Step scipy's solver by hand: samples are taken from each step's interpolant as the
    step passes them, so memory stays at the sampled histories (``solve_ivp`` with
    ``dense_output`` keeps every step's interpolant: gigabytes on fine meshes), and the
    accepted steps, the divergence limit and the wall clock are checked per step."""
    ode = DrillStringODE(params)
    t_eval = output_times(params)
    limit_rad_s = params.simulation.divergence_rpm * RPM_TO_RAD_S
    lay = ode.layout
    options: dict[str, object] = {}
    if method in ("BDF", "Radau", "LSODA"):
        # LSODA takes only dense Jacobians; BDF and Radau take the sparse one.
        options["jac"] = (
            ode.jacobian if method != "LSODA" else (lambda t, y: ode.jacobian(t, y).toarray())
        )
    solver = scipy_solver(method)(
        ode.rhs,
        0.0,
        ode.initial_state() if initial_state is None else np.array(initial_state, dtype=float),
        float(t_eval[-1]),
        rtol=params.simulation.rtol,
        atol=params.simulation.atol,
        **options,
    )
    states = np.empty((ode.layout.size, t_eval.size))
    states[:, 0] = solver.y
    done, steps, message = 1, 0, ""
    while solver.status == "running":
        if solver.step() is not None or solver.status == "failed":
            message = f"solver failed: {solver.message}"
            break
        steps += 1
        upto = int(np.searchsorted(t_eval, solver.t, side="right"))
        if upto > done:
            states[:, done:upto] = solver.dense_output()(t_eval[done:upto])
            done = upto
        speeds = solver.y[lay.twist_rate]
        if not np.all(np.isfinite(solver.y)):
            message = "non-finite state"
        elif max(abs(speeds[0]), abs(speeds[-1])) > limit_rad_s:
            message = (
                f"diverged: a rotary speed exceeded {params.simulation.divergence_rpm:g} "
                f"RPM at t = {solver.t:.3f} s"
            )
        elif deadline.expired():
            message = deadline.message
        if message:
            break
    counters: dict[str, Any] = {
        "n_steps": steps,
        "n_rhs": int(solver.nfev),
        "n_jac": int(solver.njev),
        "wall_time_s": deadline.elapsed_s(),
    }
    series = ode.outputs(t_eval[:done], states[:, :done])
    if message:
        return failed_result(params, message, method, series, **counters)
    return SimulationResult(
        params=params,
        timeseries=series,
        method=method,
        final_state=states[:, done - 1].copy(),
        **counters,
    )
