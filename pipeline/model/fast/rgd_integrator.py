"""The Rosenbrock integrator of the compiled RGD path (docs/model.md §13).

As ``integrators.rosenbrock`` (stages, predictive step control, cubic Hermite samples),
on the RGD right-hand side and stage solves of :mod:`~pipeline.model.fast.rgd_kernels`,
recording a knot of the rock surface (:mod:`~pipeline.model.fast.rgd_surface`) at every
accepted step that passes the largest bit angle so far.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.model.fast.integrators import (
    ROSENBROCK_MAX_DECREASE as MAX_DECREASE,
)
from pipeline.model.fast.integrators import (
    ROSENBROCK_MAX_INCREASE as MAX_INCREASE,
)
from pipeline.model.fast.integrators import SAFETY, error_norm, speed_check
from pipeline.model.fast.layout import (
    ERR_OLD,
    H_OLD,
    JAC_EVALS,
    N_KNOTS,
    N_TORSION,
    NEXT_SAMPLE,
    REJECTED,
    REJECTED_LAST,
    RHS_EVALS,
    SOLVES,
    STATUS_DONE,
    STATUS_KNOTS_FULL,
    STATUS_NONFINITE,
    STATUS_RUNNING,
    STATUS_STEP_TOO_SMALL,
    STEPS,
    T_END,
    H,
    T,
)
from pipeline.model.fast.rgd_kernels import (
    N_SFAC,
    WORK_ROWS,
    bit_jacobian,
    rgd_rhs,
    rgd_sample,
    shifted_factor_rgd,
    solve_shifted_rgd,
    time_derivative_rgd,
)
from pipeline.model.fast.rgd_surface import record_knot


# ------------------------------------------------------------------ integrator
@njit(cache=True, error_model="numpy")
def rgd_initial_step(t, y, f, t_end, rtol, atol, startup_order, par, coef, idx, knots, nk, work):
    """Hairer's starting step (as ``integrators.initial_step``) on the RGD right-hand side."""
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
    rgd_rhs(t + h, y1, f1, par, coef, idx, knots, nk, work)
    der2 = 0.0
    for i in range(n):
        der2 += ((f1[i] - f[i]) / (atol + rtol * abs(y[i]))) ** 2
    der12 = max(np.sqrt(der2) / h, np.sqrt(dnf))
    h1 = max(1e-6, h * 1e-3) if der12 <= 1e-15 else (0.01 / der12) ** (1.0 / startup_order)
    return min(100.0 * h, h1, h_max)


@njit(cache=True, error_model="numpy")
def rosenbrock_rgd(
    state,
    y,
    f,
    t_out,
    out,
    par,
    coef,
    idx,
    rtol,
    atol,
    max_steps,
    counters,
    knots,
    tab_a,
    tab_c,
    tab_alpha,
    tab_gamma_sum,
    tab_m,
    tab_e,
    gamma,
    error_order,
):
    """Advance under RGD with the Rosenbrock method of the tableau, as
    ``integrators.rosenbrock`` (stages, predictive step control, cubic Hermite samples),
    the stages solved by :func:`solve_shifted_rgd` and a knot of the rock surface
    recorded at every accepted step that passes the largest bit angle so far.

    Returns ``STATUS_KNOTS_FULL`` before a step when ``knots`` has no room left; the
    driver enlarges it and calls again.
    """
    n = y.size
    m = idx[N_TORSION]
    stages = tab_m.size
    t, t_end, h = state[T], state[T_END], state[H]
    i_out = int(state[NEXT_SAMPLE])
    err_old, h_old = state[ERR_OLD], state[H_OLD]
    rejected = state[REJECTED_LAST] != 0.0
    nk = int(state[N_KNOTS])
    capacity = knots.shape[0]
    exponent = 1.0 / (error_order + 1.0)
    u = np.empty((stages, n))
    y_stage = np.empty(n)
    y_new = np.empty(n)
    f_stage = np.empty(n)
    f_new = np.empty(n)
    f_t = np.empty(n)
    b = np.empty(n)
    ys = np.empty(n)
    scratch = np.empty(n)
    work = np.zeros((WORK_ROWS, m + 1))
    sfac = np.zeros((m, N_SFAC))
    jac = np.zeros(7)
    status = STATUS_RUNNING
    nonfinite = False
    for _ in range(max_steps):
        if t >= t_end:
            status = STATUS_DONE
            break
        if nk >= capacity:
            status = STATUS_KNOTS_FULL
            break
        last = t + 1.01 * h >= t_end
        if last:
            h = t_end - t
        bit_jacobian(y, par, idx, knots, nk, jac)
        counters[JAC_EVALS] += 1
        s = h * gamma
        time_derivative_rgd(t, par, coef, idx, f_t, work)
        shifted_factor_rgd(s, jac, par, coef, idx, sfac)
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
                rgd_rhs(t + tab_alpha[st] * h, y_stage, f_stage, par, coef, idx, knots, nk, work)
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
            solve_shifted_rgd(b, u[st], s, jac, par, coef, idx, sfac, work)
        counters[SOLVES] += stages
        y_new[:] = y
        b[:] = 0.0  # the error estimate
        for j in range(stages):
            mj, e = tab_m[j], tab_e[j]
            for i in range(n):
                y_new[i] += mj * u[j, i]
                b[i] += e * u[j, i]
        err = error_norm(b, y, y_new, rtol, atol)
        if not np.isfinite(err):
            nonfinite = True
            counters[REJECTED] += 1
            rejected = True
            h *= 0.1
        elif err <= 1.0:
            nonfinite = False
            factor = max(1.0 / MAX_INCREASE, min(1.0 / MAX_DECREASE, err**exponent / SAFETY))
            if h_old > 0.0:
                predictive = (h_old / h) * (err * err / err_old) ** exponent / SAFETY
                factor = max(factor, max(1.0 / MAX_INCREASE, min(1.0 / MAX_DECREASE, predictive)))
            h_new = h / factor
            h_old = h
            err_old = max(1e-2, err)
            t_new = t_end if last else t + h
            rgd_rhs(t_new, y_new, f_new, par, coef, idx, knots, nk, work)
            counters[RHS_EVALS] += 1
            while i_out < t_out.size and t_out[i_out] <= t_new + 1e-12 * t_new:
                theta = (t_out[i_out] - t) / h
                h00 = (1.0 + 2.0 * theta) * (1.0 - theta) ** 2
                h10 = theta * (1.0 - theta) ** 2 * h
                h01 = theta * theta * (3.0 - 2.0 * theta)
                h11 = theta * theta * (theta - 1.0) * h
                for i in range(n):
                    ys[i] = h00 * y[i] + h10 * f[i] + h01 * y_new[i] + h11 * f_new[i]
                rgd_sample(t_out[i_out], ys, par, coef, idx, knots, nk, work, scratch, out, i_out)
                i_out += 1
            nk = record_knot(knots, nk, t_new, y_new, f_new, par, idx)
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
            factor = max(1.0 / MAX_INCREASE, min(1.0 / MAX_DECREASE, err**exponent / SAFETY))
            h = 0.1 * h if h_old == 0.0 else h / factor
            rejected = True
        if not h >= 1e-14 * max(1.0, abs(t)):  # a NaN step fails this too
            status = STATUS_NONFINITE if nonfinite or not np.isfinite(h) else STATUS_STEP_TOO_SMALL
            break
    state[T], state[H], state[NEXT_SAMPLE] = t, h, i_out
    state[ERR_OLD], state[H_OLD] = err_old, h_old
    state[REJECTED_LAST] = 1.0 if rejected else 0.0
    state[N_KNOTS] = nk
    return status
