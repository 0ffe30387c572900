"""Linear growth rates over two parameters: stability maps without simulating (docs/model.md §11).

The torsional system depends on WOB, target speed, ε and the bit-rock
coefficients only through the bit torque's slope ``c``, so over those axes one
growth-rate curve ``g(c)`` (sampled densely, then interpolated) gives the whole
map. Gains change only the top node's entries, so a map over ``k_p`` / ``k_i``
patches one assembled system. Any other axis re-assembles the system per point.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from pipeline.model.parameters import RPM_TO_RAD_S, ModelParams
from pipeline.model.spectrum import (
    CONTROLLER_MODE,
    TorsionalSystem,
    named_spectrum,
    spectra,
    spectrum,
)
from pipeline.model.stability import bit_slope, torsional_system

#: Axes that enter only through the bit torque's slope c.
SLOPE_AXES = (
    "rock.wob_kn", "top_drive.target_rpm", "rock.eps_rad_s", "rock.a1_m_s", "rock.a2_m_n_s",
    "rock.a3_m_rad", "rock.a4_n_rad", "rock.a5_n_m",
)  # fmt: skip
#: Axes that enter only through the top node's gains (with the ``pi`` controller).
GAIN_AXES = ("top_drive.kp", "top_drive.ki")
#: Most points of the ``g(c)`` curve behind maps over slope axes, and the even grid it
#: starts from before halving the intervals where interpolation is off.
SLOPE_SAMPLES = 4097
SLOPE_START = 65
#: Largest error of interpolating ``g(c)`` linearly, relative to the largest ``|g|``.
CURVE_TOLERANCE = 1e-5


def growth_rate(system: TorsionalSystem, slope: float, mode: str | None = CONTROLLER_MODE) -> float:
    """Growth rate [1/s] of ``mode`` (None: the leading one) at bit slope ``slope``."""
    return spectrum(system, slope).growth_rate(mode)


def _slopes(params: ModelParams) -> float:
    c, _ = bit_slope(params, params.top_drive.target_rad_s)
    return float(c)


def growth_map(
    params: ModelParams,
    x_name: str,
    x_values: Sequence[float] | np.ndarray,
    y_name: str,
    y_values: Sequence[float] | np.ndarray,
    mode: str | None = CONTROLLER_MODE,
) -> np.ndarray:
    """Growth rate [1/s] of ``mode`` at every ``(y, x)``: an array of shape (len(y), len(x)).

    ``params`` holds every other parameter. Values are in the parameters' own
    units (kN, RPM, …), as in a study.
    """
    xs = np.asarray(x_values, dtype=float)
    ys = np.asarray(y_values, dtype=float)
    if params.bit.law == "rgd":  # the delayed analysis, point by point
        from pipeline.model.stability_rgd import growth_map_rgd

        return growth_map_rgd(params, x_name, xs, y_name, ys)
    names = {x_name, y_name}
    if names <= set(SLOPE_AXES) and not _friction_varies(params, x_name, xs, y_name, ys):
        return _slope_map(params, x_name, xs, y_name, ys, mode)
    if names <= set(GAIN_AXES) and params.top_drive.controller == "pi":
        return _gain_map(params, x_name, xs, y_name, ys, mode)
    out = np.empty((ys.size, xs.size))
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            point = params.with_overrides({x_name: x, y_name: y})
            out[i, j] = growth_rate(torsional_system(point), _slopes(point), mode)
    return out


def _friction_varies(
    params: ModelParams, x_name: str, xs: np.ndarray, y_name: str, ys: np.ndarray
) -> bool:
    """True when the wall friction's slope changes over the map's target speeds: then the
    target speed enters the system itself, not only through the bit slope. On the
    friction's kinetic plateau (the usual case) it is zero at every speed."""
    speed = "top_drive.target_rpm"
    if not params.well.friction or speed not in (x_name, y_name):
        return False
    from pipeline.model.assembly import assemble
    from pipeline.model.spectrum import friction_linearization

    assembly = assemble(params)
    values = xs if x_name == speed else ys
    slopes = [friction_linearization(params, assembly, float(v) * RPM_TO_RAD_S)[0]
              for v in np.unique(values)]  # fmt: skip
    scale = torsional_system(params).slope_scale
    return bool(np.max(np.abs(np.ptp(np.array(slopes), axis=0))) > 1e-9 * scale)


