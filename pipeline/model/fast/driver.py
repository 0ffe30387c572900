"""``simulate_fast``: the compiled integration path of :func:`pipeline.model.simulate.simulate`.

The model is assembled by the same code as the reference path
(:class:`~pipeline.model.dynamics.DrillStringODE`), packed once
(:func:`~pipeline.model.fast.layout.pack`) and integrated by the compiled kernel that
the method's row of :data:`~pipeline.model.methods.INTEGRATORS` names: from the
ahead-of-time module when it is built for this machine (:mod:`~pipeline.model.fast.aot`),
so that the process never loads numba, else through numba's dispatchers. The kernel
samples the reported histories itself. With a wall-clock budget it runs in calls
sized to last about :data:`CHUNK_S` each (or what is left of the budget), and the
budget is checked between them.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Hashable
from types import SimpleNamespace
from typing import Any

import numpy as np

from pipeline.model.assembly import Block, StringAssembly, assemble
from pipeline.model.bit_rock import acting_rock, torque_coefficients, torque_law_derivatives
from pipeline.model.contact import lift_off, off_bottom
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.fast import aot, cache
from pipeline.model.fast import layout as lo
from pipeline.model.fast.tableaus import rosenbrock_arguments
from pipeline.model.methods import INTEGRATORS, Integrator
from pipeline.model.parameters import ModelParams, build_params
from pipeline.model.result import (
    TIMESERIES_NAMES,
    Deadline,
    SimulationResult,
    failed_result,
    no_contact_events,
    output_times,
)

#: Target length of one compiled call when the run has a wall-clock budget [s]: the
#: budget is enforced to within about this (or one step, if a step takes longer).
CHUNK_S = 0.25
#: Steps of the first call under a budget, before the step rate is known.
FIRST_CHUNK_STEPS = 2_000
#: Steps of the first call without a budget; later calls last about :data:`CHUNK_S` too,
#: so that Ctrl-C (seen by Python only between compiled calls) stops a run within it.
UNLIMITED_STEPS = 20_000

#: ``fast`` takes the Rosenbrock method when the fastest decay rate of the
#: linearized model exceeds this multiple of its highest natural frequency: an
#: explicit method would then be held to steps far below what accuracy needs.
STIFFNESS_RATIO_THRESHOLD = 1.0

#: ``fast`` also takes the Rosenbrock method above this highest natural frequency
#: (about 90 elements at the reference geometry). The explicit method's steps are
#: bound by stability to ω_max, so they grow like N, while the L-stable method's
#: stay near what the stick-slip cycle needs. Measured on 100-s runs at rtol 1e-6
#: (CPU time): DOPRI5 240 ms / RODAS4 271 ms at 80 elements (ω bound 470 rad/s),
#: 398 / 355 ms at 100 (587 rad/s), 524 / 435 ms at 120 (704 rad/s).
FREQUENCY_SWITCH_RAD_S = 530.0

#: What ``fast`` resolves to.
EXPLICIT_METHOD = "fast-rk"
STIFF_METHOD = "fast-rosenbrock"

STATUS_MESSAGES = {
    lo.STATUS_STEP_TOO_SMALL: "solver failed: step size fell below round-off",
    lo.STATUS_NONFINITE: "non-finite state",
}


def highest_frequency_rad_s(ode: DrillStringODE) -> float:
    """Upper bound of the highest natural frequency of both blocks (Gershgorin discs) [rad/s]."""
    return max(_block_bounds(blk)[0] for blk in (ode.assembly.axial, ode.assembly.torsion))


def _block_bounds(blk: Block) -> tuple[float, float]:
    """``(ω_max bound, decay rate of that mode)`` of one block."""
    stiff_row = np.abs(blk.stiffness.diag).copy()
    stiff_row[:-1] += np.abs(blk.stiffness.off)
    stiff_row[1:] += np.abs(blk.stiffness.off)
    # Lumped (row-sum) mass bounds the consistent one's spectrum within a factor 3.
    mass_row = blk.mass.diag.copy()
    mass_row[:-1] += blk.mass.off
    mass_row[1:] += blk.mass.off
    omega = math.sqrt(3.0 * float(np.max(stiff_row / mass_row)))
    return omega, (blk.alpha_1_s + blk.viscous_rate_1_s) / 2.0 + blk.beta_s * omega**2


def stiffness_ratio(ode: DrillStringODE) -> float:
    """Fastest decay rate of the linearized model over its highest natural frequency.

    Decay rates: Rayleigh and viscous damping on the highest mode (at most
    ``(α + c/ρA)/2 + β ω_max²``), the steepest slope ``∂T/∂w`` of the bit torque over
    the bit inertia, and the controller's proportional gain over the top drive's
    inertia (``k_p = 10¹²`` would otherwise hold the explicit method to picosecond steps).
    """
    p = ode.params
    bounds = [_block_bounds(blk) for blk in (ode.assembly.axial, ode.assembly.torsion)]
    omega_max = max(omega for omega, _ in bounds)
    ratio = max(decay / omega for omega, decay in bounds)
    rock = ode.rock
    speeds = np.linspace(-10.0, 10.0, 401) * rock.eps_rad_s
    slope, _ = torque_law_derivatives(speeds, rock.wob_n, *torque_coefficients(rock))
    friction_rate = float(np.max(np.abs(slope))) / p.bit.inertia_kg_m2
    wall = ode.friction
    if wall is not None:  # the wall friction's steepest slope, 2 μ_s N / v_s at rest
        steepest = 2.0 * wall.mu_static * wall.normal_n / wall.speed_m_s
        a = ode.assembly
        friction_rate = max(
            friction_rate,
            float(np.max(steepest * wall.radius_m**2 / a.torsion.mass.diag)),
            float(np.max(steepest[:-1] / a.axial.mass.diag)),
        )
    controller_rate = ode.gains[0] / p.top_drive.inertia_kg_m2
    return max(ratio, max(friction_rate, controller_rate) / omega_max)


def choose_method(ode: DrillStringODE, method: str) -> str:
    """``fast`` resolved to :data:`EXPLICIT_METHOD` or :data:`STIFF_METHOD`.

    The stiff method when the model is stiff (:func:`stiffness_ratio`) or its highest
    frequency makes the explicit method's stability-bound steps the dearer ones.
    """
    if method != "fast":
        return method
    stiff = stiffness_ratio(ode) > STIFFNESS_RATIO_THRESHOLD
    fine = highest_frequency_rad_s(ode) > FREQUENCY_SWITCH_RAD_S
    return STIFF_METHOD if stiff or fine else EXPLICIT_METHOD


#: How many assemblies (string, end bodies, static WOB) the driver keeps for later runs.
PREPARED_CACHE_SIZE = 64


@dataclasses.dataclass(frozen=True)
class _Prepared:
    """What the runs of a study share when only loads, gains or solver settings vary."""

    assembly: StringAssembly
    coef: np.ndarray
    idx: np.ndarray
    sampled: np.ndarray


_PREPARED: dict[Hashable, _Prepared] = {}
_CHOICES: dict[Hashable, str] = {}


def assembly_key(params: ModelParams) -> Hashable:
    """Every parameter :func:`~pipeline.model.assembly.assemble` reads (a test keeps it so)."""
    drive = params.top_drive
    return (
        params.string,
        params.bit,
        drive.mass_kg,
        drive.inertia_kg_m2,
        params.rock.wob_n,
        params.well,
    )


def _prepare(params: ModelParams) -> tuple[DrillStringODE, _Prepared, Hashable]:
    """The model of ``params``, its assembly and packed structure taken from earlier runs."""
    key = assembly_key(params)
    prepared = _PREPARED.get(key)
    if prepared is None:
        ode = DrillStringODE(params, assemble(params))
        prepared = _Prepared(ode.assembly, *lo.pack_structure(ode))
        if len(_PREPARED) >= PREPARED_CACHE_SIZE:
            _PREPARED.clear()
            _CHOICES.clear()
        _PREPARED[key] = prepared
        return ode, prepared, key
    assembly = dataclasses.replace(prepared.assembly, params=params)
    return DrillStringODE(params, assembly), prepared, key


_COMPILED: list[Any] = []


def compiled_functions() -> Any:
    """What the driver calls (:func:`aot.jit_functions`' names as attributes), once a process.

    The ahead-of-time module when it can be used here (:func:`aot.load`: no numba in
    the process); else numba's dispatchers, after :func:`cache.ensure_compiled` (which,
    finding no cache, builds both: then the module, if it could be built).
    """
    if not _COMPILED:
        folder = cache.kernels_folder()
        module: Any = aot.load(folder)
        if module is None:
            cache.ensure_compiled()
            module = aot.load(folder) or SimpleNamespace(**aot.jit_functions())
        if not _COMPILED:  # (the runs of ensure_compiled's own build may have chosen)
            _COMPILED.append(module)
    return _COMPILED[0]


def kernel_of(info: Integrator) -> tuple[Callable[..., int], tuple[Any, ...]]:
    """The compiled kernel of a registered method and its method-specific trailing arguments."""
    key = (info.kernel, info.tableau, info.error_order)  # what it reads of the row
    found = _KERNELS.get(key)
    if found is None:
        found = _KERNELS[key] = _kernel_of(info)
    return found


#: :func:`kernel_of` of the methods run so far (the Rosenbrock arguments are built once).
_KERNELS: dict[tuple[str, str, int], tuple[Callable[..., int], tuple[Any, ...]]] = {}


def _kernel_of(info: Integrator) -> tuple[Callable[..., int], tuple[Any, ...]]:
    kernel = getattr(compiled_functions(), info.kernel)
    extra: tuple[Any, ...] = ()
    if info.tableau:
        extra = (*rosenbrock_arguments(info.tableau), float(info.error_order))
    return kernel, extra


def simulate_fast(
    params: ModelParams,
    *,
    method: str = "fast",
    deadline: Deadline | None = None,
    initial_state: np.ndarray | None = None,
) -> SimulationResult:
    """Integrate ``params`` on the compiled path: ``fast`` or a compiled method's name."""
    deadline = deadline if deadline is not None else Deadline(None)
    compiled = compiled_functions()
    ode, prepared, key = _prepare(params)
    choice_key = (
        key,
        acting_rock(params),
        params.well,
        method,
    )  # what stiffness_ratio reads beyond the key
    chosen = _CHOICES.get(choice_key) or _CHOICES.setdefault(
        choice_key, choose_method(ode, method))  # fmt: skip
    info = INTEGRATORS[chosen]
    kernel, extra = kernel_of(info)
    par, coef, idx, sampled = lo.pack_scalars(ode), prepared.coef, prepared.idx, prepared.sampled
    sim = params.simulation
    t_out = sample_times(params)
    out = np.empty((lo.N_OUTPUTS, t_out.size))
    y = ode.initial_state() if initial_state is None else np.array(initial_state, dtype=float)
    lay = ode.layout
    if lay.contact and not off_bottom(y, lay.phase) and ode.contact_force_n(0.0, y) <= 0.0:
        lift_off(y, lay.bit_axial)  # a start pulled off the rock starts in flight
    f = np.empty_like(y)
    compiled.rhs(0.0, y, f, par, coef, idx)
    compiled.sample(0.0, y, par, coef, idx, out, 0)
    state = np.zeros(lo.STATE_SLOTS)
    state[lo.T_END] = t_out[-1]
    state[lo.H] = compiled.initial_step(
        0.0, y, f, t_out[-1], sim.rtol, sim.atol, float(info.startup_order), par, coef, idx
    )
    state[lo.NEXT_SAMPLE] = 1.0
    state[lo.ERR_OLD] = 1e-4
    counters = np.zeros(lo.N_COUNTERS, dtype=np.int64)
    counters[lo.RHS_EVALS] = 2
    events = np.empty((lo.MAX_EVENTS, lo.N_EVENT_COLUMNS))
    logged: list[np.ndarray] = []
    limited = deadline.limit_s is not None
    steps = FIRST_CHUNK_STEPS if limited else UNLIMITED_STEPS
    while True:
        call_started = time.perf_counter()
        status = kernel(
            state,
            y,
            f,
            t_out,
            out,
            sampled,
            par,
            coef,
            idx,
            sim.rtol,
            sim.atol,
            steps,
            counters,
            events,
            *extra,
        )
        logged.append(events[: int(state[lo.N_EVENTS])].copy())
        state[lo.N_EVENTS] = 0.0
        if status == lo.STATUS_EVENTS_FULL:
            continue
        if status != lo.STATUS_RUNNING:
            break
        remaining = deadline.remaining_s()
        if remaining < 0.0:
            return build_result(
                params, chosen, out, state, counters, logged, deadline, deadline.message
            )
        rate = steps / max(time.perf_counter() - call_started, 1e-6)
        steps = max(1, int(rate * min(CHUNK_S, remaining)))
    if status == lo.STATUS_DIVERGED:
        message = (
            f"diverged: a rotary speed exceeded {sim.divergence_rpm:g} RPM at "
            f"t = {state[lo.T]:.3f} s"
        )
        return build_result(params, chosen, out, state, counters, logged, deadline, message)
    if status != lo.STATUS_DONE:
        return build_result(
            params, chosen, out, state, counters, logged, deadline, STATUS_MESSAGES[status]
        )
    return build_result(
        params, chosen, out, state, counters, logged, deadline, "", final_state=y.copy()
    )


