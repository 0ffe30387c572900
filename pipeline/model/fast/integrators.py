"""Compiled adaptive integrators: Dormand–Prince 5(4) and the Rosenbrock methods.

Every kernel advances ``(t, y)`` in place for at most ``max_steps`` steps and returns a
``layout.STATUS_*`` code, so the driver can check its wall-clock budget between calls;
its progress (time, step, next sample, step-control memory) lives in ``state``
(``layout.STATE_SLOTS``), ``f`` holds ``f(t, y)`` on entry and on return. The
histories are sampled as steps pass the output times, from the step's interpolant
evaluated on the sampled components only: Hairer's order-4 continuous extension
for DOPRI5, the cubic Hermite interpolant of both ends for the Rosenbrock methods.
For a locked bit, DOPRI5 interpolates only the six components a sample reads beyond
the WOB; the WOB, linear in the axial block, comes from the same interpolant summed
over that block once per step (``_wob_interpolant``), not from the block's sweep at
every sample (a third of a 7-element run's kernel time at 0.01-s samples).

Under unilateral contact every accepted step is searched for a contact event on its
interpolant (:mod:`pipeline.model.fast.events`); the step is cut at the event, the
samples up to it taken, the state jumped and the integration restarted from there
(``f`` re-evaluated, the step-control memory kept but not the Rosenbrock
predictor's). A kernel whose events buffer is full returns ``STATUS_EVENTS_FULL``.

Failure is detected here, once: a non-finite error estimate rejects the step (so no
accepted state is ever non-finite), and a step that then falls below round-off ends
the run as non-finite; a top or bit speed beyond the divergence limit ends it as
diverged.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.model.fast.events import apply_event, dense_at, dense_value, locate_event
from pipeline.model.fast.flight import flying, solve_shifted_flight, time_derivative_flight
from pipeline.model.fast.kernels import (
    bit_sensitivities,
    linear_sample_components,
    reaction_gains,
    rhs,
    sample,
    shifted_factor,
    shifted_factor_flight,
    solve_shifted,
    time_derivative,
    top_force_at,
    wall_slopes,
    wob_at,
    write_sample,
)
from pipeline.model.fast.layout import (
    BIT_AXIAL,
    DIVERGENCE,
    ERR_OLD,
    FRICTION,
    H_OLD,
    JAC_EVALS,
    MAX_EVENTS,
    N_EVENTS,
    N_SHIFTED,
    N_TORSION,
    NEXT_SAMPLE,
    REJECTED,
    REJECTED_LAST,
    RHS_EVALS,
    SOLVES,
    STATUS_DIVERGED,
    STATUS_DONE,
    STATUS_EVENTS_FULL,
    STATUS_NONFINITE,
    STATUS_RUNNING,
    STATUS_STEP_TOO_SMALL,
    STEPS,
    T_END,
    TWIST_RATE,
    WOB_STATIC,
    H,
    T,
)
from pipeline.model.fast.tableaus import DOPRI5

#: Step-size control: safety factor, and the largest decrease and increase per step.
SAFETY = 0.9
MAX_DECREASE = 0.2
MAX_INCREASE = 10.0
ROSENBROCK_MAX_DECREASE = 0.2
ROSENBROCK_MAX_INCREASE = 6.0
#: Hairer's PI stabilization of DOPRI5's controller (dopri5.f); 0 is the I-controller.
PI_BETA = 0.04

_C2, _C3, _C4, _C5 = (float(c) for c in DOPRI5["c"][1:5])
_A = DOPRI5["a"]
_A21 = float(_A[1, 0])
_A31, _A32 = float(_A[2, 0]), float(_A[2, 1])
_A41, _A42, _A43 = float(_A[3, 0]), float(_A[3, 1]), float(_A[3, 2])
_A51, _A52, _A53, _A54 = (float(_A[4, j]) for j in range(4))
_A61, _A62, _A63, _A64, _A65 = (float(_A[5, j]) for j in range(5))
_A71, _A73, _A74, _A75, _A76 = (float(_A[6, j]) for j in (0, 2, 3, 4, 5))
_E = DOPRI5["e"]
_E1, _E3, _E4, _E5, _E6, _E7 = (float(_E[j]) for j in (0, 2, 3, 4, 5, 6))
_D = DOPRI5["dense"]
_D1, _D3, _D4, _D5, _D6, _D7 = (float(_D[j]) for j in (0, 2, 3, 4, 5, 6))


@njit(cache=True, error_model="numpy")
def error_norm(err, y0, y1, rtol, atol):
    total = 0.0
    n = y0.size
    for i in range(n):
        q = err[i] / (atol + rtol * max(abs(y0[i]), abs(y1[i])))
        total += q * q
    return np.sqrt(total / n)


@njit(cache=True, error_model="numpy")
def speed_check(y, par, idx):
    """O(1) per step: the top and bit speeds within the divergence limit."""
    limit = par[DIVERGENCE]
    top = y[idx[TWIST_RATE]]
    bit = y[idx[TWIST_RATE] + idx[N_TORSION] - 1]
    if not (np.isfinite(top) and np.isfinite(bit)):
        return STATUS_NONFINITE
    if abs(top) > limit or abs(bit) > limit:
        return STATUS_DIVERGED
    return STATUS_RUNNING


@njit(cache=True, error_model="numpy")
def initial_step(t, y, f, t_end, rtol, atol, startup_order, par, coef, idx):
    """Hairer's starting step (dopri5.f HINIT, its unscaled sums of squares as norms):
    ``0.01 ‖y‖/‖f‖`` refined by one explicit Euler probe."""
    n = y.size
    dnf = 0.0
    dny = 0.0
    for i in range(n):
        scale = atol + rtol * abs(y[i])
        dnf += (f[i] / scale) ** 2
        dny += (y[i] / scale) ** 2
    h_max = t_end - t
    h = 1e-6 if dnf <= 1e-10 or dny <= 1e-10 else 0.01 * np.sqrt(dny / dnf)
    h = min(h, h_max)
    y1 = np.empty(n)
    f1 = np.empty(n)
    for i in range(n):
        y1[i] = y[i] + h * f[i]
    rhs(t + h, y1, f1, par, coef, idx)
    der2 = 0.0
    for i in range(n):
        der2 += ((f1[i] - f[i]) / (atol + rtol * abs(y[i]))) ** 2
    der12 = max(np.sqrt(der2) / h, np.sqrt(dnf))
    h1 = max(1e-6, h * 1e-3) if der12 <= 1e-15 else (0.01 / der12) ** (1.0 / startup_order)
    return min(100.0 * h, h1, h_max)


@njit(cache=True, error_model="numpy")
def _step_floor(h, t):
    """``not >=``: a NaN step fails this too."""
    return not h >= 1e-14 * max(1.0, abs(t))


@njit(cache=True, error_model="numpy")
def _dopri_dense(comps, h, y, y_new, f, k3, k4, k5, k6, k7, r2, r3, r4, r5):
    """Hairer's continuous-extension coefficients of a DOPRI5 step for components ``comps``."""
    for q_i in range(comps.size):
        i = comps[q_i]
        diff = y_new[i] - y[i]
        bspl = h * f[i] - diff
        r2[i] = diff
        r3[i] = bspl
        r4[i] = diff - h * k7[i] - bspl
        r5[i] = h * (
            _D1 * f[i] + _D3 * k3[i] + _D4 * k4[i] + _D5 * k5[i] + _D6 * k6[i] + _D7 * k7[i]
        )