def _slope_map(
    params: ModelParams, x_name: str, xs: np.ndarray, y_name: str, ys: np.ndarray,
    mode: str | None,
) -> np.ndarray:  # fmt: skip
    system = torsional_system(params)
    grid_x, grid_y = np.meshgrid(xs, ys)
    slopes = np.empty_like(grid_x)
    for i in range(ys.size):  # one parameter set per row; the slope law is vectorized in x
        row = params.with_overrides({y_name: float(ys[i]), x_name: float(xs[0])})
        if x_name in ("rock.wob_kn", "top_drive.target_rpm"):
            speed = row.top_drive.target_rad_s
            wob = row.rock.wob_n
            if x_name == "rock.wob_kn":
                slopes[i], _ = bit_slope(row, speed, xs * 1e3)
            else:
                slopes[i], _ = bit_slope(row, xs * RPM_TO_RAD_S, wob)
        else:
            slopes[i] = [_slopes(row.with_overrides({x_name: float(x)})) for x in xs]
    low, high = float(np.min(slopes)), float(np.max(slopes))
    if high - low < 1e-12 * max(1.0, abs(high)):
        return np.full(slopes.shape, growth_rate(system, low, mode))
    curve_c, curve_g = growth_curve(system, low, high, mode)
    return np.interp(slopes, curve_c, curve_g)


def growth_curve(
    system: TorsionalSystem, low: float, high: float, mode: str | None = CONTROLLER_MODE
) -> tuple[np.ndarray, np.ndarray]:
    """``(c, g(c))`` sampled over ``[low, high]`` densely enough that linear interpolation
    between the samples is within :data:`CURVE_TOLERANCE` of ``g`` (relative to its largest
    magnitude) at every interval's midpoint: intervals are halved where it is not.

    The curve is smooth but for kinks where the leading mode changes; a uniform grid fine
    enough for the kinks wastes eigenproblems on the smooth stretches (2 001 of them, 16 s
    at 100 elements), the halving spends them at the kinks.
    """

    def rates(c: np.ndarray) -> np.ndarray:
        return np.array([found.growth_rate(mode) for found in spectra(system, c)])

    c = np.linspace(low, high, SLOPE_START)
    g = rates(c)
    scale = max(float(np.max(np.abs(g[np.isfinite(g)]), initial=0.0)), 1e-12)
    wide = np.ones(c.size - 1, dtype=bool)  # intervals still to check
    while np.any(wide) and c.size < SLOPE_SAMPLES:
        left = np.flatnonzero(wide)
        mid = 0.5 * (c[left] + c[left + 1])
        g_mid = rates(mid)
        off = np.abs(g_mid - 0.5 * (g[left] + g[left + 1])) > CURVE_TOLERANCE * scale
        off &= (c[left + 1] - c[left]) > (high - low) * 2.0**-20
        c = np.insert(c, left + 1, mid)
        g = np.insert(g, left + 1, g_mid)
        # Both halves of an interval whose midpoint was off are checked next round.
        wide = np.zeros(c.size - 1, dtype=bool)
        where = left + np.arange(left.size)  # the left half's index after the insertion
        wide[where[off]] = True
        wide[where[off] + 1] = True
    return c, g


def _gain_map(
    params: ModelParams, x_name: str, xs: np.ndarray, y_name: str, ys: np.ndarray,
    mode: str | None,
) -> np.ndarray:  # fmt: skip
    bare = torsional_system(params, (0.0, 0.0))
    slope = _slopes(params)
    n = bare.size
    base = bare.first_order(slope)
    top_column = np.linalg.solve(bare.mass, np.eye(n)[:, 0])  # M⁻¹ e_top
    points: list[TorsionalSystem] = []
    stack = np.empty((ys.size * xs.size, 2 * n, 2 * n))
    for y in ys:
        for x in xs:
            gains = {"top_drive.kp": params.top_drive.kp, "top_drive.ki": params.top_drive.ki,
                     x_name: float(x), y_name: float(y)}  # fmt: skip
            kp, ki = gains["top_drive.kp"], gains["top_drive.ki"]
            a = stack[len(points)]
            a[:] = base
            a[n:, n] -= kp * top_column
            a[n:, 0] -= ki * top_column
            points.append(dataclasses.replace(bare, kp=kp, ki=ki))
    values, vectors = np.linalg.eig(stack)  # every point's eigenproblem in one call
    rates = [
        named_spectrum(named, v, w).growth_rate(mode)
        for named, v, w in zip(points, values, vectors, strict=True)
    ]
    return np.array(rates).reshape(ys.size, xs.size)
