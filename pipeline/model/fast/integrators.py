"""Compiled adaptive integrators: Dormand–Prince 5(4) and the Rosenbrock–W ROS34PW2.

Both advance ``(t, y)`` in place for at most ``max_steps`` steps and return a
status code, so the Python driver can check its wall-clock budget between
chunks. Output samples are written as steps pass them: the DOPRI5 interpolant
(order 4) or, for the Rosenbrock method, a cubic Hermite interpolant from the
states and slopes at both ends of the step (order 3, the method's own).

Counters (``counters``): accepted steps, rejected steps, right-hand sides,
Jacobian (bit sensitivity) evaluations, linear solves.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.model.fast.kernels import (
    PAR_DIVERGENCE,
    TORSION,
    bit_sensitivities,
    rhs,
    shifted_factor,
    solve_shifted,
    time_derivative,
)
from pipeline.model.fast.tableaus import DOPRI5, ROS34PW2

STATUS_RUNNING, STATUS_DONE, STATUS_DIVERGED, STATUS_STEP_TOO_SMALL, STATUS_NONFINITE = range(5)
STEPS, REJECTED, RHS_EVALS, JAC_EVALS, SOLVES = range(5)

_A = DOPRI5["a"]
_B = DOPRI5["b"]
_C = DOPRI5["c"]
_E = DOPRI5["e"]
_D = DOPRI5["dense"]
_RA = ROS34PW2["a"]
_RC = ROS34PW2["c"]
_RALPHA = ROS34PW2["alpha"]
_RGAMMA_SUM = ROS34PW2["gamma_sum"]
_RM = ROS34PW2["m"]
_RE = ROS34PW2["e"]
_RGAMMA = float(ROS34PW2["gamma"][0])
ROS34PW2_STAGES = int(_RM.size)


@njit(cache=True)
def _error_norm(err, y0, y1, rtol, atol):
    total = 0.0
    n = y0.size
    for i in range(n):
        scale = atol + rtol * max(abs(y0[i]), abs(y1[i]))
        total += (err[i] / scale) ** 2
    return np.sqrt(total / n)


@njit(cache=True)
def _state_check(y, par, na, nt):
    for i in range(y.size):
        if not np.isfinite(y[i]):
            return STATUS_NONFINITE
    limit = par[PAR_DIVERGENCE]
    ipd = 2 * na + nt
    if abs(y[ipd]) > limit or abs(y[ipd + nt - 1]) > limit:
        return STATUS_DIVERGED
    return STATUS_RUNNING


@njit(cache=True)
def _step_factor(err, order_exp, rejected_before):
    if err == 0.0:
        return 1.0 if rejected_before else 10.0
    factor = 0.9 * err**-order_exp
    if rejected_before:
        return min(1.0, factor)
    return min(10.0, factor)


@njit(cache=True)
def _rejected_factor(err, order_exp):
    # A non-finite error (an overflowing trial step) shrinks the step tenfold.
    if not np.isfinite(err):
        return 0.1
    return max(0.2, 0.9 * err**-order_exp)


@njit(cache=True)
def dopri5(state, y, k, t_out, y_out, par, sysmat, na, nt, rtol, atol, max_steps, counters, work):
    """Advance with Dormand–Prince 5(4); ``state = [t, t_end, h, next_output_index]``.

    ``k`` (7, n) holds the stages; ``k[0]`` must be ``f(t, y)`` on entry (FSAL).
    """
    n = y.size
    t, t_end, h = state[0], state[1], state[2]
    i_out = int(state[3])
    y_new = np.empty(n)
    y_stage = np.empty(n)
    err = np.empty(n)
    dense = np.empty((4, n))
    rejected_before = False
    status = STATUS_RUNNING
    for _ in range(max_steps):
        if t >= t_end:
            status = STATUS_DONE
            break
        h = min(h, t_end - t)
        for s in range(1, 7):
            for i in range(n):
                acc = 0.0
                for j in range(s):
                    acc += _A[s, j] * k[j, i]
                y_stage[i] = y[i] + h * acc
            if s == 6:
                y_new[:] = y_stage
            rhs(t + _C[s] * h, y_stage, par, sysmat, na, nt, k[s], work)
        counters[RHS_EVALS] += 6
        for i in range(n):
            acc = 0.0
            for j in range(7):
                acc += _E[j] * k[j, i]
            err[i] = h * acc
        err_norm = _error_norm(err, y, y_new, rtol, atol)
        if err_norm <= 1.0:
            t_new = t + h
            if i_out < t_out.size and t_out[i_out] <= t_new + 1e-12 * t_new:
                # Dense-output coefficients once per step, then each sample is cheap.
                for i in range(n):
                    diff = y_new[i] - y[i]
                    bspl = h * k[0, i] - diff
                    acc = 0.0
                    for j in range(7):
                        acc += _D[j] * k[j, i]
                    dense[0, i] = diff
                    dense[1, i] = bspl
                    dense[2, i] = diff - h * k[6, i] - bspl
                    dense[3, i] = h * acc
            while i_out < t_out.size and t_out[i_out] <= t_new + 1e-12 * t_new:
                theta = (t_out[i_out] - t) / h
                theta1 = 1.0 - theta
                for i in range(n):
                    y_out[i, i_out] = y[i] + theta * (
                        dense[0, i]
                        + theta1 * (dense[1, i] + theta * (dense[2, i] + theta1 * dense[3, i]))
                    )
                i_out += 1
            t = t_new
            y[:] = y_new
            k[0, :] = k[6]
            counters[STEPS] += 1
            h *= _step_factor(err_norm, 0.2, rejected_before)
            rejected_before = False
            status = _state_check(y, par, na, nt)
            if status != STATUS_RUNNING:
                break
        else:
            counters[REJECTED] += 1
            h *= _rejected_factor(err_norm, 0.2)
            rejected_before = True
        if not h >= 1e-14 * max(1.0, abs(t)):  # ``not >=``: a NaN step must end the loop too
            status = STATUS_STEP_TOO_SMALL if np.isfinite(h) else STATUS_NONFINITE
            break
    state[0], state[2], state[3] = t, h, i_out
    return status


@njit(cache=True)
def rosenbrock(
    state, y, f0, t_out, y_out, par, sysmat, na, nt, rtol, atol, max_steps, counters, work
):
    """Advance with the L-stable Rosenbrock–W method ROS34PW2 (order 3(2)), exact banded Jacobian.

    ``state = [t, t_end, h, next_output_index]``; ``f0`` must be ``f(t, y)`` on entry.
    """
    n = y.size
    nmax = nt
    t, t_end, h = state[0], state[1], state[2]
    i_out = int(state[3])
    stages = ROS34PW2_STAGES
    u = np.empty((stages, n))
    y_stage = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    f_t = np.empty(n)
    b_vec = np.empty(n)
    err = np.empty(n)
    fac = np.empty((6, nmax))
    sens = np.empty(4)
    status = STATUS_RUNNING
    rejected_before = False
    wob = rhs(t, y, par, sysmat, na, nt, f0, work)
    counters[RHS_EVALS] += 1
    for _ in range(max_steps):
        if t >= t_end:
            status = STATUS_DONE
            break
        h = min(h, t_end - t)
        t_w, t_f, r_w, r_f = bit_sensitivities(y, wob, par, na, nt)
        sens[0], sens[1], sens[2], sens[3] = t_w, t_f, r_w, r_f
        counters[JAC_EVALS] += 1
        time_derivative(t, par, sysmat, na, nt, sens, f_t, work)
        s_shift = h * _RGAMMA
        shifted_factor(sysmat, s_shift, par[2], 0.0, 0.0, fac, 0, na)
        shifted_factor(sysmat[TORSION:], s_shift, par[0], t_w, par[1], fac, 3, nt)
        for stage in range(stages):
            if stage == 0:
                f_stage = f0
            else:
                for i in range(n):
                    acc = 0.0
                    for j in range(stage):
                        acc += _RA[stage, j] * u[j, i]
                    y_stage[i] = y[i] + acc
                f_stage = f_new
                rhs(t + _RALPHA[stage] * h, y_stage, par, sysmat, na, nt, f_stage, work)
                counters[RHS_EVALS] += 1
            for i in range(n):
                acc = f_stage[i] + _RGAMMA_SUM[stage] * h * f_t[i]
                for j in range(stage):
                    acc += _RC[stage, j] / h * u[j, i]
                b_vec[i] = s_shift * acc
            solve_shifted(b_vec, u[stage], s_shift, par, sysmat, na, nt, sens, fac, work)
            counters[SOLVES] += 1
        for i in range(n):
            acc = 0.0
            acc_err = 0.0
            for j in range(stages):
                acc += _RM[j] * u[j, i]
                acc_err += _RE[j] * u[j, i]
            y_new[i] = y[i] + acc
            err[i] = acc_err
        err_norm = _error_norm(err, y, y_new, rtol, atol)
        if err_norm <= 1.0:
            t_new = t + h
            wob = rhs(t_new, y_new, par, sysmat, na, nt, f_new, work)
            counters[RHS_EVALS] += 1
            while i_out < t_out.size and t_out[i_out] <= t_new + 1e-12 * t_new:
                theta = (t_out[i_out] - t) / h
                h00 = (1.0 + 2.0 * theta) * (1.0 - theta) ** 2
                h10 = theta * (1.0 - theta) ** 2
                h01 = theta * theta * (3.0 - 2.0 * theta)
                h11 = theta * theta * (theta - 1.0)
                for i in range(n):
                    y_out[i, i_out] = (
                        h00 * y[i] + h10 * h * f0[i] + h01 * y_new[i] + h11 * h * f_new[i]
                    )
                i_out += 1
            t = t_new
            y[:] = y_new
            f0[:] = f_new
            counters[STEPS] += 1
            h *= _step_factor(err_norm, 1.0 / 3.0, rejected_before)
            rejected_before = False
            status = _state_check(y, par, na, nt)
            if status != STATUS_RUNNING:
                break
        else:
            counters[REJECTED] += 1
            h *= _rejected_factor(err_norm, 1.0 / 3.0)
            rejected_before = True
        if not h >= 1e-14 * max(1.0, abs(t)):  # ``not >=``: a NaN step must end the loop too
            status = STATUS_STEP_TOO_SMALL if np.isfinite(h) else STATUS_NONFINITE
            break
    state[0], state[2], state[3] = t, h, i_out
    return status
