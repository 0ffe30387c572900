"""Compiled right-hand side, history samples and shifted solves of the drill-string ODE.

Same state and physics as :class:`pipeline.model.dynamics.DrillStringODE`; the bit and
top-drive laws are the model's own functions compiled here, so the physics is written
once. The arrays are those of :mod:`pipeline.model.fast.layout`. Every operation is
O(N) and fused: the force of a node is assembled inside the Thomas sweep that solves
for its acceleration, and the axial and torsional sweeps run interleaved (two
independent dependency chains, so one's latency hides the other's). The last axial
pivot row is final after the forward sweep, so the WOB, the bit torque and the
torsional last row follow it before either back substitution.

Under unilateral contact the state carries the bit's axial dof and the contact phase
(``idx[BIT_AXIAL]``); on bottom these kernels run as for the locked bit, in flight
:func:`rhs` hands over to :mod:`pipeline.model.fast.flight`.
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
from pipeline.model.fast.flight import flying, rhs_flight
from pipeline.model.fast.layout import (
    A1,
    A2,
    A3,
    A4,
    A5,
    AMPLITUDE,
    AXIAL,
    AXIAL_BLOCK,
    AXIAL_RATE,
    BIT_AXIAL,
    DAMP_DIAG,
    DAMP_OFF,
    EPS,
    FLIGHT_BLOCK,
    FREQUENCY,
    FRICTION,
    FRICTION_SPEED,
    HOOK_STATIC,
    KD,
    KI,
    KP,
    MASS_BACK,
    MASS_DIAG,
    MASS_INV_PIVOT,
    MASS_OFF,
    MU_KINETIC,
    MU_STATIC,
    N_AXIAL,
    N_TORSION,
    NORMAL,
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
    PLATEAU_SPEED,
    RADIUS,
    REGULARIZED,
    ROW_DAMPING,
    ROW_MASS,
    ROW_STIFFNESS,
    SHIFTED_AXIAL,
    SHIFTED_BACK,
    SHIFTED_INV_PIVOT,
    SHIFTED_OFF,
    SHIFTED_TORSION,
    SLOPE_AXIAL,
    SLOPE_TORSION,
    STIFF_DIAG,
    STIFF_OFF,
    STRIBECK_SPEED,
    TARGET,
    TORSION_BLOCK,
    TWIST,
    TWIST_RATE,
    WOB_STATIC,
)
from pipeline.model.wall_friction import friction_law_derivatives_scalar, friction_law_scalar

# Every kernel is compiled with numpy's error model: no zero-division checks in the loops.
_torque = njit(cache=True, error_model="numpy")(torque_law)
_torque_derivatives = njit(cache=True, error_model="numpy")(torque_law_derivatives)
_rop = njit(cache=True, error_model="numpy")(rop_law)
_rop_derivatives = njit(cache=True, error_model="numpy")(rop_law_derivatives)
_pi_torque = njit(cache=True, error_model="numpy")(pi_torque_law)
_axial_force = njit(cache=True, error_model="numpy")(axial_force_law)
_friction = njit(cache=True, error_model="numpy")(friction_law_scalar)
_friction_derivatives = njit(cache=True, error_model="numpy")(friction_law_derivatives_scalar)

# _NON_NEGATIVE: each kernel returns at once if a state offset read from ``idx`` were
# negative or the axial block empty. That never happens, but it tells the compiler so,
# so it drops numba's negative-index wraparound from every ``y[offset + i]``: about 20 %
# of the right-hand side's time.


_AK, _AKO = AXIAL_BLOCK + STIFF_DIAG, AXIAL_BLOCK + STIFF_OFF
_AD, _ADO = AXIAL_BLOCK + DAMP_DIAG, AXIAL_BLOCK + DAMP_OFF
_AM, _AMO = AXIAL_BLOCK + MASS_DIAG, AXIAL_BLOCK + MASS_OFF
_AIP, _ABK = AXIAL_BLOCK + MASS_INV_PIVOT, AXIAL_BLOCK + MASS_BACK
_TK, _TKO = TORSION_BLOCK + STIFF_DIAG, TORSION_BLOCK + STIFF_OFF
_TD, _TDO = TORSION_BLOCK + DAMP_DIAG, TORSION_BLOCK + DAMP_OFF
_TM, _TMO = TORSION_BLOCK + MASS_DIAG, TORSION_BLOCK + MASS_OFF
_TIP, _TBK = TORSION_BLOCK + MASS_INV_PIVOT, TORSION_BLOCK + MASS_BACK


@njit(cache=True, error_model="numpy")
def rhs(t, y, out, par, coef, idx):
    """``out = f(t, y)``; returns the dynamic WOB [N].

    Axial rows 0 … na − 1 and torsional rows 0 … nt − 2 share the forward loop (nt =
    na + 1). A block's off-diagonal entries past its last row are zero in ``coef``, so
    the axial last row needs no peeling: its right neighbour term vanishes.
    """
    if flying(y, idx):
        return rhs_flight(t, y, out, par, coef, idx)
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    v, phi, vd, phid = idx[AXIAL], idx[TWIST], idx[AXIAL_RATE], idx[TWIST_RATE]
    if v < 0 or phi < 0 or vd < 0 or phid < 0 or na < 1:  # never: see _NON_NEGATIVE
        return 0.0
    fa = _axial_force(t, y[vd], par[AMPLITUDE], par[FREQUENCY], par[KD]) - (
        coef[0, _AK] * y[v]
        + coef[0, _AD] * y[vd]
        + coef[0, _AKO] * y[v + 1]
        + coef[0, _ADO] * y[vd + 1]
    )
    ft = _pi_torque(t, y[phi], y[phid], par[TARGET], par[KP], par[KI]) - (
        coef[0, _TK] * y[phi]
        + coef[0, _TD] * y[phid]
        + coef[0, _TKO] * y[phi + 1]
        + coef[0, _TDO] * y[phid + 1]
    )
    walls = par[FRICTION] != 0.0
    if walls:
        fw, tw = _wall(y[vd], y[phid], 0, par, coef)
        fa += fw
        ft += tw
    xa = fa * coef[0, _AIP]
    xt = ft * coef[0, _TIP]
    out[vd] = xa
    out[phid] = xt
    for i in range(1, na):
        fa = -(
            coef[i, _AK] * y[v + i]
            + coef[i, _AD] * y[vd + i]
            + coef[i - 1, _AKO] * y[v + i - 1]
            + coef[i - 1, _ADO] * y[vd + i - 1]
            + coef[i, _AKO] * y[v + i + 1]
            + coef[i, _ADO] * y[vd + i + 1]
        )
        ft = -(
            coef[i, _TK] * y[phi + i]
            + coef[i, _TD] * y[phid + i]
            + coef[i - 1, _TKO] * y[phi + i - 1]
            + coef[i - 1, _TDO] * y[phid + i - 1]
            + coef[i, _TKO] * y[phi + i + 1]
            + coef[i, _TDO] * y[phid + i + 1]
        )
        if walls:
            fw, tw = _wall(y[vd + i], y[phid + i], i, par, coef)
            fa += fw
            ft += tw
        xa = (fa - coef[i - 1, _AMO] * xa) * coef[i, _AIP]
        xt = (ft - coef[i - 1, _TMO] * xt) * coef[i, _TIP]
        out[vd + i] = xa
        out[phid + i] = xt
    # The axial forward sweep is done: its last row is final and gives the WOB.
    wob = _wob(par, xa, y[vd + na - 1], y[v + na - 1])
    i = nt - 1
    w = y[phid + i]
    ft = -_torque(w, wob, par[EPS], par[A1], par[A2], par[A3], par[A4], par[A5]) - (
        coef[i, _TK] * y[phi + i]
        + coef[i, _TD] * y[phid + i]
        + coef[i - 1, _TKO] * y[phi + i - 1]
        + coef[i - 1, _TDO] * y[phid + i - 1]
    )
    if walls:  # the bit node slides in rotation only (its axial dof held)
        ft += _wall(0.0, w, i, par, coef)[1]
    xt = (ft - coef[i - 1, _TMO] * xt) * coef[i, _TIP]
    out[phid + i] = xt
    for j in range(na - 1):  # back substitutions, interleaved
        it = nt - 2 - j
        ia = na - 2 - j
        xt = out[phid + it] - coef[it, _TBK] * xt
        xa = out[vd + ia] - coef[ia, _ABK] * xa
        out[phid + it] = xt
        out[vd + ia] = xa
    out[phid] -= coef[0, _TBK] * xt
    for i in range(na):
        out[v + i] = y[vd + i]
    for i in range(nt):
        out[phi + i] = y[phid + i]
    out[idx[PENETRATION]] = _rop(
        w, wob, par[EPS], par[A1], par[A2], par[A3], par[REGULARIZED] != 0.0
    )
    b = idx[BIT_AXIAL]
    if b >= 0:  # on bottom: the bit held at the bottom, the phase constant
        out[b] = y[b + 1]
        out[b + 1] = 0.0
        out[b + 2] = 0.0
    return wob


@njit(cache=True, error_model="numpy")
def _wall(axial_rate, twist_rate, i, par, coef):
    """The wall friction ``(axial force [N], torque [N m])`` on node ``i``."""
    return _friction(
        axial_rate,
        twist_rate,
        coef[i, NORMAL],
        coef[i, RADIUS],
        par[MU_STATIC],
        par[MU_KINETIC],
        par[FRICTION_SPEED],
        par[STRIBECK_SPEED],
        par[PLATEAU_SPEED],
    )


@njit(cache=True, error_model="numpy")
def wall_torque(y, par, coef, idx):
    """The wall friction's torque on the whole string [N m], positive against a forward
    rotation (0 without friction)."""
    if par[FRICTION] == 0.0:
        return 0.0
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    vd, phid = idx[AXIAL_RATE], idx[TWIST_RATE]
    if vd < 0 or phid < 0:  # never: see _NON_NEGATIVE
        return 0.0
    total = 0.0
    for i in range(nt):
        total -= _wall(y[vd + i] if i < na else 0.0, y[phid + i], i, par, coef)[1]
    return total


@njit(cache=True, error_model="numpy")
def wall_slopes(y, par, coef, idx, fac):
    """The wall friction's slopes ``−∂F/∂u̇`` and ``−∂T/∂φ̇`` per node into ``fac``'s
    ``SLOPE_*`` columns (zero without friction): the diagonal of its Jacobian. Its
    cross terms ``∂F/∂φ̇ = ∂T/∂u̇`` (nonzero only while a node slides both ways) are left
    out of the implicit methods' matrix, which then is a W-method's approximation."""
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    vd, phid = idx[AXIAL_RATE], idx[TWIST_RATE]
    if par[FRICTION] == 0.0 or vd < 0 or phid < 0:
        for i in range(nt):
            fac[i, SLOPE_AXIAL] = 0.0
            fac[i, SLOPE_TORSION] = 0.0
        return
    for i in range(nt):
        d_aa, _, _, d_tt = _friction_derivatives(
            y[vd + i] if i < na else 0.0,
            y[phid + i],
            coef[i, NORMAL],
            coef[i, RADIUS],
            par[MU_STATIC],
            par[MU_KINETIC],
            par[FRICTION_SPEED],
            par[STRIBECK_SPEED],
            par[PLATEAU_SPEED],
        )
        fac[i, SLOPE_AXIAL] = -d_aa if i < na else 0.0
        fac[i, SLOPE_TORSION] = -d_tt


@njit(cache=True, error_model="numpy")
def _wob(par, acc_last, rate_last, disp_last):
    """Dynamic WOB [N]: the static WOB minus the bit row's reaction (docs/model.md §5)."""
    return par[WOB_STATIC] - _row_reaction(par, acc_last, rate_last, disp_last)


