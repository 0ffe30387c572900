"""``simulate(params)``: integrate the drill string and sample its histories."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from pipeline.errors import SimulationError
from pipeline.model.contact import REST_SPEED_M_S, lift_off, off_bottom, touch_down
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.methods import FAST_METHODS, INTEGRATORS, SCIPY_METHODS
from pipeline.model.parameters import RPM_TO_RAD_S, ModelParams
from pipeline.model.result import (
    CONTACT_EVENT_COLUMNS,
    LIFT_OFF,
    TOUCH_DOWN,
    Deadline,
    SimulationResult,
    failed_result,
    output_times,
)

#: What ``simulation.method = default`` means (under ``bit.law = rgd`` too: the compiled
#: RGD path, :mod:`pipeline.model.fast.rgd_driver`).
DEFAULT_METHOD = "fast"
#: … for a model the compiled kernels do not carry (a prescribed top rotation or feed
#: under the Tucker–Wang law): scipy's Radau.
REFERENCE_METHOD = "Radau"


def needs_reference_path(params: ModelParams) -> bool:
    """True for a model only the scipy path integrates: a prescribed top rotation
    (``top_drive.controller = prescribed``) or ``top_drive.axial = feed`` under the
    Tucker–Wang law (the compiled kernels carry them under ``bit.law = rgd`` only)."""
    return not params.bit.rgd and (params.top_drive.prescribed or params.top_drive.feed)


def scipy_solver(method: str) -> type:
    """scipy's ``OdeSolver`` class of a registered reference method (imported when first used:
    a worker running the compiled path never loads scipy.integrate)."""
    import scipy.integrate

    solver: type = getattr(scipy.integrate, INTEGRATORS[method].kernel)
    return solver


def resolve_method(params: ModelParams) -> str:
    """The integrator that ``simulation.method`` selects."""
    method = params.simulation.method
    if method == "default":
        return REFERENCE_METHOD if needs_reference_path(params) else DEFAULT_METHOD
    return method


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
    if method in FAST_METHODS and params.bit.rgd:
        from pipeline.model.fast import simulate_rgd

        result = simulate_rgd(params, method=method, deadline=deadline, initial_state=initial_state)
    elif method in FAST_METHODS:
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
    from pipeline.model.dynamics import StateLayout

    n = params.string.element_count
    size = StateLayout(n, n + 1, params.bit.free_axial).size
    shape = np.shape(state)
    if shape != (size,) or not np.all(np.isfinite(state)):
        raise SimulationError(
            f"initial_state must hold {size} finite numbers for {n} elements"
            f"{' with unilateral contact' if params.bit.unilateral else ''}, got shape {shape}"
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
    accepted steps, the divergence limit and the wall clock are checked per step.

    Under unilateral contact each step's end is checked for a contact event as
    ``solve_ivp``'s ``events`` are (a sign change of the event function, its root on the
    step's interpolant by Brent's method): the step is cut there, the jump applied and
    the solver restarted from the new state (:mod:`pipeline.model.contact`).
    """
    ode = DrillStringODE(params)
    t_eval = output_times(params)
    limit_rad_s = params.simulation.divergence_rpm * RPM_TO_RAD_S
    lay = ode.layout
    options: dict[str, object] = {}
    jacobian = INTEGRATORS[method].jacobian
    if jacobian and not lay.contact and not needs_reference_path(params) and not ode.rgd:
        # The registry says which solvers take the analytic Jacobian, sparse or dense
        # (LSODA). Under unilateral contact it changes with the phase: scipy estimates it.
        options["jac"] = (
            ode.jacobian if jacobian == "sparse" else (lambda t, y: ode.jacobian(t, y).toarray())
        )
    solver_class = scipy_solver(method)
    sim = params.simulation

    def start(t0: float, y0: np.ndarray) -> Any:
        return solver_class(
            ode.rhs, t0, y0, float(t_eval[-1]), rtol=sim.rtol, atol=sim.atol, **options
        )

    y_start = ode.initial_state() if initial_state is None else np.array(initial_state, float)
    if ode.rgd:
        ode.start_surface(0.0, y_start)
    elif (
        lay.contact
        and not off_bottom(y_start, lay.phase)
        and ode.contact_force_n(0.0, y_start) <= 0
    ):
        lift_off(y_start, lay.bit_axial)
    solver = start(0.0, y_start)
    events = ContactLog(ode)
    states = np.empty((ode.layout.size, t_eval.size))
    states[:, 0] = solver.y
    done, steps, message = 1, 0, ""
    nfev = njev = 0
    while solver.status == "running":
        t_old, y_old = solver.t, solver.y.copy()
        if solver.step() is not None or solver.status == "failed":
            message = f"solver failed: {solver.message}"
            break
        steps += 1
        if ode.rgd:
            ode.record_surface(solver.t, solver.y)
        t_event = events.locate(solver.dense_output(), t_old, y_old, solver.t, solver.y)
        t_reached = solver.t if t_event is None else t_event
        upto = int(np.searchsorted(t_eval, t_reached, side="right"))
        if upto > done:
            states[:, done:upto] = solver.dense_output()(t_eval[done:upto])
            done = upto
        if t_event is not None and t_event < t_eval[-1]:
            y_event = events.jump(t_event, solver.dense_output()(t_event))
            nfev, njev = nfev + int(solver.nfev), njev + int(solver.njev)
            solver = start(t_event, y_event)
            continue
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
        "n_rhs": nfev + int(solver.nfev),
        "n_jac": njev + int(solver.njev),
        "wall_time_s": deadline.elapsed_s(),
        "contact_events": events.table(),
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


