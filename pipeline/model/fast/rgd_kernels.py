"""Compiled RGD path: the right-hand side, history samples and Rosenbrock integrator of
``bit.law = rgd`` (docs/model.md §13), with the rock surface carried by bit angle.

Same state and physics as the reference path (:class:`pipeline.model.dynamics.DrillStringODE`
under RGD): the bit's axial dof is free and joins the axial block (nodes ``0 … N``, the
flight block of :mod:`~pipeline.model.fast.layout`), the rock's force and torque follow
the model's own regularized law (:func:`pipeline.model.rgd.rgd_forces`, compiled here),
and a prescribed top (``PRESCRIBED``, ``FEED``) holds its row's acceleration at 0 while
the rows below it are solved.

The rock surface is a knot buffer ``knots`` (``layout.N_KNOT_COLUMNS`` columns, the rows of
:meth:`pipeline.model.rgd.RockSurface.knots`): a knot at every accepted step whose end
passes the largest bit angle so far, quintic Hermite polynomials in time between knots
(:func:`pipeline.model.rgd.hermite5`), the position at an angle found by bracketed
Newton on that step, and, where a blade did not cut, the surface of the pass before
(:func:`surface_height`, the reference's :meth:`RockSurface.height` without recursion).

The regularized terms are stiff (slopes ``a l σ / v_s`` axially, ``½ μ γ a² l σ / ω_s``
in torsion) and couple the bit's axial and torsional rows both ways (the wear-flat
torque follows the axial speed, the depth of cut the bit angle), so the Rosenbrock
stages solve with the exact Jacobian: per block the tridiagonal ``M + s D' + s² K'``
swept down to its last row, and the two bit rows then solved together as one 2 × 2
system before both back substitutions (:func:`solve_shifted_rgd`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.model.control import axial_force_law, pi_torque_law
from pipeline.model.fast.integrators import (
    ROSENBROCK_MAX_DECREASE as MAX_DECREASE,
)
from pipeline.model.fast.integrators import (
    ROSENBROCK_MAX_INCREASE as MAX_INCREASE,
)
from pipeline.model.fast.integrators import SAFETY, error_norm, speed_check
from pipeline.model.fast.layout import (
    AMPLITUDE,
    AXIAL,
    AXIAL_RATE,
    BIT_AXIAL,
    BLADES,
    DAMP_DIAG,
    DAMP_OFF,
    ERR_OLD,
    FEED,
    FLIGHT_BLOCK,
    FREQUENCY,
    H_OLD,
    HOOK_STATIC,
    JAC_EVALS,
    KD,
    KI,
    KNOT_ANGLE,
    KNOT_CUT,
    KNOT_POSITION,
    KP,
    MASS_DIAG,
    MASS_OFF,
    N_AXIAL,
    N_KNOTS,
    N_TORSION,
    NEXT_SAMPLE,
    OUT_BIT_ANGLE,
    OUT_BIT_LIFT,
    OUT_BIT_RPM,
    OUT_FRICTION,
    OUT_HOOK,
    OUT_PENETRATION,
    OUT_ROP,
    OUT_SCALES,
    OUT_T,
    OUT_TOB,
    OUT_TOP_ANGLE,
    OUT_TOP_RPM,
    OUT_TOP_TORQUE,
    OUT_WOB,
    PENETRATION,
    PRESCRIBED,
    REJECTED,
    REJECTED_LAST,
    RGD_ANGULAR_SPEED,
    RGD_AXIAL_BACK,
    RGD_AXIAL_INV_PIVOT,
    RGD_AXIAL_SPEED,
    RGD_EPS,
    RGD_GAMMA,
    RGD_MU,
    RGD_RADIUS,
    RGD_SIGMA,
    RGD_TORSION_BACK,
    RGD_TORSION_INV_PIVOT,
    RGD_WEAR,
    RGD_WORK_ROWS,
    RGD_ZETA,
    RHS_EVALS,
    SOLVES,
    STATUS_DONE,
    STATUS_KNOTS_FULL,
    STATUS_NONFINITE,
    STATUS_RUNNING,
    STATUS_STEP_TOO_SMALL,
    STEPS,
    STIFF_DIAG,
    STIFF_OFF,
    SURFACE_SLOPE0,
    T_END,
    TARGET,
    TORSION_BLOCK,
    TWIST,
    TWIST_RATE,
    WOB_STATIC,
    H,
    T,
)
from pipeline.model.rgd import RockSurface, hermite5, rgd_force_derivatives, rgd_forces

_forces = njit(cache=True, error_model="numpy")(rgd_forces)
_force_derivatives = njit(cache=True, error_model="numpy")(rgd_force_derivatives)
_hermite5 = njit(cache=True, error_model="numpy")(hermite5)
_pi_torque = njit(cache=True, error_model="numpy")(pi_torque_law)
_axial_force = njit(cache=True, error_model="numpy")(axial_force_law)

#: Earlier blade passes searched for the surface where a blade did not cut (the reference's).
MAX_PASSES = RockSurface.MAX_PASSES

#: Rows of the ``work`` scratch array (``layout.RGD_WORK_ROWS``, n_torsion): the axial and
#: torsional forces, positions and rates (then solutions) and sweep multipliers.
WORK_ROWS = RGD_WORK_ROWS
_GA, _GT, _XA, _XT, _BA, _BT, _QA, _QT = range(WORK_ROWS)


_AM, _AMO = FLIGHT_BLOCK + MASS_DIAG, FLIGHT_BLOCK + MASS_OFF
_AK, _AKO = FLIGHT_BLOCK + STIFF_DIAG, FLIGHT_BLOCK + STIFF_OFF
_AD, _ADO = FLIGHT_BLOCK + DAMP_DIAG, FLIGHT_BLOCK + DAMP_OFF
_TM, _TMO = TORSION_BLOCK + MASS_DIAG, TORSION_BLOCK + MASS_OFF
_TK, _TKO = TORSION_BLOCK + STIFF_DIAG, TORSION_BLOCK + STIFF_OFF
_TD, _TDO = TORSION_BLOCK + DAMP_DIAG, TORSION_BLOCK + DAMP_OFF

#: Columns of the factors of the shifted blocks ``sfac`` (n_torsion, ``N_SFAC``).
_SA_OFF, _SA_INV, _SA_BACK, _ST_OFF, _ST_INV, _ST_BACK = range(6)
N_SFAC = 6


# ------------------------------------------------------------------ the rock surface
@njit(cache=True, error_model="numpy")
def _segment(knots, k, psi):
    """``(position [m], d position / d angle [m/rad])`` where the bit angle reaches ``psi``
    between knots ``k − 1`` and ``k`` (bracketed Newton on the quintic in time)."""
    t0, a0, ar0, aa0 = knots[k - 1, 0], knots[k - 1, 1], knots[k - 1, 2], knots[k - 1, 3]
    u0, ur0, ua0 = knots[k - 1, 4], knots[k - 1, 5], knots[k - 1, 6]
    t1, a1, ar1, aa1 = knots[k, 0], knots[k, 1], knots[k, 2], knots[k, 3]
    u1, ur1, ua1 = knots[k, 4], knots[k, 5], knots[k, 6]
    h = t1 - t0
    lo, hi = 0.0, 1.0
    s = (psi - a0) / (a1 - a0)
    tol = 1e-12 * (a1 - a0)
    rate = 0.0
    for _ in range(60):
        angle, rate = _hermite5(s, h, a0, ar0, aa0, a1, ar1, aa1)
        g = angle - psi
        if abs(g) <= tol:
            break
        if g > 0.0:
            hi = s
        else:
            lo = s
        s_new = s - g / (rate * h) if rate > 0.0 else -1.0
        s = s_new if lo < s_new < hi else 0.5 * (lo + hi)
    position, velocity = _hermite5(s, h, u0, ur0, ua0, u1, ur1, ua1)
    # In angle the curve is vertical where the bit stood still: no finite slope there.
    slope = velocity / rate if rate > 1e-9 else 0.0
    return position, slope


@njit(cache=True, error_model="numpy")
def _first_at_or_above(knots, psi, hi):
    """The first knot index ``k ≤ hi`` with angle ``≥ psi`` (``hi``: one such, or the knot
    count): galloping down from ``hi``, then bisection. The queries walk back one blade
    spacing at a time, a few dozen knots, so this beats bisecting the whole buffer."""
    lo = hi
    step = 1
    j = hi - 1
    while j >= 0 and knots[j, KNOT_ANGLE] >= psi:
        lo = j
        j -= step
        step *= 2
    low = max(j + 1, 0)
    high = lo
    while low < high:
        mid = (low + high) // 2
        if knots[mid, KNOT_ANGLE] < psi:
            low = mid + 1
        else:
            high = mid
    return low


@njit(cache=True, error_model="numpy")
def surface_height(knots, nk, psi, spacing, slope0):
    """``(S(ψ) [m, down positive], dS/dψ [m/rad])`` of the first ``nk`` knots: the
    reference's :meth:`~pipeline.model.rgd.RockSurface.height`, its recursion into earlier
    passes (where a blade did not cut) unrolled into a loop. A pass where neither knot
    cut adds nothing (the reference returns the pass behind it): its position is not
    solved for."""
    deepest = -np.inf
    deepest_slope = 0.0
    value = 0.0
    slope = 0.0
    k = nk
    for passes in range(MAX_PASSES + 1):
        if psi <= knots[0, KNOT_ANGLE]:  # before the run: steady drilling at d₀
            value = knots[0, KNOT_POSITION] - (knots[0, KNOT_ANGLE] - psi) * slope0
            slope = slope0
            break
        k = _first_at_or_above(knots, psi, k)
        if k >= nk:  # past the last knot (a delay shorter than a step): held
            value = knots[nk - 1, KNOT_POSITION]
            slope = 0.0
            break
        cut_left, cut_right = knots[k - 1, KNOT_CUT] > 0.0, knots[k, KNOT_CUT] > 0.0
        if (cut_left and cut_right) or passes >= MAX_PASSES:
            value, slope = _segment(knots, k, psi)
            break
        if cut_left or cut_right:
            position, position_slope = _segment(knots, k, psi)
            if position > deepest:
                deepest, deepest_slope = position, position_slope
        psi -= spacing
    if deepest > value:
        return deepest, deepest_slope
    return value, slope


@njit(cache=True, error_model="numpy")
def record_knot(knots, nk, t, y, f, par, idx):
    """Append the knot of state ``y`` (rates ``f``) at ``t`` if its bit angle passes the
    largest so far; returns the knot count."""
    nt, b = idx[N_TORSION], idx[BIT_AXIAL]
    phi, phid = idx[TWIST] + nt - 1, idx[TWIST_RATE] + nt - 1
    angle = y[phi]
    if angle <= knots[nk - 1, KNOT_ANGLE]:
        return nk
    spacing = 2.0 * np.pi / par[BLADES]
    behind = surface_height(knots, nk, angle - spacing, spacing, par[SURFACE_SLOPE0])[0]
    knots[nk, 0] = t
    knots[nk, 1] = angle
    knots[nk, 2] = y[phid]
    knots[nk, 3] = f[phid]
    knots[nk, 4] = y[b]
    knots[nk, 5] = y[b + 1]
    knots[nk, 6] = f[b + 1]
    knots[nk, 7] = 1.0 if y[b] > behind else 0.0
    return nk + 1


# -------------------------------------------------------------------------- the bit
@njit(cache=True, error_model="numpy")
def _depth_of_cut(y, par, idx, knots, nk):
    """``(d [m], ∂d/∂φ_b [m/rad])``: ``n (u_b − S(φ_b − 2π/n))`` and its angle slope."""
    nt = idx[N_TORSION]
    n = par[BLADES]
    spacing = 2.0 * np.pi / n
    height, slope = surface_height(
        knots, nk, y[idx[TWIST] + nt - 1] - spacing, spacing, par[SURFACE_SLOPE0]
    )
    return n * (y[idx[BIT_AXIAL]] - height), -n * slope


@njit(cache=True, error_model="numpy")
def _law(d, u_rate, w, par):
    return _forces(
        d,
        u_rate,
        w,
        par[RGD_RADIUS],
        par[RGD_ZETA],
        par[RGD_EPS],
        par[RGD_SIGMA],
        par[RGD_WEAR],
        par[RGD_MU],
        par[RGD_GAMMA],
        par[RGD_AXIAL_SPEED],
        par[RGD_ANGULAR_SPEED],
    )


@njit(cache=True, error_model="numpy")
def bit_jacobian(y, par, idx, knots, nk, jac):
    """The rock's gradients at the bit into ``jac``: ``∂WOB/∂(u_b, u̇_b, φ_b)`` and
    ``∂TOB/∂(u_b, u̇_b, φ_b, φ̇_b)``."""
    nt, b = idx[N_TORSION], idx[BIT_AXIAL]
    d, d_phi = _depth_of_cut(y, par, idx, knots, nk)
    w_d, w_ud, t_d, t_ud, t_w = _force_derivatives(
        d,
        y[b + 1],
        y[idx[TWIST_RATE] + nt - 1],
        par[RGD_RADIUS],
        par[RGD_ZETA],
        par[RGD_EPS],
        par[RGD_SIGMA],
        par[RGD_WEAR],
        par[RGD_MU],
        par[RGD_GAMMA],
        par[RGD_AXIAL_SPEED],
        par[RGD_ANGULAR_SPEED],
    )
    n = par[BLADES]
    jac[0], jac[1], jac[2] = w_d * n, w_ud, w_d * d_phi
    jac[3], jac[4], jac[5], jac[6] = t_d * n, t_ud, t_d * d_phi, t_w


# -------------------------------------------------------------- right-hand side
@njit(cache=True, error_model="numpy")
def _gather(y, idx, work):
    """The axial block with the bit (nodes 0 … N) and the torsion block, positions and
    rates, into ``work`` rows (axial: _QA, _XA; torsion: _QT, _XT)."""
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    v, phi, vd, phid, b = idx[AXIAL], idx[TWIST], idx[AXIAL_RATE], idx[TWIST_RATE], idx[BIT_AXIAL]
    for i in range(na):
        work[_QA, i] = y[v + i]
        work[_XA, i] = y[vd + i]
    work[_QA, na] = y[b]
    work[_XA, na] = y[b + 1]
    for i in range(nt):
        work[_QT, i] = y[phi + i]
        work[_XT, i] = y[phid + i]


@njit(cache=True, error_model="numpy")
def rgd_rhs(t, y, out, par, coef, idx, knots, nk, work):
    """``out = f(t, y)`` under RGD (``work``: (``WORK_ROWS``, n_torsion + 1) scratch); returns
    the depth of cut per revolution [m].

    Both blocks' forces node by node, then each mass solved by its Thomas factors
    (``layout.RGD_*``: from the row below a held top).
    """
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    v, phi, vd, phid, b = idx[AXIAL], idx[TWIST], idx[AXIAL_RATE], idx[TWIST_RATE], idx[BIT_AXIAL]
    if v < 0 or phi < 0 or vd < 0 or phid < 0 or b < 0 or na < 1:  # never (kernels.py)
        return 0.0
    m = nt  # the axial block with the bit has as many nodes as the torsional one
    d, _ = _depth_of_cut(y, par, idx, knots, nk)
    w_bit = y[phid + nt - 1]
    wob, tob = _law(d, y[b + 1], w_bit, par)
    _gather(y, idx, work)
    feed, prescribed = par[FEED] != 0.0, par[PRESCRIBED] != 0.0
    for i in range(m):  # column m of work is 0: the last node's missing neighbour
        ga = -(
            coef[i, _AK] * work[_QA, i]
            + coef[i, _AD] * work[_XA, i]
            + coef[i, _AKO] * work[_QA, i + 1]
            + coef[i, _ADO] * work[_XA, i + 1]
        )
        gt = -(
            coef[i, _TK] * work[_QT, i]
            + coef[i, _TD] * work[_XT, i]
            + coef[i, _TKO] * work[_QT, i + 1]
            + coef[i, _TDO] * work[_XT, i + 1]
        )
        if i > 0:
            ga -= coef[i - 1, _AKO] * work[_QA, i - 1] + coef[i - 1, _ADO] * work[_XA, i - 1]
            gt -= coef[i - 1, _TKO] * work[_QT, i - 1] + coef[i - 1, _TDO] * work[_XT, i - 1]
        else:
            if not feed:
                ga += _axial_force(t, work[_XA, 0], par[AMPLITUDE], par[FREQUENCY], par[KD])
            if not prescribed:
                gt += _pi_torque(t, work[_QT, 0], work[_XT, 0], par[TARGET], par[KP], par[KI])
        work[_GA, i] = ga
        work[_GT, i] = gt
    work[_GA, m - 1] += par[WOB_STATIC] - wob
    work[_GT, m - 1] -= tob
    _solve_mass(coef, _AMO, RGD_AXIAL_INV_PIVOT, RGD_AXIAL_BACK, work, _GA, 1 if feed else 0, m)
    _solve_mass(
        coef, _TMO, RGD_TORSION_INV_PIVOT, RGD_TORSION_BACK, work, _GT, 1 if prescribed else 0, m
    )  # noqa: E501
    for i in range(na):
        out[v + i] = y[vd + i]
        out[vd + i] = work[_GA, i]
    for i in range(nt):
        out[phi + i] = y[phid + i]
        out[phid + i] = work[_GT, i]
    out[idx[PENETRATION]] = y[b + 1]
    out[b] = y[b + 1]
    out[b + 1] = work[_GA, m - 1]
    out[b + 2] = 0.0
    return d


@njit(cache=True, error_model="numpy")
def _solve_mass(coef, off, inv_pivot, back, work, row, first, m):
    """``work[row] ← M⁻¹ work[row]`` by the mass's Thomas factors from row ``first`` (a
    held top's acceleration row 0)."""
    x = 0.0
    for i in range(first, m):
        g = work[row, i] - (coef[i - 1, off] * x if i > first else 0.0)
        x = g * coef[i, inv_pivot]
        work[row, i] = x
    for i in range(m - 2, first - 1, -1):
        x = work[row, i] - coef[i, back] * x
        work[row, i] = x
    for i in range(first):
        work[row, i] = 0.0