@njit(cache=True, error_model="numpy")
def _row_reaction(par, acc_last, rate_last, disp_last):
    """The bit row's reaction [N] from the last axial node's acceleration, rate, displacement."""
    return par[ROW_MASS] * acc_last + par[ROW_DAMPING] * rate_last + par[ROW_STIFFNESS] * disp_last


@njit(cache=True, error_model="numpy")
def wob_at(t, y, par, coef, idx):
    """Dynamic WOB [N] of state ``y``: the axial forward sweep alone gives the bit row
    (0 in flight)."""
    return _wob_with_force(top_force_at(t, y, par, idx), y, par, coef, idx)


@njit(cache=True, error_model="numpy")
def _wob_with_force(top_force, y, par, coef, idx):
    """:func:`wob_at` with the top drive's axial force given (0 in flight)."""
    if flying(y, idx):
        return 0.0
    return par[WOB_STATIC] - bit_row_reaction(top_force, y, par, coef, idx)


@njit(cache=True, error_model="numpy")
def bit_row_reaction(top_force, y, par, coef, idx):
    """The bit row's reaction [N] that the dynamic WOB takes off the static WOB (locked
    bit): the axial forward sweep, linear in the top force and the axial state."""
    na = idx[N_AXIAL]
    v, vd = idx[AXIAL], idx[AXIAL_RATE]
    if v < 0 or vd < 0 or na < 1:  # never: see _NON_NEGATIVE
        return 0.0
    fa = top_force - (
        coef[0, _AK] * y[v]
        + coef[0, _AD] * y[vd]
        + coef[0, _AKO] * y[v + 1]
        + coef[0, _ADO] * y[vd + 1]
    )
    walls = par[FRICTION] != 0.0
    phid = idx[TWIST_RATE]
    if walls:
        fa += _wall(y[vd], y[phid], 0, par, coef)[0]
    xa = fa * coef[0, _AIP]
    for i in range(1, na):
        fa = -(
            coef[i, _AK] * y[v + i]
            + coef[i, _AD] * y[vd + i]
            + coef[i - 1, _AKO] * y[v + i - 1]
            + coef[i - 1, _ADO] * y[vd + i - 1]
            + coef[i, _AKO] * y[v + i + 1]
            + coef[i, _ADO] * y[vd + i + 1]
        )
        if walls:
            fa += _wall(y[vd + i], y[phid + i], i, par, coef)[0]
        xa = (fa - coef[i - 1, _AMO] * xa) * coef[i, _AIP]
    return _row_reaction(par, xa, y[vd + na - 1], y[v + na - 1])