#: Interior points of a step at which the reference path checks the event function.
EVENT_PROBES = 4


def _first_root(
    g: Callable[[float], float], t0: float, t1: float, g1: float, *, below: bool
) -> float | None:
    """First time in ``(t0, t1]`` where ``g`` reaches 0 (from above if ``below``, else from
    below), probed at :data:`EVENT_PROBES` interior points and refined by Brent's method."""
    sign = 1.0 if below else -1.0  # sign · g > 0 before the event
    left = t0
    for t in (*np.linspace(t0, t1, EVENT_PROBES + 2)[1:-1], t1):
        value = g1 if t == t1 else g(t)
        if sign * value <= 0.0:
            if sign * g(left) <= 0.0:
                return float(left)
            from scipy.optimize import brentq  # loaded only by runs with contact events

            return float(brentq(g, left, t, xtol=1e-13))
        left = t
    return None


class ContactLog:
    """The reference path's contact events: located on a step's interpolant, jumped, logged."""

    def __init__(self, ode: DrillStringODE) -> None:
        self._ode = ode
        self._rows: list[tuple[float, float, float, float]] = []
        lay = ode.layout
        self._response = ode.impact_response() if lay.contact else np.empty(0)

    def locate(
        self,
        interpolant: Callable[[float], np.ndarray],
        t0: float,
        y0: np.ndarray,
        t1: float,
        y1: np.ndarray,
    ) -> float | None:
        """Time of the first contact event in the step ``[t0, t1]``, or None.

        The event function is checked at :data:`EVENT_PROBES` interior points too, so
        that a contact force dipping below zero and back within one step is found.
        """
        ode, lay = self._ode, self._ode.layout
        if not lay.contact or ode.rgd:  # RGD: the rock force is a law of the depth of cut
            return None
        if not off_bottom(y0, lay.phase):

            def force(t: float) -> float:
                return ode.contact_force_n(t, interpolant(t))

            return _first_root(force, t0, t1, ode.contact_force_n(t1, y1), below=True)
        height = y1[lay.bit_axial]
        if height <= 0.0:
            return None
        if y0[lay.bit_axial] < 0.0:

            def depth(t: float) -> float:
                return float(interpolant(t)[lay.bit_axial])

            return _first_root(depth, t0, t1, height, below=False)
        if y0[lay.bit_axial_rate] >= 0.0:  # a flight from a lift-off ended in its first step
            return t1

        def depth_rate(t: float) -> float:  # a rebound: its root at t0 divided out
            if t == t0:
                return float(y0[lay.bit_axial_rate])
            return float(interpolant(t)[lay.bit_axial]) / (t - t0)

        return _first_root(depth_rate, t0, t1, height / (t1 - t0), below=False)

    def jump(self, t: float, y: np.ndarray) -> np.ndarray:
        """The state just after the event at ``t`` (``y`` just before); logs the event."""
        ode, lay, p = self._ode, self._ode.layout, self._ode.params
        y = np.array(y, dtype=float)
        if not off_bottom(y, lay.phase):
            lift_off(y, lay.bit_axial)
            self._rows.append((t, LIFT_OFF, 0.0, 0.0))
            return y
        before, impulse, on_bottom = touch_down(
            y,
            lay.axial_rate.start,
            lay.n_axial,
            lay.bit_axial,
            self._response,
            p.bit.restitution,
            REST_SPEED_M_S,
        )
        self._rows.append((t, TOUCH_DOWN, before, impulse))
        if on_bottom and ode.contact_force_n(t, y) <= 0.0:  # pulled off again at once
            lift_off(y, lay.bit_axial)
            self._rows.append((t, LIFT_OFF, 0.0, 0.0))
        return y

    def table(self) -> np.ndarray:
        """The events so far (``result.CONTACT_EVENT_COLUMNS``)."""
        return np.array(self._rows, dtype=float).reshape(-1, len(CONTACT_EVENT_COLUMNS))
