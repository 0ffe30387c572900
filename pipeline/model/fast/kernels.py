"""Compiled right-hand side and linear solves of the drill-string ODE (numba, cached).

Same state layout and physics as :class:`pipeline.model.dynamics.DrillStringODE`;
the bit and top-drive laws are the model's own functions compiled here, so the
physics is written once. Every operation is O(N): tridiagonal products and
Thomas solves, no dense matrix anywhere.

System arrays (``sysmat``, shape (16, N + 1)); rows 0–7 the axial block, 8–15
the torsional block, each as mass diag/off, stiffness diag/off, damping
diag/off, then the mass's Thomas factors (multipliers, inverse pivots).
Scalars (``par``): see ``PAR_*`` indices.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.model.bit_rock import (
    rop_law,
    rop_law_derivatives,
    torque_law,
    torque_law_derivatives,
)
from pipeline.model.control import axial_force_law, pi_torque_law

_torque = njit(cache=True)(torque_law)
_torque_derivatives = njit(cache=True)(torque_law_derivatives)
_rop = njit(cache=True)(rop_law)
_rop_derivatives = njit(cache=True)(rop_law_derivatives)
_pi_torque = njit(cache=True)(pi_torque_law)
_axial_force = njit(cache=True)(axial_force_law)

(
    PAR_KP,
    PAR_KI,
    PAR_KD,
    PAR_TARGET,
    PAR_AMPLITUDE,
    PAR_FREQUENCY,
    PAR_WOB,
    PAR_ROW_MASS,
    PAR_ROW_DAMPING,
    PAR_ROW_STIFFNESS,
    PAR_EPS,
    PAR_A1,
    PAR_A2,
    PAR_A3,
    PAR_A4,
    PAR_A5,
    PAR_REGULARIZED,
    PAR_DIVERGENCE,
    PAR_COUNT,
) = range(19)

MASS, MASS_OFF, STIFF, STIFF_OFF, DAMP, DAMP_OFF, FACTOR, PIVOT = range(8)
TORSION = 8


@njit(cache=True)
def tri_matvec(diag, off, x, xo, out, oo, n):
    """``out[oo:oo + n] = A x[xo:xo + n]`` for the symmetric tridiagonal A (diag, off).

    Offsets rather than slices: slicing in the innermost kernel costs as much as
    the arithmetic at the element counts used here.
    """
    if n == 1:
        out[oo] = diag[0] * x[xo]
        return
    out[oo] = diag[0] * x[xo] + off[0] * x[xo + 1]
    for i in range(1, n - 1):
        out[oo + i] = off[i - 1] * x[xo + i - 1] + diag[i] * x[xo + i] + off[i] * x[xo + i + 1]
    out[oo + n - 1] = off[n - 2] * x[xo + n - 2] + diag[n - 1] * x[xo + n - 1]


@njit(cache=True)
def tri_factor(diag, off, factor, pivot, n):
    """Thomas factors: multipliers ``factor`` and inverse pivots ``pivot``."""
    pivot[0] = 1.0 / diag[0]
    for i in range(1, n):
        factor[i - 1] = off[i - 1] * pivot[i - 1]
        pivot[i] = 1.0 / (diag[i] - factor[i - 1] * off[i - 1])


@njit(cache=True)
def tri_solve(off, factor, pivot, b, bo, x, xo, n):
    """Solve ``A x[xo:xo + n] = b[bo:bo + n]`` from the Thomas factors of A (x may alias b)."""
    x[xo] = b[bo]
    for i in range(1, n):
        x[xo + i] = b[bo + i] - factor[i - 1] * x[xo + i - 1]
    x[xo + n - 1] *= pivot[n - 1]
    for i in range(n - 2, -1, -1):
        x[xo + i] = (x[xo + i] - off[i] * x[xo + i + 1]) * pivot[i]


@njit(cache=True)
def _block_force(m, base, x, q, qd, out, n):
    """``out[0:n] = −(K x[q:q + n] + D x[qd:qd + n])`` for the block whose rows start at ``base``.

    Both products in one pass, reading ``sysmat`` by row index: views of its rows cost
    as much as the arithmetic at 7 elements (rhs ≈ 25 % faster than two ``tri_matvec``).
    """
    ks, ko, ds, do = base + STIFF, base + STIFF_OFF, base + DAMP, base + DAMP_OFF
    if n == 1:
        out[0] = -(m[ks, 0] * x[q] + m[ds, 0] * x[qd])
        return
    out[0] = -(m[ks, 0] * x[q] + m[ko, 0] * x[q + 1] + m[ds, 0] * x[qd] + m[do, 0] * x[qd + 1])
    for i in range(1, n - 1):
        out[i] = -(
            m[ko, i - 1] * x[q + i - 1]
            + m[ks, i] * x[q + i]
            + m[ko, i] * x[q + i + 1]
            + m[do, i - 1] * x[qd + i - 1]
            + m[ds, i] * x[qd + i]
            + m[do, i] * x[qd + i + 1]
        )
    i = n - 1
    out[i] = -(
        m[ko, i - 1] * x[q + i - 1]
        + m[ks, i] * x[q + i]
        + m[do, i - 1] * x[qd + i - 1]
        + m[ds, i] * x[qd + i]
    )


@njit(cache=True)
def _mass_solve(m, base, b, x, xo, n):
    """:func:`tri_solve` with the block's mass factors read by row index; ``b`` from 0."""
    mo, fa, pv = base + MASS_OFF, base + FACTOR, base + PIVOT
    x[xo] = b[0]
    for i in range(1, n):
        x[xo + i] = b[i] - m[fa, i - 1] * x[xo + i - 1]
    x[xo + n - 1] *= m[pv, n - 1]
    for i in range(n - 2, -1, -1):
        x[xo + i] = (x[xo + i] - m[mo, i] * x[xo + i + 1]) * m[pv, i]


