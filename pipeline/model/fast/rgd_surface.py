"""The rock surface of the compiled RGD path, carried by bit angle (docs/model.md §13).

A knot buffer ``knots`` (``layout.N_KNOT_COLUMNS`` columns, the rows of
:meth:`pipeline.model.rgd.RockSurface.knots`): a knot at every accepted step whose end
passes the largest bit angle so far (:func:`record_knot`), quintic Hermite polynomials
in time between knots (:func:`pipeline.model.rgd.hermite5`), the position at an angle
found by bracketed Newton on that step, and, where a blade did not cut, the surface of
the pass before (:func:`surface_height`, the reference's :meth:`RockSurface.height`
without recursion).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.model.fast.layout import (
    BIT_AXIAL,
    BLADES,
    KNOT_ANGLE,
    KNOT_CUT,
    KNOT_POSITION,
    N_TORSION,
    SURFACE_SLOPE0,
    TWIST,
    TWIST_RATE,
)
from pipeline.model.rgd import RockSurface, hermite5

_hermite5 = njit(cache=True, error_model="numpy")(hermite5)

#: Earlier blade passes searched for the surface where a blade did not cut (the reference's).
MAX_PASSES = RockSurface.MAX_PASSES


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