#: Sample-time grids of earlier runs, by ``(duration_s, output_dt_s)``: a study's runs
#: share one. Never written (the kernels read it); its values are those of output_times.
_TIMES: dict[tuple[float, float], np.ndarray] = {}


def _warm_up(method: str) -> None:
    """A 0.1-s run of ``method``: what compiles its kernels (:func:`cache.warm`)."""
    simulate_fast(build_params({"simulation.duration_s": 0.1, "simulation.method": method}),
                  method=method)  # fmt: skip


cache.use_warm_up(_warm_up)


def sample_times(params: ModelParams) -> np.ndarray:
    """:func:`~pipeline.model.result.output_times` of ``params``, shared with earlier runs."""
    sim = params.simulation
    key = (sim.duration_s, sim.output_dt_s)
    times = _TIMES.get(key)
    if times is None:
        if len(_TIMES) >= PREPARED_CACHE_SIZE:
            _TIMES.clear()
        times = _TIMES[key] = output_times(params)
    return times


def build_result(
    params: ModelParams,
    method: str,
    out: np.ndarray,
    state: np.ndarray,
    counters: np.ndarray,
    logged: list[np.ndarray],
    deadline: Deadline,
    message: str,
    final_state: np.ndarray | None = None,
) -> SimulationResult:
    """The result of the samples taken so far; failed when ``message`` says why.

    ``final_state``: the state at the end (the integrator lands on the last sample).
    """
    done = int(state[lo.NEXT_SAMPLE])
    series = dict(zip(TIMESERIES_NAMES, out[:, :done], strict=True))  # rows of ``out``
    work: dict[str, Any] = {
        "n_steps": int(counters[lo.STEPS]),
        "n_rhs": int(counters[lo.RHS_EVALS]),
        "n_jac": int(counters[lo.JAC_EVALS]),
        "wall_time_s": deadline.elapsed_s(),
        "contact_events": joined_events(logged),
    }
    if message:
        return failed_result(params, message, method, series, **work)
    return SimulationResult(
        params=params, timeseries=series, method=method, final_state=final_state, **work
    )


def joined_events(logged: list[np.ndarray]) -> np.ndarray:
    """The event rows logged by the kernel calls, in one table."""
    if not logged:
        return no_contact_events()
    return logged[0] if len(logged) == 1 else np.concatenate(logged)