@njit(cache=True, error_model="numpy")
def reaction_gains(par, coef, idx, components, gains, n):
    """The reaction's gain on each of ``components`` (the axial block and its rates) of
    a state of size ``n`` into ``gains``; returns its gain on the top force. The
    reaction is linear: ``bit_row_reaction(F, y) = F · (returned) + Σ_q gains[q] ·
    y[components[q]]``."""
    unit = np.zeros(n)
    for q in range(components.size):
        j = components[q]
        unit[j] = 1.0
        gains[q] = bit_row_reaction(0.0, unit, par, coef, idx)
        unit[j] = 0.0
    return bit_row_reaction(1.0, unit, par, coef, idx)


@njit(cache=True, error_model="numpy")
def top_force_at(t, y, par, idx):
    """The top drive's axial force [N] (excitation and velocity feedback) at state ``y``."""
    return _axial_force(t, y[idx[AXIAL_RATE]], par[AMPLITUDE], par[FREQUENCY], par[KD])


@njit(cache=True, error_model="numpy")
def sample(t, y, par, coef, idx, out, column):
    """The reported histories (``TIMESERIES_NAMES``, user units) of state ``y`` into
    ``out[:, column]``; reads only the components of ``layout.sampled_components``."""
    top_force = top_force_at(t, y, par, idx)
    wob = _wob_with_force(top_force, y, par, coef, idx)
    write_sample(t, y, top_force, wob, par, idx, out, column)
    if par[FRICTION] != 0.0:
        out[OUT_FRICTION, column] = wall_torque(y, par, coef, idx) * OUT_SCALES[OUT_FRICTION]