@njit(cache=True, error_model="numpy")
def dopri5(
    state, y, f, t_out, out, sampled, par, coef, idx, rtol, atol, max_steps, counters, events
):
    """Advance with Dormand–Prince 5(4) and Hairer's PI step control (see the module)."""
    n = y.size
    t, t_end, h = state[T], state[T_END], state[H]
    i_out = int(state[NEXT_SAMPLE])
    err_old = state[ERR_OLD]
    rejected = state[REJECTED_LAST] != 0.0
    k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n)
    k5, k6, k7 = np.empty(n), np.empty(n), np.empty(n)
    y_new = np.empty(n)
    y_stage = np.empty(n)
    ys = y.copy()
    r2, r3, r4, r5 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    every = np.arange(n)
    contact = idx[BIT_AXIAL] >= 0
    # A locked bit's WOB is linear in the axial state (and the top force), so a step's
    # WOB interpolant follows from a few sums over the axial block (_wob_interpolant),
    # and each sample interpolates six components instead of the whole axial block.
    # Wall friction makes it nonlinear (and adds a sum over the nodes): then every
    # sampled component is interpolated, as under contact.
    dense = contact or par[FRICTION] != 0.0
    read, axial = linear_sample_components(idx)
    gains = np.empty(axial.size)
    force_gain = 0.0 if dense else reaction_gains(par, coef, idx, axial, gains, n)
    reaction_coefficients = np.empty(5)
    exponent = 0.2 - PI_BETA * 0.75
    status = STATUS_RUNNING
    nonfinite = False
    for _ in range(max_steps):
        if t >= t_end:
            status = STATUS_DONE
            break
        last = t + 1.01 * h >= t_end
        if last:
            h = t_end - t
        for i in range(n):
            y_stage[i] = y[i] + h * _A21 * f[i]
        rhs(t + _C2 * h, y_stage, k2, par, coef, idx)
        for i in range(n):
            y_stage[i] = y[i] + h * (_A31 * f[i] + _A32 * k2[i])
        rhs(t + _C3 * h, y_stage, k3, par, coef, idx)
        for i in range(n):
            y_stage[i] = y[i] + h * (_A41 * f[i] + _A42 * k2[i] + _A43 * k3[i])
        rhs(t + _C4 * h, y_stage, k4, par, coef, idx)
        for i in range(n):
            y_stage[i] = y[i] + h * (_A51 * f[i] + _A52 * k2[i] + _A53 * k3[i] + _A54 * k4[i])
        rhs(t + _C5 * h, y_stage, k5, par, coef, idx)
        for i in range(n):
            y_stage[i] = y[i] + h * (
                _A61 * f[i] + _A62 * k2[i] + _A63 * k3[i] + _A64 * k4[i] + _A65 * k5[i]
            )
        rhs(t + h, y_stage, k6, par, coef, idx)
        for i in range(n):
            y_new[i] = y[i] + h * (
                _A71 * f[i] + _A73 * k3[i] + _A74 * k4[i] + _A75 * k5[i] + _A76 * k6[i]
            )
        t_new = t_end if last else t + h
        rhs(t_new, y_new, k7, par, coef, idx)
        counters[RHS_EVALS] += 6
        total = 0.0
        for i in range(n):
            e = h * (
                _E1 * f[i] + _E3 * k3[i] + _E4 * k4[i] + _E5 * k5[i] + _E6 * k6[i] + _E7 * k7[i]
            )
            q = e / (atol + rtol * max(abs(y[i]), abs(y_new[i])))
            total += q * q
        err = np.sqrt(total / n)
        if not np.isfinite(err):
            nonfinite = True
            counters[REJECTED] += 1
            rejected = True
            h *= 0.1
        elif err <= 1.0:
            nonfinite = False
            fac11 = err**exponent
            factor = max(
                1.0 / MAX_INCREASE, min(1.0 / MAX_DECREASE, fac11 / err_old**PI_BETA / SAFETY)
            )
            h_new = h / factor
            err_old = max(err, 1e-4)
            due = i_out < t_out.size and t_out[i_out] <= t_new + 1e-12 * t_new
            if dense:
                # Continuous-extension coefficients once per step, then each sample is cheap.
                _dopri_dense(sampled, h, y, y_new, f, k3, k4, k5, k6, k7, r2, r3, r4, r5)
            elif due:
                _dopri_dense(read, h, y, y_new, f, k3, k4, k5, k6, k7, r2, r3, r4, r5)
                _wob_interpolant(
                    axial, gains, h, y, y_new, f, k3, k4, k5, k6, k7, reaction_coefficients
                )
            theta_event = -1.0
            if contact:
                theta_event = locate_event(
                    t, h, y, y_new, r2, r3, r4, r5, sampled, ys, par, coef, idx
                )
            t_reach = t_new if theta_event < 0.0 else t + theta_event * h
            while i_out < t_out.size and t_out[i_out] <= t_reach + 1e-12 * t_reach:
                theta = (t_out[i_out] - t) / h
                if dense:
                    dense_at(theta, y, r2, r3, r4, r5, sampled, ys)
                    sample(t_out[i_out], ys, par, coef, idx, out, i_out)
                else:
                    dense_at(theta, y, r2, r3, r4, r5, read, ys)
                    top_force = top_force_at(t_out[i_out], ys, par, idx)
                    c = reaction_coefficients
                    reaction = dense_value(theta, c[0], c[1], c[2], c[3], c[4])
                    wob = par[WOB_STATIC] - (force_gain * top_force + reaction)
                    write_sample(t_out[i_out], ys, top_force, wob, par, idx, out, i_out)
                i_out += 1
            if theta_event >= 0.0:
                if theta_event < 1.0:
                    _dopri_dense(every, h, y, y_new, f, k3, k4, k5, k6, k7, r2, r3, r4, r5)
                    dense_at(theta_event, y, r2, r3, r4, r5, every, y_stage)
                    y[:] = y_stage
                else:
                    y[:] = y_new
                t = t_reach
                apply_event(t, y, par, coef, idx, events, state)
                rhs(t, y, f, par, coef, idx)
                counters[RHS_EVALS] += 1
                counters[STEPS] += 1
                rejected = False
                h = min(h, h_new)
                if state[N_EVENTS] > MAX_EVENTS - 3:
                    status = STATUS_EVENTS_FULL
                    break
                continue
            for i in range(n):
                y[i] = y_new[i]
                f[i] = k7[i]
            t = t_new
            counters[STEPS] += 1
            if rejected:
                h_new = min(h_new, h)
            rejected = False
            h = h_new
            status = speed_check(y, par, idx)
            if status != STATUS_RUNNING:
                break
        else:
            nonfinite = False
            counters[REJECTED] += 1
            h /= min(1.0 / MAX_DECREASE, err**exponent / SAFETY)
            rejected = True
        if _step_floor(h, t):
            status = STATUS_NONFINITE if nonfinite or not np.isfinite(h) else STATUS_STEP_TOO_SMALL
            break
    state[T], state[H], state[NEXT_SAMPLE] = t, h, i_out
    state[ERR_OLD], state[REJECTED_LAST] = err_old, 1.0 if rejected else 0.0
    return status


