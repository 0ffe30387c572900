"""``simulate_fast``: the compiled integration path of :func:`pipeline.model.simulate.simulate`.

The model is assembled by the same code as the reference path
(:class:`~pipeline.model.dynamics.DrillStringODE`), packed into flat arrays, and
integrated by a compiled Dormand–Prince (non-stiff) or Rosenbrock (stiff)
method in chunks of steps, between which the wall-clock budget is checked. The
sampled states are turned into reported histories by the model's own
``DrillStringODE.outputs``.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from pipeline.model.assembly import Block
from pipeline.model.bit_rock import torque_law_derivatives
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.fast import integrators as ig
from pipeline.model.fast import kernels as kn
from pipeline.model.parameters import RPM_TO_RAD_S, ModelParams
from pipeline.model.result import SimulationResult

#: Steps per compiled chunk between wall-clock checks.
CHUNK_STEPS = 20_000

#: ``fast`` takes the Rosenbrock method when the fastest decay rate of the
#: linearized model exceeds this multiple of its highest natural frequency: an
#: explicit method would then be held to steps far below what accuracy needs.
STIFFNESS_RATIO_THRESHOLD = 1.0

#: ``fast`` also takes the Rosenbrock method above this highest natural frequency
#: (about 150 elements at the reference geometry). The explicit method's steps are
#: bound by stability to ω_max, so they grow like N, while the L-stable method's
#: stay near what the stick-slip cycle needs (≈ 400 per simulated second at
#: rtol 1e-6); measured side by side, the crossover lies at 110–180 elements.
FREQUENCY_SWITCH_RAD_S = 900.0


def pack_system(ode: DrillStringODE) -> tuple[np.ndarray, np.ndarray]:
    """``(par, sysmat)``: the scalars and tridiagonal rows the kernels read (see kernels)."""
    p, a = ode.params, ode.assembly
    nt = a.n_torsion
    sysmat = np.zeros((16, nt))
    for base, blk in ((0, a.axial), (kn.TORSION, a.torsion)):
        n = blk.mass.size
        for row, values in (
            (kn.MASS, blk.mass.diag),
            (kn.MASS_OFF, blk.mass.off),
            (kn.STIFF, blk.stiffness.diag),
            (kn.STIFF_OFF, blk.stiffness.off),
            (kn.DAMP, blk.damping.diag),
            (kn.DAMP_OFF, blk.damping.off),
        ):
            sysmat[base + row, : values.size] = values
        kn.tri_factor(
            sysmat[base + kn.MASS],
            sysmat[base + kn.MASS_OFF],
            sysmat[base + kn.FACTOR],
            sysmat[base + kn.PIVOT],
            n,
        )
    rock = p.rock
    par = np.zeros(kn.PAR_COUNT)
    par[kn.PAR_KP], par[kn.PAR_KI] = ode.gains  # those of top_drive.controller
    par[kn.PAR_KD] = p.top_drive.kd
    par[kn.PAR_TARGET] = p.top_drive.target_rad_s
    par[kn.PAR_AMPLITUDE] = p.excitation.amplitude_n
    par[kn.PAR_FREQUENCY] = p.excitation.frequency_rad_s
    par[kn.PAR_WOB] = rock.wob_n
    par[kn.PAR_ROW_MASS] = a.axial_full.mass.off[-1]
    par[kn.PAR_ROW_DAMPING] = a.axial_full.damping.off[-1]
    par[kn.PAR_ROW_STIFFNESS] = a.axial_full.stiffness.off[-1]
    par[kn.PAR_EPS] = rock.eps_rad_s
    par[kn.PAR_A1], par[kn.PAR_A2], par[kn.PAR_A3] = rock.a1_m_s, rock.a2_m_n_s, rock.a3_m_rad
    par[kn.PAR_A4], par[kn.PAR_A5] = rock.a4_n_rad, rock.a5_n_m
    par[kn.PAR_REGULARIZED] = 1.0 if rock.rop_law == "regularized" else 0.0
    par[kn.PAR_DIVERGENCE] = p.simulation.divergence_rpm * RPM_TO_RAD_S
    return par, sysmat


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
    return omega, blk.alpha_1_s / 2.0 + blk.beta_s * omega**2


def stiffness_ratio(ode: DrillStringODE) -> float:
    """Fastest decay rate of the linearized model over its highest natural frequency.

    Decay rates: Rayleigh damping on the highest mode (at most ``α/2 + β ω_max²``)
    and the steepest slope ``∂T/∂w`` of the bit torque over the bit inertia.
    """
    p = ode.params
    bounds = [_block_bounds(blk) for blk in (ode.assembly.axial, ode.assembly.torsion)]
    omega_max = max(omega for omega, _ in bounds)
    ratio = max(decay / omega for omega, decay in bounds)
    rock = p.rock
    speeds = np.linspace(-10.0, 10.0, 401) * rock.eps_rad_s
    slope, _ = torque_law_derivatives(
        speeds,
        rock.wob_n,
        rock.eps_rad_s,
        rock.a1_m_s,
        rock.a2_m_n_s,
        rock.a3_m_rad,
        rock.a4_n_rad,
        rock.a5_n_m,
    )
    friction_rate = float(np.max(np.abs(slope))) / p.bit.inertia_kg_m2
    return max(ratio, friction_rate / omega_max)


def choose_method(ode: DrillStringODE, method: str) -> str:
    """``fast`` resolved to ``fast-rk`` or ``fast-rosenbrock``.

    Rosenbrock when the model is stiff (:func:`stiffness_ratio`) or its highest
    frequency makes the explicit method's stability-bound steps the dearer ones.
    """
    if method != "fast":
        return method
    stiff = stiffness_ratio(ode) > STIFFNESS_RATIO_THRESHOLD
    fine = highest_frequency_rad_s(ode) > FREQUENCY_SWITCH_RAD_S
    return "fast-rosenbrock" if stiff or fine else "fast-rk"


def _initial_step(ode: DrillStringODE, y0: np.ndarray, f0: np.ndarray, order: int) -> float:
    """Hairer's starting step: ``0.01 ‖y‖/‖f‖`` refined by one explicit Euler probe."""
    sim = ode.params.simulation
    scale = sim.atol + sim.rtol * np.abs(y0)
    d0 = float(np.sqrt(np.mean((y0 / scale) ** 2)))
    d1 = float(np.sqrt(np.mean((f0 / scale) ** 2)))
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    y1 = y0 + h0 * f0
    f1 = ode.rhs(h0, y1)
    d2 = float(np.sqrt(np.mean(((f1 - f0) / scale) ** 2))) / h0
    h1 = max(1e-6, h0 * 1e-3) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** (1 / (order + 1))
    return min(100 * h0, h1, sim.duration_s)


