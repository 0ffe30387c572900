"""Compiled kernels of the bit in flight (unilateral contact) and of the contact events.

In flight the bit row joins the axial block (``layout.FLIGHT_BLOCK``, ``n_axial + 1``
rows, the bit's displacement and velocity at ``idx[BIT_AXIAL]`` and the next slot)
with no rock force: the static WOB the rock carried on bottom loads the bit row, the
bit neither cuts nor feels torque, and the two blocks are uncoupled. Every kernel is
O(N), like those of :mod:`pipeline.model.fast.kernels`, which dispatch here when the
state's contact phase says flight.

The events that switch the phase are in :mod:`pipeline.model.fast.events`.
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
    DAMP_DIAG,
    DAMP_OFF,
    FLIGHT_BLOCK,
    FREQUENCY,
    KD,
    KI,
    KP,
    MASS_BACK,
    MASS_DIAG,
    MASS_INV_PIVOT,
    MASS_OFF,
    N_AXIAL,
    N_TORSION,
    PENETRATION,
    SHIFTED_AXIAL,
    SHIFTED_BACK,
    SHIFTED_INV_PIVOT,
    SHIFTED_OFF,
    SHIFTED_TORSION,
    STIFF_DIAG,
    STIFF_OFF,
    TARGET,
    TORSION_BLOCK,
    TWIST,
    TWIST_RATE,
    WOB_STATIC,
)

_pi_torque = njit(cache=True, error_model="numpy")(pi_torque_law)
_axial_force = njit(cache=True, error_model="numpy")(axial_force_law)

_FK, _FKO = FLIGHT_BLOCK + STIFF_DIAG, FLIGHT_BLOCK + STIFF_OFF
_FD, _FDO = FLIGHT_BLOCK + DAMP_DIAG, FLIGHT_BLOCK + DAMP_OFF
_FM, _FMO = FLIGHT_BLOCK + MASS_DIAG, FLIGHT_BLOCK + MASS_OFF
_FIP, _FBK = FLIGHT_BLOCK + MASS_INV_PIVOT, FLIGHT_BLOCK + MASS_BACK
_TK, _TKO = TORSION_BLOCK + STIFF_DIAG, TORSION_BLOCK + STIFF_OFF
_TD, _TDO = TORSION_BLOCK + DAMP_DIAG, TORSION_BLOCK + DAMP_OFF
_TM, _TMO = TORSION_BLOCK + MASS_DIAG, TORSION_BLOCK + MASS_OFF
_TIP, _TBK = TORSION_BLOCK + MASS_INV_PIVOT, TORSION_BLOCK + MASS_BACK
_SAO, _SAI, _SAB = (
    SHIFTED_AXIAL + SHIFTED_OFF,
    SHIFTED_AXIAL + SHIFTED_INV_PIVOT,
    SHIFTED_AXIAL + SHIFTED_BACK,
)
_STO, _STI, _STB = (
    SHIFTED_TORSION + SHIFTED_OFF,
    SHIFTED_TORSION + SHIFTED_INV_PIVOT,
    SHIFTED_TORSION + SHIFTED_BACK,
)


@njit(cache=True, error_model="numpy")
def flying(y, idx):
    """True when the state's contact phase is flight (never for a locked bit)."""
    b = idx[BIT_AXIAL]
    return b >= 0 and y[b + 2] < 0.5


@njit(cache=True, error_model="numpy")
def _slot(idx, first, bit, i):
    """Index in ``y`` of node ``i`` of the flight block's part starting at ``first``."""
    return first + i if i < idx[N_AXIAL] else bit


@njit(cache=True, error_model="numpy")
def rhs_flight(t, y, out, par, coef, idx):
    """``out = f(t, y)`` in flight; returns the WOB (0)."""
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    v, phi, vd, phid = idx[AXIAL], idx[TWIST], idx[AXIAL_RATE], idx[TWIST_RATE]
    bq = idx[BIT_AXIAL]
    bw = bq + 1
    n = na + 1
    xa = 0.0
    for i in range(n):
        q, w = _slot(idx, v, bq, i), _slot(idx, vd, bw, i)
        f = -(coef[i, _FK] * y[q] + coef[i, _FD] * y[w])
        if i > 0:
            qp, wp = _slot(idx, v, bq, i - 1), _slot(idx, vd, bw, i - 1)
            f -= coef[i - 1, _FKO] * y[qp] + coef[i - 1, _FDO] * y[wp]
        if i < n - 1:
            qn, wn = _slot(idx, v, bq, i + 1), _slot(idx, vd, bw, i + 1)
            f -= coef[i, _FKO] * y[qn] + coef[i, _FDO] * y[wn]
        if i == 0:
            f += _axial_force(t, y[vd], par[AMPLITUDE], par[FREQUENCY], par[KD])
        if i == n - 1:
            f += par[WOB_STATIC]  # the static WOB the rock no longer carries
        xa = f * coef[0, _FIP] if i == 0 else (f - coef[i - 1, _FMO] * xa) * coef[i, _FIP]
        out[_slot(idx, vd, bw, i)] = xa
    for j in range(n - 1):
        i = n - 2 - j
        xa = out[_slot(idx, vd, bw, i)] - coef[i, _FBK] * xa
        out[_slot(idx, vd, bw, i)] = xa
    xt = 0.0
    for i in range(nt):
        f = -(coef[i, _TK] * y[phi + i] + coef[i, _TD] * y[phid + i])
        if i > 0:
            f -= coef[i - 1, _TKO] * y[phi + i - 1] + coef[i - 1, _TDO] * y[phid + i - 1]
        if i < nt - 1:
            f -= coef[i, _TKO] * y[phi + i + 1] + coef[i, _TDO] * y[phid + i + 1]
        if i == 0:
            f += _pi_torque(t, y[phi], y[phid], par[TARGET], par[KP], par[KI])
            xt = f * coef[0, _TIP]
        else:
            xt = (f - coef[i - 1, _TMO] * xt) * coef[i, _TIP]
        out[phid + i] = xt
    for j in range(nt - 1):
        i = nt - 2 - j
        xt = out[phid + i] - coef[i, _TBK] * xt
        out[phid + i] = xt
    for i in range(na):
        out[v + i] = y[vd + i]
    for i in range(nt):
        out[phi + i] = y[phid + i]
    out[bq] = y[bw]
    out[bq + 2] = 0.0
    out[idx[PENETRATION]] = 0.0
    return 0.0


