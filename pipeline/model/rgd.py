"""The RGD bit–rock law (Richard, Germay & Detournay) and the rock surface it cuts (model.md §13).

With ``n`` blades, bit radius ``a``, intrinsic specific energy ``ε``, cutter
inclination ``ζ``, contact stress ``σ``, wear-flat length ``l``, friction ``μ`` and
geometry ``γ``, the depth of cut per revolution is ``d = n (u_b − S(φ_b − 2π/n))``:
the bit's axial position ``u_b`` (down positive) against the rock surface ``S`` that
the previous blade left, carried as a function of the bit angle (:class:`RockSurface`).
For ``d > 0``:

- cutting ``W_c = a ζ ε d``, ``T_c = ½ a² ε d``;
- wear-flat contact ``W_f ∈ [0, a l σ]``, full while the bit moves down, zero while
  it moves up, set-valued at rest; ``T_f = ½ μ γ a W_f``, opposing the rotation and
  set-valued while the bit does not turn.

``d ≤ 0``: the bit is off bottom, no rock force. The two set-valued terms are
regularized with speed scales ``v_s`` (axial) and ``ω_s`` (angular) by the odd C¹
saturation :func:`saturation`, which equals ``sign(x)`` exactly for ``|x| ≥ 1``: beyond
the scales (every steady drilling state) the law is the unregularized one.

The force laws are plain arithmetic on floats, like :mod:`pipeline.model.bit_rock`,
so that a compiled kernel can wrap them with numba.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

TWO_PI = 2.0 * math.pi


def saturation(x):
    """Odd C¹ saturation: ``x (3 − x²)/2`` on ``|x| < 1``, ``sign(x)`` beyond [-].

    Written on the clipped argument, ``sat(x) = c (3 − c²)/2`` with ``c = clip(x, −1, 1)``
    (exactly ±1 beyond), the form the laws below repeat inline: numba compiles a law
    only when it calls no plain Python function.
    """
    c = min(max(x, -1.0), 1.0)
    return 0.5 * c * (3.0 - c * c)


def rgd_forces(d, u_rate, w, a, zeta, eps, sigma, wear, mu, gamma, v_s, w_s):
    """``(WOB [N], TOB [N m])`` of the regularized RGD law.

    Parameters
    ----------
    d : depth of cut per revolution [m]; ``d ≤ 0`` is off bottom.
    u_rate : the bit's axial velocity, down positive [m/s].
    w : the bit's angular velocity [rad/s].
    a, zeta, eps, sigma, wear, mu, gamma : ``a`` [m], ``ζ``, ``ε`` [Pa], ``σ`` [Pa],
        ``l`` [m], ``μ``, ``γ``.
    v_s, w_s : regularization speeds [m/s], [rad/s].

    The cutting torque acts only while the bit turns forward (``½ (1 + sat(w/ω_s))``),
    the friction torque opposes the rotation (``sat(w/ω_s)``), the wear-flat force
    follows ``½ (1 + sat(u̇_b/v_s))``: at rest each is the middle of its set.
    """
    if d <= 0.0:
        return 0.0, 0.0
    c_w = min(max(w / w_s, -1.0), 1.0)  # saturation(), inline (see there)
    c_u = min(max(u_rate / v_s, -1.0), 1.0)
    s_w = 0.5 * c_w * (3.0 - c_w * c_w)
    w_c = a * zeta * eps * d
    t_c = 0.5 * a * a * eps * d * 0.5 * (1.0 + s_w)
    w_f = a * wear * sigma * 0.5 * (1.0 + 0.5 * c_u * (3.0 - c_u * c_u))
    t_f = 0.5 * mu * gamma * a * w_f * s_w
    return w_c + w_f, t_c + t_f


def saturation_slope(x):
    """``d sat / dx``: ``3 (1 − c²)/2`` with ``c = clip(x, −1, 1)``: 0 beyond ±1 [-]."""
    c = min(max(x, -1.0), 1.0)
    return 1.5 * (1.0 - c * c)


def rgd_force_derivatives(d, u_rate, w, a, zeta, eps, sigma, wear, mu, gamma, v_s, w_s):
    """Partial derivatives of :func:`rgd_forces` (same arguments), for implicit integrators:
    ``(∂W/∂d, ∂W/∂u̇_b, ∂T/∂d, ∂T/∂u̇_b, ∂T/∂w)`` [N/m, N s/m, N, N s, N m s/rad].

    ``∂W/∂u̇_b = a l σ · ½ sat'/v_s`` and ``∂T/∂w`` are the regularization's steep slopes
    (the stiffness of the law); off bottom (``d ≤ 0``) all vanish.
    """
    if d <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    c_w = min(max(w / w_s, -1.0), 1.0)  # saturation() and its slope, inline (see there)
    c_u = min(max(u_rate / v_s, -1.0), 1.0)
    s_w = 0.5 * c_w * (3.0 - c_w * c_w)
    ds_w = 1.5 * (1.0 - c_w * c_w) / w_s
    w_f = a * wear * sigma * 0.5 * (1.0 + 0.5 * c_u * (3.0 - c_u * c_u))
    dw_f = a * wear * sigma * 0.75 * (1.0 - c_u * c_u) / v_s
    t_c_per_d = 0.5 * a * a * eps * 0.5 * (1.0 + s_w)
    d_tob_dw = 0.5 * a * a * eps * d * 0.5 * ds_w + 0.5 * mu * gamma * a * w_f * ds_w
    return a * zeta * eps, dw_f, t_c_per_d, 0.5 * mu * gamma * a * dw_f * s_w, d_tob_dw


def steady_depth_of_cut(wob_n, a, zeta, eps, sigma, wear):
    """Depth of cut per revolution [m] of steady drilling at a WOB [N]: ``(W − a l σ)/(a ζ ε)``
    (0 when the wear flats carry it all)."""
    return max(wob_n - a * wear * sigma, 0.0) / (a * zeta * eps)


def steady_wob(d, a, zeta, eps, sigma, wear):
    """WOB [N] of steady drilling at depth of cut per revolution ``d`` [m]."""
    return a * zeta * eps * d + a * wear * sigma


def steady_tob(d, a, eps, sigma, wear, mu, gamma):
    """TOB [N m] of steady drilling at depth of cut per revolution ``d`` [m]."""
    return 0.5 * a * a * eps * d + 0.5 * mu * gamma * a * a * wear * sigma


def hermite5(s, h, p0, v0, a0, p1, v1, a1):
    """Quintic Hermite interpolant at ``s ∈ [0, 1]`` of a step of length ``h`` and its
    time derivative: values, first and second derivatives at both ends."""
    s2 = s * s
    s3 = s2 * s
    h00 = 1.0 - 10.0 * s3 + 15.0 * s2 * s2 - 6.0 * s3 * s2
    h10 = s - 6.0 * s3 + 8.0 * s2 * s2 - 3.0 * s3 * s2
    h20 = 0.5 * s2 - 1.5 * s3 + 1.5 * s2 * s2 - 0.5 * s3 * s2
    h01 = 10.0 * s3 - 15.0 * s2 * s2 + 6.0 * s3 * s2
    h11 = -4.0 * s3 + 7.0 * s2 * s2 - 3.0 * s3 * s2
    h21 = 0.5 * s3 - s2 * s2 + 0.5 * s3 * s2
    d00 = -30.0 * s2 + 60.0 * s3 - 30.0 * s2 * s2
    d10 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s2 * s2
    d20 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s2 * s2
    d21 = 1.5 * s2 - 4.0 * s3 + 2.5 * s2 * s2
    d11 = -12.0 * s2 + 28.0 * s3 - 15.0 * s2 * s2
    value = p0 * h00 + h * v0 * h10 + h * h * a0 * h20 + p1 * h01 + h * v1 * h11 + h * h * a1 * h21
    rate = (p0 - p1) * d00 / h + v0 * d10 + h * a0 * d20 + v1 * d11 + h * a1 * d21
    return value, rate


class RockSurface:
    """The hole bottom under the blades as a function of the bit's unrolled angle.

    The bit's trajectory is recorded at the integrator's accepted steps whenever its
    angle passes its largest value so far (a blade cuts only new angle): each knot
    holds the time, the bit angle and axial position with their first and second
    time derivatives. Between knots both are quintic Hermite polynomials in time, as
    accurate as the integrators' own dense output (local error O(h⁶)), and the
    position at an angle follows by solving ``φ(t) = ψ`` on that step; in time the
    curve stays smooth through a stick, where it is vertical in angle.

    A knot records whether the blade was cutting there (``u_b`` below the surface one
    blade spacing behind): where it was not, the surface is the one left by the
    blade before (the surface only changes where a blade cuts). Before the first knot
    the surface is that of steady drilling at the initial depth of cut.
    """

    #: Earlier blade passes searched for the surface where a blade did not cut.
    MAX_PASSES = 64

    def __init__(self, blades: int, start: tuple[float, ...], depth0: float) -> None:
        """``start``: the first knot ``(t, φ, φ̇, φ̈, u, u̇, ü)`` at the run's start;
        ``depth0``: the depth of cut per revolution of the steady drilling before it [m]."""
        self.blades = blades
        self.spacing = TWO_PI / blades
        self._slope0 = depth0 / TWO_PI
        self._angle: list[float] = [float(start[1])]
        self._rows: list[tuple[float, ...]] = [(*map(float, start), 1.0)]

    @property
    def last_angle(self) -> float:
        """The largest bit angle recorded [rad]."""
        return self._angle[-1]

    def record(self, t, angle, rate, acceleration, position, velocity, axial_acceleration):
        """Add a knot when ``angle`` passes the largest angle so far; returns True if added."""
        if angle <= self._angle[-1]:
            return False
        cut = position > self.height(angle - self.spacing)
        self._angle.append(float(angle))
        row = (t, angle, rate, acceleration, position, velocity, axial_acceleration)
        self._rows.append((*map(float, row), float(cut)))
        return True

    def height(self, psi: float, passes: int = 0) -> float:
        """The surface [m, down positive] at unrolled angle ``psi`` [rad].

        Past the last knot (a delay shorter than a step) the last knot's position is held.
        """
        first = self._rows[0]
        if psi <= first[1]:
            return first[4] - (first[1] - psi) * self._slope0
        k = bisect.bisect_left(self._angle, psi)
        if k >= len(self._angle):
            return self._rows[-1][4]
        left, right = self._rows[k - 1], self._rows[k]
        position = self._segment(psi, left, right)
        cut_left, cut_right = left[7] > 0.0, right[7] > 0.0
        if (cut_left and cut_right) or passes >= self.MAX_PASSES:
            return position
        behind = self.height(psi - self.spacing, passes + 1)
        return max(position, behind) if (cut_left or cut_right) else behind

    @staticmethod
    def _segment(psi, left, right):
        """The position where the angle reaches ``psi`` between two knots."""
        t0, a0, ar0, aa0, u0, ur0, ua0 = left[:7]
        t1, a1, ar1, aa1, u1, ur1, ua1 = right[:7]
        h = t1 - t0
        lo, hi = 0.0, 1.0
        s = (psi - a0) / (a1 - a0)
        tol = 1e-12 * (a1 - a0)
        for _ in range(60):
            angle, rate = hermite5(s, h, a0, ar0, aa0, a1, ar1, aa1)
            g = angle - psi
            if abs(g) <= tol:
                break
            if g > 0.0:
                hi = s
            else:
                lo = s
            s_new = s - g / (rate * h) if rate > 0.0 else -1.0
            s = s_new if lo < s_new < hi else 0.5 * (lo + hi)
        return hermite5(s, h, u0, ur0, ua0, u1, ur1, ua1)[0]

    def depth_of_cut(self, angle: float, position: float) -> float:
        """Depth of cut per revolution [m]: ``n (u_b − S(φ_b − 2π/n))``."""
        return self.blades * (position - self.height(angle - self.spacing))

    def knots(self) -> np.ndarray:
        """The recorded knots, (k, 8): t, φ, φ̇, φ̈, u, u̇, ü, cut."""
        return np.array(self._rows, dtype=float).reshape(-1, 8)