@njit(cache=True, error_model="numpy")
def linear_sample_components(idx):
    """``(read, axial)``: the components :func:`write_sample` and the top force read (both
    ends of the twist and its rate, the penetration, the top's axial rate), and the
    axial block with its rates, on which the locked bit's WOB depends linearly. Together
    they are ``layout.sampled_components`` of a locked bit."""
    nt, na = idx[N_TORSION], idx[N_AXIAL]
    phi, phid = idx[TWIST], idx[TWIST_RATE]
    read = np.array([phi, phi + nt - 1, phid, phid + nt - 1, idx[PENETRATION], idx[AXIAL_RATE]])
    axial = np.empty(2 * na, dtype=np.int64)
    for i in range(na):
        axial[i] = idx[AXIAL] + i
        axial[na + i] = idx[AXIAL_RATE] + i
    return read, axial


@njit(cache=True, error_model="numpy")
def write_sample(t, y, top_force, wob, par, idx, out, column):
    """:func:`sample` with the top force and the WOB given: reads, of ``y``, both ends of
    the twist and its rate, the penetration and (under contact) the bit's axial dof."""
    nt = idx[N_TORSION]
    phi, phid = idx[TWIST], idx[TWIST_RATE]
    if phi < 0 or phid < 0:  # never: see _NON_NEGATIVE
        return
    w = y[phid + nt - 1]
    out[OUT_T, column] = t
    out[OUT_TOP_RPM, column] = y[phid] * OUT_SCALES[OUT_TOP_RPM]
    out[OUT_BIT_RPM, column] = w * OUT_SCALES[OUT_BIT_RPM]
    out[OUT_TOP_ANGLE, column] = y[phi]
    out[OUT_BIT_ANGLE, column] = y[phi + nt - 1]
    out[OUT_TOP_TORQUE, column] = (
        _pi_torque(t, y[phi], y[phid], par[TARGET], par[KP], par[KI]) * OUT_SCALES[OUT_TOP_TORQUE]
    )
    out[OUT_TOB, column] = (
        _torque(w, wob, par[EPS], par[A1], par[A2], par[A3], par[A4], par[A5]) * OUT_SCALES[OUT_TOB]
    )
    out[OUT_WOB, column] = wob * OUT_SCALES[OUT_WOB]
    out[OUT_HOOK, column] = (par[HOOK_STATIC] - top_force) * OUT_SCALES[OUT_HOOK]
    out[OUT_ROP, column] = (
        _rop(w, wob, par[EPS], par[A1], par[A2], par[A3], par[REGULARIZED] != 0.0)
        * OUT_SCALES[OUT_ROP]
    )
    out[OUT_PENETRATION, column] = y[idx[PENETRATION]]
    out[OUT_BIT_LIFT, column] = 0.0
    out[OUT_FRICTION, column] = 0.0  # sample() fills it in (wall friction needs coef)
    if flying(y, idx):  # no rock force: no torque, no cutting
        out[OUT_TOB, column] = 0.0
        out[OUT_ROP, column] = 0.0
        out[OUT_BIT_LIFT, column] = max(-y[idx[BIT_AXIAL]], 0.0) * OUT_SCALES[OUT_BIT_LIFT]