_STATUS_MESSAGES = {
    ig.STATUS_STEP_TOO_SMALL: "solver failed: step size fell below round-off",
    ig.STATUS_NONFINITE: "non-finite state",
}


def simulate_fast(
    params: ModelParams, *, method: str = "fast", time_limit_s: float | None = None
) -> SimulationResult:
    """Integrate ``params`` on the compiled path: ``fast``, ``fast-rk`` or ``fast-rosenbrock``."""
    # Local import: simulate imports this module lazily, and its helpers are shared.
    from pipeline.model.simulate import failed_result, output_times

    started = time.perf_counter()
    ode = DrillStringODE(params)
    chosen = choose_method(ode, method)
    par, sysmat = pack_system(ode)
    lay = ode.layout
    na, nt = lay.n_axial, lay.n_torsion
    t_out = output_times(params)
    y = ode.initial_state()
    y_out = np.empty((y.size, t_out.size))
    y_out[:, 0] = y
    work = np.empty(2 * nt)
    counters = np.zeros(5, dtype=np.int64)
    sim = params.simulation
    f0 = np.empty_like(y)
    kn.rhs(0.0, y, par, sysmat, na, nt, f0, work)
    order = 4 if chosen == "fast-rk" else 2
    state = np.array([0.0, float(t_out[-1]), _initial_step(ode, y, f0, order), 1.0])
    if chosen == "fast-rk":
        stages = np.empty((7, y.size))
        stages[0] = f0
    status = ig.STATUS_RUNNING
    while status == ig.STATUS_RUNNING:
        if chosen == "fast-rk":
            status = ig.dopri5(
                state,
                y,
                stages,
                t_out,
                y_out,
                par,
                sysmat,
                na,
                nt,
                sim.rtol,
                sim.atol,
                CHUNK_STEPS,
                counters,
                work,
            )
        else:
            status = ig.rosenbrock(
                state,
                y,
                f0,
                t_out,
                y_out,
                par,
                sysmat,
                na,
                nt,
                sim.rtol,
                sim.atol,
                CHUNK_STEPS,
                counters,
                work,
            )
        if (
            status == ig.STATUS_RUNNING
            and time_limit_s is not None
            and (time.perf_counter() - started > time_limit_s)
        ):
            return failed_result(
                params,
                f"TimeoutError: run exceeded its {time_limit_s:g} s wall-time limit",
                chosen,
                None,
                **_counters(counters, started),
            )
    done = int(state[3])
    series = ode.outputs(t_out[:done], y_out[:, :done])
    if status == ig.STATUS_DIVERGED:
        return failed_result(
            params,
            f"diverged: a rotary speed exceeded {sim.divergence_rpm:g} RPM at t = {state[0]:.3f} s",
            chosen,
            series,
            **_counters(counters, started),
        )
    if status != ig.STATUS_DONE:
        return failed_result(
            params, _STATUS_MESSAGES[status], chosen, series, **_counters(counters, started)
        )
    return SimulationResult(
        params=params, timeseries=series, method=chosen, **_counters(counters, started)
    )


def _counters(counters: np.ndarray, started: float) -> dict[str, Any]:
    return {
        "n_steps": int(counters[ig.STEPS]),
        "n_rhs": int(counters[ig.RHS_EVALS]),
        "n_jac": int(counters[ig.JAC_EVALS]),
        "wall_time_s": time.perf_counter() - started,
    }
