"""``simulate_rgd``: the compiled integration path of ``bit.law = rgd`` (docs/model.md §13).

The model is the reference path's (:class:`~pipeline.model.dynamics.DrillStringODE`,
assembled by itself: under ``top_drive.axial = feed`` its static state is that of steady
drilling at the feed), packed by :func:`~pipeline.model.fast.layout.pack` and integrated
by :func:`~pipeline.model.fast.rgd_integrator.rosenbrock_rgd` with the tableau of the
method's row of :data:`~pipeline.model.methods.INTEGRATORS`. The rock surface starts as
the reference path starts it (:meth:`DrillStringODE.start_surface`: its first knot and
the steady drilling before it); the kernel records the later knots into a buffer that
this driver doubles whenever the kernel reports it full.

The regularized stick terms are stiff (docs/model.md §13), so ``fast`` takes the
L-stable RODAS4 here and the explicit method is refused.
"""

from __future__ import annotations

import time

import numpy as np

from pipeline.model.dynamics import DrillStringODE
from pipeline.model.fast import cache, driver
from pipeline.model.fast import layout as lo
from pipeline.model.fast.tableaus import rosenbrock_arguments
from pipeline.model.methods import INTEGRATORS
from pipeline.model.parameters import ModelParams, build_params
from pipeline.model.result import Deadline, SimulationResult, failed_result

#: What ``fast`` resolves to under RGD: L-stable, order 4, its Jacobian exact.
RGD_METHOD = "fast-rosenbrock"


def rgd_method(method: str) -> str | None:
    """The compiled method that integrates RGD for ``simulation.method``; None when the
    method cannot (an explicit one: the regularized terms' slopes ``a l σ / v_s`` would
    hold it to steps of microseconds)."""
    name = RGD_METHOD if method == "fast" else method
    return name if INTEGRATORS[name].tableau else None


def simulate_rgd(
    params: ModelParams,
    *,
    method: str = "fast",
    deadline: Deadline | None = None,
    initial_state: np.ndarray | None = None,
) -> SimulationResult:
    """Integrate ``params`` (``bit.law = rgd``) on the compiled path."""
    deadline = deadline if deadline is not None else Deadline(None)
    chosen = rgd_method(method)
    if chosen is None:
        return failed_result(
            params,
            f"simulation.method {method} is explicit; the RGD law's regularized stick terms "
            "are stiff: use fast, a Rosenbrock method or a scipy one",
            method,
        )
    info = INTEGRATORS[chosen]
    compiled = driver.compiled_functions()
    ode = DrillStringODE(params)
    packed = lo.pack(ode)
    par, coef, idx = packed.par, packed.coef, packed.idx
    sim = params.simulation
    t_out = driver.sample_times(params)
    out = np.empty((lo.N_OUTPUTS, t_out.size))
    y = ode.initial_state() if initial_state is None else np.array(initial_state, dtype=float)
    ode.start_surface(0.0, y)
    assert ode.surface is not None
    first = ode.surface.knots()
    knots = np.zeros((lo.KNOTS_START, lo.N_KNOT_COLUMNS))
    knots[: first.shape[0]] = first
    n_knots = first.shape[0]
    work = np.zeros((lo.RGD_WORK_ROWS, int(idx[lo.N_TORSION]) + 1))
    f = np.empty_like(y)
    scratch = np.empty_like(y)
    compiled.rgd_rhs(0.0, y, f, par, coef, idx, knots, n_knots, work)
    compiled.rgd_sample(0.0, y, par, coef, idx, knots, n_knots, work, scratch, out, 0)
    state = np.zeros(lo.STATE_SLOTS)
    state[lo.T_END] = t_out[-1]
    state[lo.H] = compiled.rgd_initial_step(
        0.0, y, f, t_out[-1], sim.rtol, sim.atol, float(info.startup_order),
        par, coef, idx, knots, n_knots, work,
    )  # fmt: skip
    state[lo.NEXT_SAMPLE] = 1.0
    state[lo.ERR_OLD] = 1e-4
    state[lo.N_KNOTS] = n_knots
    counters = np.zeros(lo.N_COUNTERS, dtype=np.int64)
    counters[lo.RHS_EVALS] = 2
    extra = (*rosenbrock_arguments(info.tableau), float(info.error_order))
    limited = deadline.limit_s is not None
    steps = driver.FIRST_CHUNK_STEPS if limited else driver.UNLIMITED_STEPS
    while True:
        call_started = time.perf_counter()
        status = compiled.rosenbrock_rgd(
            state, y, f, t_out, out, par, coef, idx, sim.rtol, sim.atol, steps, counters,
            knots, *extra,
        )  # fmt: skip
        if status == lo.STATUS_KNOTS_FULL:
            knots = np.concatenate([knots, np.zeros_like(knots)])
            continue
        if status != lo.STATUS_RUNNING:
            break
        remaining = deadline.remaining_s()
        if remaining < 0.0:
            return driver.build_result(
                params, chosen, out, state, counters, [], deadline, deadline.message
            )
        rate = steps / max(time.perf_counter() - call_started, 1e-6)
        steps = max(1, int(rate * min(driver.CHUNK_S, remaining)))
    if status == lo.STATUS_DIVERGED:
        message = (
            f"diverged: a rotary speed exceeded {sim.divergence_rpm:g} RPM at "
            f"t = {state[lo.T]:.3f} s"
        )
        return driver.build_result(params, chosen, out, state, counters, [], deadline, message)
    if status != lo.STATUS_DONE:
        message = driver.STATUS_MESSAGES[status]
        return driver.build_result(params, chosen, out, state, counters, [], deadline, message)
    return driver.build_result(
        params, chosen, out, state, counters, [], deadline, "", final_state=y.copy()
    )


def _warm_up(method: str) -> None:
    """A 0.1-s RGD run of ``method`` when it is a Rosenbrock method: what compiles the RGD
    kernels (:func:`cache.warm`; the explicit method has none)."""
    if rgd_method(method) is not None:
        simulate_rgd(build_params({"bit.law": "rgd", "simulation.duration_s": 0.1}), method=method)


cache.use_warm_up(_warm_up)