@njit(cache=True, error_model="numpy")
def _top_reaction(coef, mass, off, k, ko, d, do, q, w, acc):
    """The top row's reaction [N or N m]: ``(M a + K q + D w)_0``."""
    return (
        coef[0, mass] * acc[0]
        + coef[0, off] * acc[1]
        + coef[0, k] * q[0]
        + coef[0, d] * w[0]
        + (coef[0, ko] * q[1] + coef[0, do] * w[1])
    )


@njit(cache=True, error_model="numpy")
def rgd_sample(t, y, par, coef, idx, knots, nk, work, f, out, column):
    """The reported histories of state ``y`` into ``out[:, column]`` (``f``: scratch of the
    state's size), as the reference's ``DrillStringODE.outputs`` under RGD."""
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    phi, phid, b = idx[TWIST], idx[TWIST_RATE], idx[BIT_AXIAL]
    if phi < 0 or phid < 0 or b < 0:  # never (kernels.py)
        return
    d = rgd_rhs(t, y, f, par, coef, idx, knots, nk, work)
    w_bit = y[phid + nt - 1]
    wob, tob = _law(d, y[b + 1], w_bit, par)
    _gather(y, idx, work)
    if par[PRESCRIBED] != 0.0:
        for i in range(nt):
            work[_GT, i] = f[phid + i]
        torque = _top_reaction(
            coef, _TM, _TMO, _TK, _TKO, _TD, _TDO, work[_QT], work[_XT], work[_GT]
        )
    else:
        torque = _pi_torque(t, y[phi], y[phid], par[TARGET], par[KP], par[KI])
    vd = idx[AXIAL_RATE]
    if par[FEED] != 0.0:
        for i in range(na):
            work[_GA, i] = f[vd + i]
        work[_GA, na] = f[b + 1]
        force = _top_reaction(
            coef, _AM, _AMO, _AK, _AKO, _AD, _ADO, work[_QA], work[_XA], work[_GA]
        )
    else:
        force = _axial_force(t, y[vd], par[AMPLITUDE], par[FREQUENCY], par[KD])
    out[OUT_T, column] = t
    out[OUT_TOP_RPM, column] = y[phid] * OUT_SCALES[OUT_TOP_RPM]
    out[OUT_BIT_RPM, column] = w_bit * OUT_SCALES[OUT_BIT_RPM]
    out[OUT_TOP_ANGLE, column] = y[phi]
    out[OUT_BIT_ANGLE, column] = y[phi + nt - 1]
    out[OUT_TOP_TORQUE, column] = torque * OUT_SCALES[OUT_TOP_TORQUE]
    out[OUT_TOB, column] = tob * OUT_SCALES[OUT_TOB]
    out[OUT_WOB, column] = wob * OUT_SCALES[OUT_WOB]
    out[OUT_HOOK, column] = (par[HOOK_STATIC] - force) * OUT_SCALES[OUT_HOOK]
    out[OUT_ROP, column] = y[b + 1] * OUT_SCALES[OUT_ROP]
    out[OUT_PENETRATION, column] = y[idx[PENETRATION]]
    out[OUT_BIT_LIFT, column] = max(-d / par[BLADES], 0.0) * OUT_SCALES[OUT_BIT_LIFT]
    out[OUT_FRICTION, column] = 0.0  # wall friction is refused under RGD (parameters)