@njit(cache=True, error_model="numpy")
def bit_sensitivities(y, wob, par, idx):
    """``(∂T/∂w, ∂T/∂WOB, ∂ROP/∂w, ∂ROP/∂WOB)`` at the bit for state ``y`` and its WOB."""
    w = y[idx[TWIST_RATE] + idx[N_TORSION] - 1]
    t_w, t_f = _torque_derivatives(w, wob, par[EPS], par[A1], par[A2], par[A3], par[A4], par[A5])
    r_w, r_f = _rop_derivatives(
        w, wob, par[EPS], par[A1], par[A2], par[A3], par[REGULARIZED] != 0.0
    )
    return t_w, t_f, r_w, r_f


@njit(cache=True, error_model="numpy")
def _shifted_block(coef, base, s, d0, dn, k0, fac, col, n, slope_col, walls):
    """Thomas factors of one block's ``M + s D' + s² K'`` into ``fac[:, col + …]``; with
    ``walls``, ``fac[:, slope_col]`` holds the wall friction's slopes, part of ``D'``
    (:func:`wall_slopes`)."""
    s2 = s * s
    m, mo = base + MASS_DIAG, base + MASS_OFF
    k, ko = base + STIFF_DIAG, base + STIFF_OFF
    d, do = base + DAMP_DIAG, base + DAMP_OFF
    off_col, inv_col, back_col = col + SHIFTED_OFF, col + SHIFTED_INV_PIVOT, col + SHIFTED_BACK
    back = 0.0
    off = 0.0
    for i in range(n):
        pivot = coef[i, m] + s * coef[i, d] + s2 * coef[i, k] - off * back
        if walls:
            pivot += s * fac[i, slope_col]
        if i == 0:
            pivot += s * d0 + s2 * k0
        if i == n - 1:
            pivot += s * dn
        inv_pivot = 1.0 / pivot
        off = coef[i, mo] + s * coef[i, do] + s2 * coef[i, ko]
        back = off * inv_pivot
        fac[i, off_col] = off
        fac[i, inv_col] = inv_pivot
        fac[i, back_col] = back