@njit(cache=True)
def rhs(t, y, par, sysmat, na, nt, out, work):
    """``out = f(t, y)``; returns the dynamic WOB [N]. ``work`` has length ≥ 2 (N + 1)."""
    iv, ip, ivd, ipd = 0, na, na + nt, 2 * na + nt
    # Axial: v̈ = M⁻¹ (−K v − D v̇ + e0 F_top(t)), the force assembled in work[0:na].
    _block_force(sysmat, 0, y, iv, ivd, work, na)
    work[0] += _axial_force(t, y[ivd], par[PAR_AMPLITUDE], par[PAR_FREQUENCY], par[PAR_KD])
    _mass_solve(sysmat, 0, work, out, ivd, na)
    wob = par[PAR_WOB] - (
        par[PAR_ROW_MASS] * out[ivd + na - 1]
        + par[PAR_ROW_DAMPING] * y[ivd + na - 1]
        + par[PAR_ROW_STIFFNESS] * y[iv + na - 1]
    )
    w = y[ipd + nt - 1]
    _block_force(sysmat, TORSION, y, ip, ipd, work, nt)
    work[0] += _pi_torque(t, y[ip], y[ipd], par[PAR_TARGET], par[PAR_KP], par[PAR_KI])
    work[nt - 1] -= _torque(
        w, wob, par[PAR_EPS], par[PAR_A1], par[PAR_A2], par[PAR_A3], par[PAR_A4], par[PAR_A5]
    )
    _mass_solve(sysmat, TORSION, work, out, ipd, nt)
    for i in range(na):
        out[iv + i] = y[ivd + i]
    for i in range(nt):
        out[ip + i] = y[ipd + i]
    out[2 * (na + nt)] = _rop(
        w, wob, par[PAR_EPS], par[PAR_A1], par[PAR_A2], par[PAR_A3], par[PAR_REGULARIZED] != 0.0
    )
    return wob


@njit(cache=True)
def bit_sensitivities(y, wob, par, na, nt):
    """``(∂T/∂w, ∂T/∂WOB, ∂ROP/∂w, ∂ROP/∂WOB)`` at the bit for state ``y`` and its WOB."""
    w = y[2 * na + 2 * nt - 1]
    t_w, t_f = _torque_derivatives(
        w, wob, par[PAR_EPS], par[PAR_A1], par[PAR_A2], par[PAR_A3], par[PAR_A4], par[PAR_A5]
    )
    r_w, r_f = _rop_derivatives(
        w, wob, par[PAR_EPS], par[PAR_A1], par[PAR_A2], par[PAR_A3], par[PAR_REGULARIZED] != 0.0
    )
    return t_w, t_f, r_w, r_f