# ------------------------------------------------------------ implicit stages
@njit(cache=True, error_model="numpy")
def _shifted_block(coef, m_col, mo, k, ko, d, do, s, d0, k0, dn, kn, first, m, sfac, col):
    """Thomas factors of ``M + s D' + s² K'`` on rows ``first … m − 1`` into ``sfac``
    (off-diagonal, inverse pivot, back multiplier); ``d0, k0`` join row 0 and ``dn, kn`` the
    last row. The last pivot is kept as the pivot itself (the 2 × 2 bit solve needs it)."""
    s2 = s * s
    back = 0.0
    off = 0.0
    for i in range(first, m):
        pivot = coef[i, m_col] + s * coef[i, d] + s2 * coef[i, k]
        if i > first:
            pivot -= off * back
        if i == 0:
            pivot += s * d0 + s2 * k0
        if i == m - 1:
            pivot += s * dn + s2 * kn
        off = coef[i, mo] + s * coef[i, do] + s2 * coef[i, ko] if i < m - 1 else 0.0
        sfac[i, col] = off
        sfac[i, col + 1] = 1.0 / pivot if i < m - 1 else pivot
        back = off / pivot
        sfac[i, col + 2] = back


@njit(cache=True, error_model="numpy")
def _shifted_rhs(coef, m_col, mo, k, ko, d, do, s, k0, kn, q, w, first, m, r):
    """``r = M̃ b_w − s K' b_q − (s D' + s² K')_{·,held} b_w,held`` on rows ``first … m − 1``
    (``q``, ``w``: the positions and rates of ``b``)."""
    for i in range(first, m):
        total = coef[i, m_col] * w[i] - s * coef[i, k] * q[i]
        if i > first:
            total += coef[i - 1, mo] * w[i - 1]
        if i > 0:
            total -= s * coef[i - 1, ko] * q[i - 1]
        if i == first and i > 0:  # the held row's rate, its column moved to the right
            total -= (s * coef[i - 1, do] + s * s * coef[i - 1, ko]) * w[i - 1]
        if i < m - 1:
            total += coef[i, mo] * w[i + 1] - s * coef[i, ko] * q[i + 1]
        if i == 0:
            total -= s * k0 * q[0]
        if i == m - 1:
            total -= s * kn * q[m - 1]
        r[i] = total