@njit(cache=True, error_model="numpy")
def shifted_factor(s, t_w, par, coef, idx, fac):
    """Thomas factors of ``M + s D' + s² K'`` for both blocks into ``fac`` (node-major).

    ``D'`` and ``K'`` add the linearized controller gains at node 0 (``kd`` axially,
    ``kp`` and ``ki`` in torsion) and the bit's friction slope ``t_w`` at the last
    torsional node to the blocks' damping and stiffness, and the wall friction's slopes
    of :func:`wall_slopes` (in ``fac``) when it acts.
    """
    walls = par[FRICTION] != 0.0
    _shifted_block(
        coef,
        AXIAL_BLOCK,
        s,
        par[KD],
        0.0,
        0.0,
        fac,
        SHIFTED_AXIAL,
        idx[N_AXIAL],
        SLOPE_AXIAL,
        walls,
    )
    _shifted_block(
        coef,
        TORSION_BLOCK,
        s,
        par[KP],
        t_w,
        par[KI],
        fac,
        SHIFTED_TORSION,
        idx[N_TORSION],
        SLOPE_TORSION,
        walls,
    )


@njit(cache=True, error_model="numpy")
def shifted_factor_flight(s, par, coef, idx, fac):
    """Thomas factors of ``M + s D' + s² K'`` in flight: the flight block and the torsion
    block without the bit's friction slope."""
    walls = par[FRICTION] != 0.0
    _shifted_block(
        coef,
        FLIGHT_BLOCK,
        s,
        par[KD],
        0.0,
        0.0,
        fac,
        SHIFTED_AXIAL,
        idx[N_AXIAL] + 1,
        SLOPE_AXIAL,
        walls,
    )
    _shifted_block(
        coef,
        TORSION_BLOCK,
        s,
        par[KP],
        0.0,
        par[KI],
        fac,
        SHIFTED_TORSION,
        idx[N_TORSION],
        SLOPE_TORSION,
        walls,
    )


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
def solve_shifted(b, x, s, sens, par, coef, idx, fac):
    """Solve ``(I − s J) x = b`` with the exact Jacobian J of the step's start, in O(N).

    Per block, with positions q and rates w: ``(M + s D' + s² K') x_w = M b_w − s K' b_q``
    and ``x_q = b_q + s x_w``. The bit's WOB couples the blocks one way: the axial
    forward sweep gives ``∂WOB · x`` (its last row is final), which enters the last
    torsional row before the torsional sweep ends. The sweeps are interleaved as in
    :func:`rhs`. ``sens`` holds the bit sensitivities, ``fac`` the factors of
    :func:`shifted_factor`.
    """
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    v, phi, vd, phid = idx[AXIAL], idx[TWIST], idx[AXIAL_RATE], idx[TWIST_RATE]
    if v < 0 or phi < 0 or vd < 0 or phid < 0 or na < 1:  # never: see _NON_NEGATIVE
        return
    t_f, r_w, r_f = sens[1], sens[2], sens[3]
    ra = (
        coef[0, _AM] * b[vd]
        + coef[0, _AMO] * b[vd + 1]
        - s * (coef[0, _AK] * b[v] + coef[0, _AKO] * b[v + 1])
    )
    rt = (
        coef[0, _TM] * b[phid]
        + coef[0, _TMO] * b[phid + 1]
        - s * (coef[0, _TK] * b[phi] + coef[0, _TKO] * b[phi + 1] + par[KI] * b[phi])
    )
    xa = ra * fac[0, _SAI]
    xt = rt * fac[0, _STI]
    x[vd] = xa
    x[phid] = xt
    for i in range(1, na):
        ra = (
            coef[i, _AM] * b[vd + i]
            + coef[i - 1, _AMO] * b[vd + i - 1]
            + coef[i, _AMO] * b[vd + i + 1]
            - s
            * (
                coef[i, _AK] * b[v + i]
                + coef[i - 1, _AKO] * b[v + i - 1]
                + coef[i, _AKO] * b[v + i + 1]
            )
        )
        rt = (
            coef[i, _TM] * b[phid + i]
            + coef[i - 1, _TMO] * b[phid + i - 1]
            + coef[i, _TMO] * b[phid + i + 1]
            - s
            * (
                coef[i, _TK] * b[phi + i]
                + coef[i - 1, _TKO] * b[phi + i - 1]
                + coef[i, _TKO] * b[phi + i + 1]
            )
        )
        xa = (ra - fac[i - 1, _SAO] * xa) * fac[i, _SAI]
        xt = (rt - fac[i - 1, _STO] * xt) * fac[i, _STI]
        x[vd + i] = xa
        x[phid + i] = xt
    last = na - 1
    # ∂WOB · x: the axial acceleration part is (x_w − b_w) / s by the axial rows.
    d_wob = -(
        par[ROW_MASS] * (xa - b[vd + last]) / s
        + par[ROW_DAMPING] * xa
        + par[ROW_STIFFNESS] * (b[v + last] + s * xa)
    )
    i = nt - 1
    rt = (
        coef[i, _TM] * b[phid + i]
        + coef[i - 1, _TMO] * b[phid + i - 1]
        - s * (coef[i, _TK] * b[phi + i] + coef[i - 1, _TKO] * b[phi + i - 1] + t_f * d_wob)
    )
    xt = (rt - fac[i - 1, _STO] * xt) * fac[i, _STI]
    x[phid + i] = xt
    for j in range(na - 1):
        it = nt - 2 - j
        ia = na - 2 - j
        xt = x[phid + it] - fac[it, _STB] * xt
        xa = x[vd + ia] - fac[ia, _SAB] * xa
        x[phid + it] = xt
        x[vd + ia] = xa
    x[phid] -= fac[0, _STB] * xt
    for i in range(na):
        x[v + i] = b[v + i] + s * x[vd + i]
    for i in range(nt):
        x[phi + i] = b[phi + i] + s * x[phid + i]
    p = idx[PENETRATION]
    x[p] = b[p] + s * (r_w * x[phid + nt - 1] + r_f * d_wob)
    bit = idx[BIT_AXIAL]
    if bit >= 0:  # on bottom the bit's rows of J are zero
        for i in range(bit, bit + 3):
            x[i] = b[i]