@njit(cache=True)
def shifted_factor(blk, s, extra_d0, extra_dn, extra_k0, fac, row, n):
    """Thomas factors of ``M + s D' + s² K'`` for one block into ``fac[row:row + 3]``.

    ``D'`` and ``K'`` add ``extra_d0``/``extra_k0`` at node 0 and ``extra_dn`` at
    the last node to the block's damping and stiffness: the linearized controller
    gains and the bit's friction slope. Rows: multipliers, inverse pivots, off-diagonal.
    """
    s2 = s * s
    factor, pivot, off = fac[row], fac[row + 1], fac[row + 2]
    for i in range(n):
        pivot[i] = blk[MASS][i] + s * blk[DAMP][i] + s2 * blk[STIFF][i]
    for i in range(n - 1):
        off[i] = blk[MASS_OFF][i] + s * blk[DAMP_OFF][i] + s2 * blk[STIFF_OFF][i]
    pivot[0] += s * extra_d0 + s2 * extra_k0
    pivot[n - 1] += s * extra_dn
    # pivot[] holds the diagonal until each entry is replaced by its inverse pivot.
    pivot[0] = 1.0 / pivot[0]
    for i in range(1, n):
        factor[i - 1] = off[i - 1] * pivot[i - 1]
        pivot[i] = 1.0 / (pivot[i] - factor[i - 1] * off[i - 1])


@njit(cache=True)
def solve_shifted(b_in, x, s, par, sysmat, na, nt, sens, fac, work):
    """Solve ``(I − s J) x = b_in`` with the exact Jacobian J at the step's start, in O(N).

    Per block, with positions q and rates w: ``(M + s D' + s² K') x_w = M b_w − s K' b_q``
    and ``x_q = b_q + s x_w``; the bit's WOB coupling enters the torsional right-hand
    side as a known term once the axial block is solved. ``sens`` holds the bit
    sensitivities, ``fac`` (6, N + 1) the shifted factors from :func:`shifted_factor`.
    """
    a = sysmat
    b = sysmat[TORSION:]
    iv, ip, ivd, ipd = 0, na, na + nt, 2 * na + nt
    # sens[0] (∂T/∂w) lives in the shifted torsion factors already.
    t_f, r_w, r_f = sens[1], sens[2], sens[3]
    tri_matvec(a[MASS], a[MASS_OFF], b_in, ivd, work, 0, na)
    tri_matvec(a[STIFF], a[STIFF_OFF], b_in, iv, work, nt, na)
    for i in range(na):
        work[i] -= s * work[nt + i]
    tri_solve(fac[2], fac[0], fac[1], work, 0, x, ivd, na)
    for i in range(na):
        x[iv + i] = b_in[iv + i] + s * x[ivd + i]
    last = na - 1
    # ∂WOB · x_a: the axial acceleration part is (x_w − b_w) / s by the axial rows.
    d_wob = -(
        par[PAR_ROW_MASS] * (x[ivd + last] - b_in[ivd + last]) / s
        + par[PAR_ROW_DAMPING] * x[ivd + last]
        + par[PAR_ROW_STIFFNESS] * x[iv + last]
    )
    tri_matvec(b[MASS], b[MASS_OFF], b_in, ipd, work, 0, nt)
    tri_matvec(b[STIFF], b[STIFF_OFF], b_in, ip, work, nt, nt)
    for i in range(nt):
        work[i] -= s * work[nt + i]
    work[0] -= s * par[PAR_KI] * b_in[ip]
    work[nt - 1] -= s * t_f * d_wob
    tri_solve(fac[5], fac[3], fac[4], work, 0, x, ipd, nt)
    for i in range(nt):
        x[ip + i] = b_in[ip + i] + s * x[ipd + i]
    n = 2 * (na + nt)
    x[n] = b_in[n] + s * (r_w * x[ipd + nt - 1] + r_f * d_wob)


@njit(cache=True)
def time_derivative(t, par, sysmat, na, nt, sens, out, work):
    """``∂f/∂t`` at fixed state: the excitation, the PI ramp and their effect through the WOB."""
    a = sysmat
    b = sysmat[TORSION:]
    n = 2 * (na + nt) + 1
    for i in range(n):
        out[i] = 0.0
    for i in range(nt):
        work[i] = 0.0
    amplitude, frequency = par[PAR_AMPLITUDE], par[PAR_FREQUENCY]
    work[0] = -amplitude * frequency * np.cos(frequency * t)
    ivd, ipd = na + nt, 2 * na + nt
    tri_solve(a[MASS_OFF], a[FACTOR], a[PIVOT], work, 0, out, ivd, na)
    wob_t = -par[PAR_ROW_MASS] * out[ivd + na - 1]
    for i in range(nt):
        work[i] = 0.0
    work[0] = par[PAR_KI] * par[PAR_TARGET]
    work[nt - 1] = -sens[1] * wob_t
    tri_solve(b[MASS_OFF], b[FACTOR], b[PIVOT], work, 0, out, ipd, nt)
    out[n - 1] = sens[3] * wob_t
