"""The well path: survey stations joined by the minimum-curvature method (docs/model.md).

A survey is a list of stations ``(measured depth [m], inclination [deg], azimuth
[deg])``, top to bottom. Between two stations the minimum-curvature method takes
the hole's axis as the circular arc through both that is tangent to both
directions: the unit tangent turns at a constant rate ``β / ΔMD`` (``β`` the
dogleg angle) in the plane of the two station tangents. Below the last station
the path holds the last direction. Pure functions of arrays; angles in radians
inside, degrees only in the station tables.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Dogleg angles below this are straight hole (the arc formula's 0/0 avoided) [rad].
STRAIGHT_RAD = 1e-12


@dataclass(frozen=True)
class PathPoints:
    """Direction of the hole and its rates of change at given measured depths."""

    inclination_rad: np.ndarray  #: θ, from the vertical [rad]
    azimuth_rad: np.ndarray  #: α, clockwise from north (0 where the hole is vertical) [rad]
    inclination_rate_rad_m: np.ndarray  #: dθ/ds along the measured depth [rad/m]
    azimuth_rate_rad_m: np.ndarray  #: dα/ds [rad/m]; ``α' sin θ`` is finite where sin θ → 0


def tangent(inclination_rad: np.ndarray, azimuth_rad: np.ndarray) -> np.ndarray:
    """Unit tangents ``(north, east, down)`` of the hole, shape (..., 3)."""
    s = np.sin(inclination_rad)
    return np.stack(
        [s * np.cos(azimuth_rad), s * np.sin(azimuth_rad), np.cos(inclination_rad)], axis=-1
    )


def dogleg_rad(inc1: np.ndarray, azi1: np.ndarray, inc2: np.ndarray, azi2: np.ndarray):
    """Dogleg angle β between two directions [rad]:
    ``cos β = cos(I₂ − I₁) − sin I₁ sin I₂ (1 − cos(A₂ − A₁))``."""
    c = np.cos(inc2 - inc1) - np.sin(inc1) * np.sin(inc2) * (1.0 - np.cos(azi2 - azi1))
    return np.arccos(np.clip(c, -1.0, 1.0))


def minimum_curvature(md_m, inclination_deg, azimuth_deg) -> np.ndarray:
    """Positions ``(north, east, TVD)`` [m] of the stations, shape (n, 3), the first at 0.

    Each interval adds ``ΔMD/2 · (t₁ + t₂) · RF`` with the ratio factor
    ``RF = (2/β) tan(β/2)`` (1 for a straight interval).
    """
    md = np.asarray(md_m, dtype=float)
    inc, azi = np.radians(inclination_deg), np.radians(azimuth_deg)
    t = tangent(inc, azi)
    beta = dogleg_rad(inc[:-1], azi[:-1], inc[1:], azi[1:])
    safe = np.where(beta > STRAIGHT_RAD, beta, 1.0)
    rf = np.where(beta > STRAIGHT_RAD, 2.0 / safe * np.tan(safe / 2.0), 1.0)
    steps = 0.5 * np.diff(md)[:, None] * (t[:-1] + t[1:]) * rf[:, None]
    return np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])


def build_and_hold(
    kickoff_m: float, build_rate_deg_30m: float, hold_deg: float, azimuth_deg: float = 0.0
) -> np.ndarray:
    """Stations ``(MD, inclination, azimuth)`` of a vertical hole that kicks off at
    ``kickoff_m``, builds at ``build_rate_deg_30m`` to ``hold_deg`` and holds it."""
    if hold_deg <= 0.0:
        return np.array([[0.0, 0.0, azimuth_deg]])
    end_of_build = kickoff_m + hold_deg / build_rate_deg_30m * 30.0
    return np.array(
        [
            [0.0, 0.0, azimuth_deg],
            [kickoff_m, 0.0, azimuth_deg],
            [end_of_build, hold_deg, azimuth_deg],
        ]
    )


def path_at(stations: np.ndarray, md_m: np.ndarray) -> PathPoints:
    """Inclination, azimuth and their rates at measured depths ``md_m`` on the survey
    ``stations`` (rows ``MD [m], inclination [deg], azimuth [deg]``), by minimum curvature.

    On an arc of dogleg ``β`` over ``ΔMD`` the tangent is the spherical interpolation
    ``t(f) = (sin((1 − f)β) t₁ + sin(fβ) t₂) / sin β`` at ``f = (s − s₁)/ΔMD``; its rate
    gives ``θ'`` and ``α'``. At a station the interval below it is used (the rates jump
    there). Above the first station the first direction holds; below the last, the last.
    """
    st = np.atleast_2d(np.asarray(stations, dtype=float))
    s = np.asarray(md_m, dtype=float)
    inc, azi = np.radians(st[:, 1]), np.radians(st[:, 2])
    tangents = tangent(inc, azi)
    k = np.clip(np.searchsorted(st[:, 0], s, side="right") - 1, 0, len(st) - 1)
    last = k >= len(st) - 1
    k2 = np.minimum(k + 1, len(st) - 1)
    t1, t2 = tangents[k], tangents[k2]
    length = np.where(last, 1.0, st[k2, 0] - st[k, 0])
    f = np.where(last, 0.0, np.clip((s - st[k, 0]) / np.where(length > 0, length, 1.0), 0, 1))
    beta = np.where(last, 0.0, dogleg_rad(inc[k], azi[k], inc[k2], azi[k2]))
    arc = beta > STRAIGHT_RAD
    sb = np.where(arc, np.sin(beta), 1.0)
    c1 = np.where(arc, np.sin((1.0 - f) * beta) / sb, 1.0 - f)
    c2 = np.where(arc, np.sin(f * beta) / sb, f)
    d1 = np.where(arc, -np.cos((1.0 - f) * beta) * beta / sb, 0.0) / length
    d2 = np.where(arc, np.cos(f * beta) * beta / sb, 0.0) / length
    t = c1[:, None] * t1 + c2[:, None] * t2
    t /= np.linalg.norm(t, axis=1)[:, None]
    dt = d1[:, None] * t1 + d2[:, None] * t2
    horizontal = np.hypot(t[:, 0], t[:, 1])
    theta = np.arctan2(horizontal, t[:, 2])
    vertical = horizontal < 1e-12
    safe_h = np.where(vertical, 1.0, horizontal)
    d_horizontal = np.where(
        vertical, np.hypot(dt[:, 0], dt[:, 1]), (t[:, 0] * dt[:, 0] + t[:, 1] * dt[:, 1]) / safe_h
    )
    theta_rate = t[:, 2] * d_horizontal - horizontal * dt[:, 2]  # |t| = 1
    alpha = np.where(vertical, azi[k], np.arctan2(t[:, 1], t[:, 0]))
    alpha_rate = np.where(vertical, 0.0, (t[:, 0] * dt[:, 1] - t[:, 1] * dt[:, 0]) / safe_h**2)
    return PathPoints(theta, np.mod(alpha, 2.0 * np.pi), theta_rate, alpha_rate)


def normal_force_per_length(
    weight_n_m, tension_n, inclination_rad, inclination_rate_rad_m, azimuth_rate_rad_m
):
    """Soft-string (Johancsik) wall contact force per metre [N/m], ≥ 0.

    ``w_n = sqrt((w sin θ − T θ')² + (T α' sin θ)²)`` with the buoyed weight ``w`` [N/m],
    the effective tension ``T`` [N] (positive in tension) and the rates along the measured
    depth, downward. In a build (θ' > 0) under tension the tension pulls the pipe toward
    the centre of curvature, the high side, against its weight's low-side push: the two
    subtract. Johancsik et al. (1984) write the same force with the tension of the element's
    lower end and the angle changes over the element, ``ΔF_n = sqrt((F_t Δα sin θ̄)² +
    (F_t Δθ + W sin θ̄)²)``, counting θ along the path upward (drilled depth decreasing):
    their ``Δθ`` is ``−θ' Δs`` here, hence the minus sign.
    """
    lateral = weight_n_m * np.sin(inclination_rad) - tension_n * inclination_rate_rad_m
    turn = tension_n * azimuth_rate_rad_m * np.sin(inclination_rad)
    return np.sqrt(lateral * lateral + turn * turn)