@njit(cache=True, error_model="numpy")
def time_derivative_flight(t, par, coef, idx, out):
    """``∂f/∂t`` in flight: the excitation through the flight block, the PI ramp."""
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    vd, phid = idx[AXIAL_RATE], idx[TWIST_RATE]
    bw = idx[BIT_AXIAL] + 1
    n = na + 1
    out[:] = 0.0
    xa = -par[AMPLITUDE] * par[FREQUENCY] * np.cos(par[FREQUENCY] * t) * coef[0, _FIP]
    out[vd] = xa
    for i in range(1, n):
        xa = -coef[i - 1, _FMO] * xa * coef[i, _FIP]
        out[_slot(idx, vd, bw, i)] = xa
    for j in range(n - 1):
        i = n - 2 - j
        xa = out[_slot(idx, vd, bw, i)] - coef[i, _FBK] * xa
        out[_slot(idx, vd, bw, i)] = xa
    xt = par[KI] * par[TARGET] * coef[0, _TIP]
    out[phid] = xt
    for i in range(1, nt):
        xt = -coef[i - 1, _TMO] * xt * coef[i, _TIP]
        out[phid + i] = xt
    for j in range(nt - 1):
        i = nt - 2 - j
        xt = out[phid + i] - coef[i, _TBK] * xt
        out[phid + i] = xt


@njit(cache=True, error_model="numpy")
def solve_shifted_flight(b, x, s, par, coef, idx, fac):
    """Solve ``(I − s J) x = b`` in flight (J exact), O(N): per block
    ``(M + s D' + s² K') x_w = M b_w − s K' b_q``, ``x_q = b_q + s x_w``."""
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    v, phi, vd, phid = idx[AXIAL], idx[TWIST], idx[AXIAL_RATE], idx[TWIST_RATE]
    bq = idx[BIT_AXIAL]
    bw = bq + 1
    n = na + 1
    xa = 0.0
    for i in range(n):
        q, w = _slot(idx, v, bq, i), _slot(idx, vd, bw, i)
        r = coef[i, _FM] * b[w] - s * coef[i, _FK] * b[q]
        if i > 0:
            qp, wp = _slot(idx, v, bq, i - 1), _slot(idx, vd, bw, i - 1)
            r += coef[i - 1, _FMO] * b[wp] - s * coef[i - 1, _FKO] * b[qp]
        if i < n - 1:
            qn, wn = _slot(idx, v, bq, i + 1), _slot(idx, vd, bw, i + 1)
            r += coef[i, _FMO] * b[wn] - s * coef[i, _FKO] * b[qn]
        xa = r * fac[0, _SAI] if i == 0 else (r - fac[i - 1, _SAO] * xa) * fac[i, _SAI]
        x[w] = xa
    for j in range(n - 1):
        i = n - 2 - j
        w = _slot(idx, vd, bw, i)
        xa = x[w] - fac[i, _SAB] * xa
        x[w] = xa
    xt = 0.0
    for i in range(nt):
        r = coef[i, _TM] * b[phid + i] - s * coef[i, _TK] * b[phi + i]
        if i == 0:
            r -= s * par[KI] * b[phi]
        if i > 0:
            r += coef[i - 1, _TMO] * b[phid + i - 1] - s * coef[i - 1, _TKO] * b[phi + i - 1]
        if i < nt - 1:
            r += coef[i, _TMO] * b[phid + i + 1] - s * coef[i, _TKO] * b[phi + i + 1]
        xt = r * fac[0, _STI] if i == 0 else (r - fac[i - 1, _STO] * xt) * fac[i, _STI]
        x[phid + i] = xt
    for j in range(nt - 1):
        i = nt - 2 - j
        xt = x[phid + i] - fac[i, _STB] * xt
        x[phid + i] = xt
    for i in range(n):
        q, w = _slot(idx, v, bq, i), _slot(idx, vd, bw, i)
        x[q] = b[q] + s * x[w]
    for i in range(nt):
        x[phi + i] = b[phi + i] + s * x[phid + i]
    x[idx[PENETRATION]] = b[idx[PENETRATION]]
    x[bq + 2] = b[bq + 2]