@njit(cache=True, error_model="numpy")
def _wob_interpolant(axial, gains, h, y, y_new, f, k3, k4, k5, k6, k7, poly):
    """The bit row's reaction from the state part of a locked bit's WOB, over a DOPRI5
    step, in the form of :func:`events.dense_at`: ``poly`` holds ``g·y, g·r2 … g·r5``
    for the gains ``g`` on the ``axial`` components (:func:`_dopri_dense`'s
    coefficients, summed: the interpolant is linear in them)."""
    at_y = at_new = at_f = at_3 = at_4 = at_5 = at_6 = at_7 = 0.0
    for q in range(axial.size):
        i = axial[q]
        g = gains[q]
        at_y += g * y[i]
        at_new += g * y_new[i]
        at_f += g * f[i]
        at_3 += g * k3[i]
        at_4 += g * k4[i]
        at_5 += g * k5[i]
        at_6 += g * k6[i]
        at_7 += g * k7[i]
    diff = at_new - at_y
    bspl = h * at_f - diff
    poly[0] = at_y
    poly[1] = diff
    poly[2] = bspl
    poly[3] = diff - h * at_7 - bspl
    poly[4] = h * (_D1 * at_f + _D3 * at_3 + _D4 * at_4 + _D5 * at_5 + _D6 * at_6 + _D7 * at_7)