@njit(cache=True, error_model="numpy")
def time_derivative(t, sens, par, coef, idx, out):
    """``∂f/∂t`` at fixed state: the excitation, the PI ramp and their effect through the WOB."""
    na, nt = idx[N_AXIAL], idx[N_TORSION]
    vd, phid = idx[AXIAL_RATE], idx[TWIST_RATE]
    if vd < 0 or phid < 0 or na < 1:  # never: see _NON_NEGATIVE
        return
    out[:] = 0.0
    # Axial: M⁻¹ e0 dF/dt by the mass's Thomas factors.
    xa = -par[AMPLITUDE] * par[FREQUENCY] * np.cos(par[FREQUENCY] * t) * coef[0, _AIP]
    out[vd] = xa
    for i in range(1, na):
        xa = -coef[i - 1, _AMO] * xa * coef[i, _AIP]
        out[vd + i] = xa
    for j in range(na - 1):
        i = na - 2 - j
        xa = out[vd + i] - coef[i, _ABK] * xa
        out[vd + i] = xa
    wob_t = -par[ROW_MASS] * out[vd + na - 1]
    xt = par[KI] * par[TARGET] * coef[0, _TIP]
    out[phid] = xt
    for i in range(1, nt - 1):
        xt = -coef[i - 1, _TMO] * xt * coef[i, _TIP]
        out[phid + i] = xt
    i = nt - 1
    xt = (-sens[1] * wob_t - coef[i - 1, _TMO] * xt) * coef[i, _TIP]
    out[phid + i] = xt
    for j in range(nt - 1):
        i = nt - 2 - j
        xt = out[phid + i] - coef[i, _TBK] * xt
        out[phid + i] = xt
    out[idx[PENETRATION]] = sens[3] * wob_t