@njit(cache=True, error_model="numpy")
def shifted_factor_rgd(s, jac, par, coef, idx, sfac):
    """Factors of both blocks' shifted matrices for the step (``jac``: :func:`bit_jacobian`)."""
    m = idx[N_TORSION]
    feed, prescribed = par[FEED] != 0.0, par[PRESCRIBED] != 0.0
    _shifted_block(
        coef, _AM, _AMO, _AK, _AKO, _AD, _ADO, s, par[KD], 0.0, jac[1], jac[0],
        1 if feed else 0, m, sfac, _SA_OFF,
    )  # fmt: skip
    _shifted_block(
        coef, _TM, _TMO, _TK, _TKO, _TD, _TDO, s, par[KP], par[KI], jac[6], jac[5],
        1 if prescribed else 0, m, sfac, _ST_OFF,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def solve_shifted_rgd(b, x, s, jac, par, coef, idx, sfac, work):
    """Solve ``(I − s J) x = b`` with the exact Jacobian of the step's start, in O(N).

    Per block ``(M + s D' + s² K') x_w = M b_w − s K' b_q`` and ``x_q = b_q + s x_w``,
    ``K'``, ``D'`` holding the controller's gains at the top and the rock's gradients at
    the bit. The two blocks meet only in their bit rows (``∂WOB/∂φ_b`` and
    ``∂TOB/∂(u_b, u̇_b)``): each is swept down to its last row, the two last rows are
    solved as a 2 × 2 system, and each block is back-substituted.
    """
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    v, phi, vd, phid, bit = idx[AXIAL], idx[TWIST], idx[AXIAL_RATE], idx[TWIST_RATE], idx[BIT_AXIAL]
    if v < 0 or phi < 0 or vd < 0 or phid < 0 or bit < 0 or na < 1:  # never (kernels.py)
        return
    m = nt
    feed, prescribed = par[FEED] != 0.0, par[PRESCRIBED] != 0.0
    fa, ft = 1 if feed else 0, 1 if prescribed else 0
    _gather(b, idx, work)
    qa, wa, qt, wt = work[_QA], work[_XA], work[_QT], work[_XT]
    ra, rt = work[_GA], work[_GT]
    _shifted_rhs(coef, _AM, _AMO, _AK, _AKO, _AD, _ADO, s, 0.0, jac[0], qa, wa, fa, m, ra)
    _shifted_rhs(coef, _TM, _TMO, _TK, _TKO, _TD, _TDO, s, par[KI], jac[5], qt, wt, ft, m, rt)
    last = m - 1
    ra[last] -= s * jac[2] * qt[last]  # ∂WOB/∂φ_b b_φ
    rt[last] -= s * jac[3] * qa[last]  # ∂TOB/∂u_b b_u
    # Forward sweeps to the last rows (y_i = z_i / p_i above them, z kept at the last).
    ya, yt = work[_BA], work[_BT]
    for i in range(fa, last):
        z = ra[i] - (sfac[i - 1, _SA_OFF] * ya[i - 1] if i > fa else 0.0)
        ya[i] = z * sfac[i, _SA_INV]
    for i in range(ft, last):
        z = rt[i] - (sfac[i - 1, _ST_OFF] * yt[i - 1] if i > ft else 0.0)
        yt[i] = z * sfac[i, _ST_INV]
    za = ra[last] - (sfac[last - 1, _SA_OFF] * ya[last - 1] if last > fa else 0.0)
    zt = rt[last] - (sfac[last - 1, _ST_OFF] * yt[last - 1] if last > ft else 0.0)
    p_a, p_t = sfac[last, _SA_INV], sfac[last, _ST_INV]  # the last pivots themselves
    c_at = s * s * jac[2]
    c_ta = s * jac[4] + s * s * jac[3]
    det = p_a * p_t - c_at * c_ta
    xa_last = (za * p_t - c_at * zt) / det
    xt_last = (p_a * zt - c_ta * za) / det
    ya[last], yt[last] = xa_last, xt_last
    for i in range(last - 1, fa - 1, -1):
        ya[i] -= sfac[i, _SA_BACK] * ya[i + 1]
    for i in range(last - 1, ft - 1, -1):
        yt[i] -= sfac[i, _ST_BACK] * yt[i + 1]
    for i in range(fa):  # a held row: its rate's row of J is zero
        ya[i] = wa[i]
    for i in range(ft):
        yt[i] = wt[i]
    for i in range(na):
        x[vd + i] = ya[i]
        x[v + i] = qa[i] + s * ya[i]
    x[bit + 1] = ya[last]
    x[bit] = qa[last] + s * ya[last]
    for i in range(nt):
        x[phid + i] = yt[i]
        x[phi + i] = qt[i] + s * yt[i]
    p = idx[PENETRATION]
    x[p] = b[p] + s * ya[last]
    x[bit + 2] = b[bit + 2]


@njit(cache=True, error_model="numpy")
def time_derivative_rgd(t, par, coef, idx, out, work):
    """``∂f/∂t`` at fixed state: the axial excitation and the PI ramp (a held top has none)."""
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    vd, phid, b = idx[AXIAL_RATE], idx[TWIST_RATE], idx[BIT_AXIAL]
    out[:] = 0.0
    if vd < 0 or phid < 0 or b < 0:  # never (kernels.py)
        return
    m = nt
    for i in range(m):
        work[_GA, i] = 0.0
        work[_GT, i] = 0.0
    if par[FEED] == 0.0:
        work[_GA, 0] = -par[AMPLITUDE] * par[FREQUENCY] * np.cos(par[FREQUENCY] * t)
        _solve_mass(coef, _AMO, RGD_AXIAL_INV_PIVOT, RGD_AXIAL_BACK, work, _GA, 0, m)
        for i in range(na):
            out[vd + i] = work[_GA, i]
        out[b + 1] = work[_GA, m - 1]
    if par[PRESCRIBED] == 0.0:
        work[_GT, 0] = par[KI] * par[TARGET]
        _solve_mass(coef, _TMO, RGD_TORSION_INV_PIVOT, RGD_TORSION_BACK, work, _GT, 0, m)
        for i in range(nt):
            out[phid + i] = work[_GT, i]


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