@njit(cache=True, error_model="numpy")
def _hermite(comps, h, y, y_new, f, f_new, r2, r3, r4):
    """The cubic Hermite interpolant of a step in the form of :func:`events.dense_at`
    (with ``r5 = 0``): ``r2 = Δy``, ``r3 = h f₀ − Δy``, ``r4 = Δy − r3 − h f₁``."""
    for q_i in range(comps.size):
        i = comps[q_i]
        diff = y_new[i] - y[i]
        bspl = h * f[i] - diff
        r2[i] = diff
        r3[i] = bspl
        r4[i] = diff - h * f_new[i] - bspl


@njit(cache=True, error_model="numpy")
def rosenbrock(
    state,
    y,
    f,
    t_out,
    out,
    sampled,
    par,
    coef,
    idx,
    rtol,
    atol,
    max_steps,
    counters,
    events,
    tab_a,
    tab_c,
    tab_alpha,
    tab_gamma_sum,
    tab_m,
    tab_e,
    gamma,
    error_order,
):
    """Advance with the Rosenbrock method of the tableau (``tableaus.rosenbrock_tableau``).

    Stage ``i``: ``(I − hγ J) u_i = hγ (f(t + α_i h, y + Σ a_ij u_j) + Σ c_ij u_j / h
    + γ_i h ∂f/∂t)``, with the exact Jacobian J at the step's start solved in O(N)
    (:func:`kernels.solve_shifted`); ``y_new = y + Σ m_i u_i``, error ``Σ e_i u_i``.
    Step control: Gustafsson's predictive controller (as Hairer's rodas.f).
    """
    n = y.size
    stages = tab_m.size
    t, t_end, h = state[T], state[T_END], state[H]
    i_out = int(state[NEXT_SAMPLE])
    err_old, h_old = state[ERR_OLD], state[H_OLD]
    rejected = state[REJECTED_LAST] != 0.0
    exponent = 1.0 / (error_order + 1.0)
    u = np.empty((stages, n))
    y_stage = np.empty(n)
    y_new = np.empty(n)
    f_stage = np.empty(n)
    f_new = np.empty(n)
    f_t = np.empty(n)
    b = np.empty(n)
    ys = y.copy()
    fac = np.zeros((idx[N_TORSION], N_SHIFTED))
    sens = np.empty(4)
    r2, r3, r4, r5 = np.empty(n), np.empty(n), np.empty(n), np.zeros(n)
    every = np.arange(n)
    contact = idx[BIT_AXIAL] >= 0
    wob = wob_at(t, y, par, coef, idx)
    status = STATUS_RUNNING
    nonfinite = False
    for _ in range(max_steps):
        if t >= t_end:
            status = STATUS_DONE
            break
        last = t + 1.01 * h >= t_end
        if last:
            h = t_end - t
        t_w, t_f, r_w, r_f = bit_sensitivities(y, wob, par, idx)
        sens[0], sens[1], sens[2], sens[3] = t_w, t_f, r_w, r_f
        counters[JAC_EVALS] += 1
        in_flight = flying(y, idx)  # the phase is constant over a step
        s = h * gamma
        if in_flight:
            time_derivative_flight(t, par, coef, idx, f_t)
            shifted_factor_flight(s, par, coef, idx, fac)
        else:
            time_derivative(t, sens, par, coef, idx, f_t)
            wall_slopes(y, par, coef, idx, fac)
            shifted_factor(s, t_w, par, coef, idx, fac)
        for st in range(stages):
            if st == 0:
                for i in range(n):
                    b[i] = s * (f[i] + tab_gamma_sum[0] * h * f_t[i])
            else:
                y_stage[:] = y
                for j in range(st):
                    a = tab_a[st, j]
                    if a != 0.0:
                        for i in range(n):
                            y_stage[i] += a * u[j, i]
                rhs(t + tab_alpha[st] * h, y_stage, f_stage, par, coef, idx)
                counters[RHS_EVALS] += 1
                g = tab_gamma_sum[st] * h
                for i in range(n):
                    b[i] = f_stage[i] + g * f_t[i]
                for j in range(st):
                    c = tab_c[st, j] / h
                    if c != 0.0:
                        for i in range(n):
                            b[i] += c * u[j, i]
                for i in range(n):
                    b[i] *= s
            if in_flight:
                solve_shifted_flight(b, u[st], s, par, coef, idx, fac)
            else:
                solve_shifted(b, u[st], s, sens, par, coef, idx, fac)
        counters[SOLVES] += stages
        y_new[:] = y
        b[:] = 0.0  # the error estimate
        for j in range(stages):
            m, e = tab_m[j], tab_e[j]
            for i in range(n):
                y_new[i] += m * u[j, i]
                b[i] += e * u[j, i]
        err = error_norm(b, y, y_new, rtol, atol)
        if not np.isfinite(err):
            nonfinite = True
            counters[REJECTED] += 1
            rejected = True
            h *= 0.1
        elif err <= 1.0:
            nonfinite = False
            factor = max(
                1.0 / ROSENBROCK_MAX_INCREASE,
                min(1.0 / ROSENBROCK_MAX_DECREASE, err**exponent / SAFETY),
            )
            if h_old > 0.0:
                predictive = (h_old / h) * (err * err / err_old) ** exponent / SAFETY
                factor = max(
                    factor,
                    max(
                        1.0 / ROSENBROCK_MAX_INCREASE,
                        min(1.0 / ROSENBROCK_MAX_DECREASE, predictive),
                    ),
                )
            h_new = h / factor
            h_old = h
            err_old = max(1e-2, err)
            t_new = t_end if last else t + h
            wob = rhs(t_new, y_new, f_new, par, coef, idx)
            counters[RHS_EVALS] += 1
            theta_event = -1.0
            if contact:
                _hermite(sampled, h, y, y_new, f, f_new, r2, r3, r4)
                theta_event = locate_event(
                    t, h, y, y_new, r2, r3, r4, r5, sampled, ys, par, coef, idx
                )
            t_reach = t_new if theta_event < 0.0 else t + theta_event * h
            while i_out < t_out.size and t_out[i_out] <= t_reach + 1e-12 * t_reach:
                theta = (t_out[i_out] - t) / h
                h00 = (1.0 + 2.0 * theta) * (1.0 - theta) ** 2
                h10 = theta * (1.0 - theta) ** 2 * h
                h01 = theta * theta * (3.0 - 2.0 * theta)
                h11 = theta * theta * (theta - 1.0) * h
                for q_i in range(sampled.size):
                    i = sampled[q_i]
                    ys[i] = h00 * y[i] + h10 * f[i] + h01 * y_new[i] + h11 * f_new[i]
                sample(t_out[i_out], ys, par, coef, idx, out, i_out)
                i_out += 1
            if theta_event >= 0.0:
                if theta_event < 1.0:
                    _hermite(every, h, y, y_new, f, f_new, r2, r3, r4)
                    dense_at(theta_event, y, r2, r3, r4, r5, every, y_stage)
                    y[:] = y_stage
                else:
                    y[:] = y_new
                t = t_reach
                apply_event(t, y, par, coef, idx, events, state)
                wob = rhs(t, y, f, par, coef, idx)
                counters[RHS_EVALS] += 1
                counters[STEPS] += 1
                rejected = False
                h = min(h, h_new)
                h_old = 0.0  # no predictive step control across the jump
                if state[N_EVENTS] > MAX_EVENTS - 3:
                    status = STATUS_EVENTS_FULL
                    break
                continue
            for i in range(n):
                y[i] = y_new[i]
                f[i] = f_new[i]
            t = t_new
            counters[STEPS] += 1
            if rejected:
                h_new = min(h_new, h)
            rejected = False
            h = h_new
            status = speed_check(y, par, idx)
            if status != STATUS_RUNNING:
                break
        else:
            nonfinite = False
            counters[REJECTED] += 1
            factor = max(
                1.0 / ROSENBROCK_MAX_INCREASE,
                min(1.0 / ROSENBROCK_MAX_DECREASE, err**exponent / SAFETY),
            )
            h = 0.1 * h if h_old == 0.0 else h / factor
            rejected = True
        if _step_floor(h, t):
            status = STATUS_NONFINITE if nonfinite or not np.isfinite(h) else STATUS_STEP_TOO_SMALL
            break
    state[T], state[H], state[NEXT_SAMPLE] = t, h, i_out
    state[ERR_OLD], state[H_OLD] = err_old, h_old
    state[REJECTED_LAST] = 1.0 if rejected else 0.0
    return status
