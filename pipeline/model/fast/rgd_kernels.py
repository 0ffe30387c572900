"""Compiled RGD path: the right-hand side, history samples and Rosenbrock stage solves of
``bit.law = rgd`` (docs/model.md §13).

Same state and physics as the reference path (:class:`pipeline.model.dynamics.DrillStringODE`
under RGD): the bit's axial dof is free and joins the axial block (nodes ``0 … N``, the
flight block of :mod:`~pipeline.model.fast.layout`), the rock's force and torque follow
the model's own regularized law (:func:`pipeline.model.rgd.rgd_forces`, compiled here),
and a prescribed top (``PRESCRIBED``, ``FEED``) holds its row's acceleration at 0 while
the rows below it are solved.

The rock surface the depth of cut is measured against is
:mod:`~pipeline.model.fast.rgd_surface`'s; the integrator is
:mod:`~pipeline.model.fast.rgd_integrator`'s.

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
from pipeline.model.fast.layout import (
    AMPLITUDE,
    AXIAL,
    AXIAL_RATE,
    BIT_AXIAL,
    BLADES,
    DAMP_DIAG,
    DAMP_OFF,
    FEED,
    FLIGHT_BLOCK,
    FREQUENCY,
    HOOK_STATIC,
    KD,
    KI,
    KP,
    MASS_DIAG,
    MASS_OFF,
    N_AXIAL,
    N_TORSION,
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
    STIFF_DIAG,
    STIFF_OFF,
    SURFACE_SLOPE0,
    TARGET,
    TORSION_BLOCK,
    TWIST,
    TWIST_RATE,
    WOB_STATIC,
)
from pipeline.model.fast.rgd_surface import surface_height
from pipeline.model.rgd import rgd_force_derivatives, rgd_forces

_forces = njit(cache=True, error_model="numpy")(rgd_forces)
_force_derivatives = njit(cache=True, error_model="numpy")(rgd_force_derivatives)
_pi_torque = njit(cache=True, error_model="numpy")(pi_torque_law)
_axial_force = njit(cache=True, error_model="numpy")(axial_force_law)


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
