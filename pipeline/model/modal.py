"""Natural frequencies of the linear string: finite elements and the continuous bar (model.md §9).

The linear model has no friction and no control. Its axial block is the string
with the top drive free and the bit's axial dof locked; its torsional block is
free–free with the end inertias, the rigid rotation excluded.

The continuous bar with the same end bodies has the frequency equations
(``β = k L``, ``ω = β c / L``)

- axial, top mass ``M_top`` free, bit locked, ``μ = ρAL / M_top``, ``c = √(E/ρ)``:
  ``β sin β − μ cos β = 0``;
- torsion, free–free with ``r0 = J_top / (ρJL)``, ``r1 = J_bit / (ρJL)``,
  ``c_t = √(G/ρ)``: ``(r0 r1 β² − 1) sin β − (r0 + r1) β cos β = 0``, ``β > 0``.

Both left-hand sides are a positive amplitude times ``sin θ(β)`` of a phase that
grows strictly with ``β`` (see :func:`_axial_phase_slope`, :func:`_torsion_phase_slope`),
so the roots are simple, ordered, and the ``n``-th one is where ``θ`` passes ``nπ``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from pipeline.model.assembly import assemble, flexible_frequencies
from pipeline.model.parameters import ModelParams

#: Largest phase advance allowed across one cell of the root-bracketing grid [rad].
#: Consecutive roots are π apart in phase, so a cell holds at most one root.
MAX_PHASE_STEP_RAD = math.pi / 4


@dataclass(frozen=True)
class ModalFrequencies:
    """The lowest natural frequencies of each block [rad/s], ascending.

    ``axial_rad_s``: top drive free, bit locked. ``torsional_rad_s``: free–free,
    rigid rotation excluded. A coarse mesh may return fewer values than asked.
    """

    axial_rad_s: np.ndarray
    torsional_rad_s: np.ndarray


def fem_frequencies(params: ModelParams, count: int) -> ModalFrequencies:
    """Lowest ``count`` frequencies [rad/s] of the assembled (consistent or lumped) model."""
    a = assemble(params)
    return ModalFrequencies(
        axial_rad_s=flexible_frequencies(a.axial.mass, a.axial.stiffness, count, skip_rigid=False),
        torsional_rad_s=flexible_frequencies(
            a.torsion.mass, a.torsion.stiffness, count, skip_rigid=True
        ),
    )


def axial_mass_ratio(params: ModelParams) -> float:
    """``μ = ρAL / M_top``: string mass over top-drive mass [-]."""
    s = params.string
    return s.density_kg_m3 * s.area_m2 * s.length_m / params.top_drive.mass_kg


def torsion_inertia_ratios(params: ModelParams) -> tuple[float, float]:
    """``(r0, r1) = (J_top, J_bit) / (ρJL)``: end inertias over the string's [-]."""
    s = params.string
    string_inertia = s.density_kg_m3 * s.polar_moment_m4 * s.length_m
    return (
        params.top_drive.inertia_kg_m2 / string_inertia,
        params.bit.inertia_kg_m2 / string_inertia,
    )


def axial_frequency_equation(beta: np.ndarray | float, mu: float) -> np.ndarray:
    """``β sin β − μ cos β``; zero at the axial eigenvalues ``β = k L``."""
    b = np.asarray(beta, dtype=float)
    return b * np.sin(b) - mu * np.cos(b)


def torsion_frequency_equation(beta: np.ndarray | float, r0: float, r1: float) -> np.ndarray:
    """``(r0 r1 β² − 1) sin β − (r0 + r1) β cos β``; zero at the torsional ``β`` (and at 0)."""
    b = np.asarray(beta, dtype=float)
    return (r0 * r1 * b * b - 1.0) * np.sin(b) - (r0 + r1) * b * np.cos(b)


def _axial_phase_slope(beta: float, mu: float) -> float:
    # β sin β − μ cos β = √(β² + μ²) · sin(β − arctan(μ/β)): phase slope 1 + μ/(β² + μ²),
    # positive and decreasing in β.
    return 1.0 + mu / (beta * beta + mu * mu)


def _torsion_phase_slope(beta: float, r0: float, r1: float) -> float:
    # f(β) = −√((1 + r0²β²)(1 + r1²β²)) · sin(β + arctan(r0 β) + arctan(r1 β)):
    # phase slope 1 + r0/(1 + r0²β²) + r1/(1 + r1²β²), positive and decreasing in β.
    return 1.0 + r0 / (1.0 + (r0 * beta) ** 2) + r1 / (1.0 + (r1 * beta) ** 2)


def _scan_roots(
    f: Callable[[float], float], slope: Callable[[float], float], start: float, count: int
) -> np.ndarray:
    """The first ``count`` roots of ``f`` above ``start``, bracketed on a phase-adapted grid.

    Why no root is missed: ``f = amplitude(β) · sin θ(β)`` with ``amplitude > 0`` and
    ``θ' = slope(β) > 0`` decreasing in ``β``. Each cell ``[β, β + Δ]`` has
    ``Δ = MAX_PHASE_STEP_RAD / slope(β)``, so θ advances by at most π/4 across it,
    while consecutive roots are π apart in θ: a cell holds at most one root, and a
    simple root (θ crosses nπ, sin changes sign) shows as exactly one sign change.
    A root landing on a grid point is taken as it is.
    """
    roots: list[float] = []
    left, f_left = start, f(start)
    while len(roots) < count:
        right = left + MAX_PHASE_STEP_RAD / slope(left)
        f_right = f(right)
        if f_left == 0.0:
            roots.append(left)
        elif f_left * f_right < 0.0:
            roots.append(brentq(f, left, right, xtol=1e-14, rtol=4 * np.finfo(float).eps))
        left, f_left = right, f_right
    return np.asarray(roots[:count])


def axial_eigenvalues(mu: float, count: int) -> np.ndarray:
    """First ``count`` positive roots ``β`` of ``β sin β − μ cos β = 0`` (``f(0) = −μ ≠ 0``)."""
    return _scan_roots(
        lambda b: float(axial_frequency_equation(b, mu)),
        lambda b: _axial_phase_slope(b, mu),
        0.0,
        count,
    )


def torsion_eigenvalues(r0: float, r1: float, count: int) -> np.ndarray:
    """First ``count`` roots ``β > 0`` of the free–free torsion equation (``β = 0`` excluded).

    The scan starts one grid cell above 0: θ(0) = 0 is the rigid rotation and the
    first flexible root has θ = π, beyond a cell's phase advance of π/4.
    """
    start = MAX_PHASE_STEP_RAD / _torsion_phase_slope(0.0, r0, r1)
    return _scan_roots(
        lambda b: float(torsion_frequency_equation(b, r0, r1)),
        lambda b: _torsion_phase_slope(b, r0, r1),
        start,
        count,
    )


def exact_frequencies(params: ModelParams, count: int) -> ModalFrequencies:
    """Lowest ``count`` frequencies [rad/s] of the continuous bar with the same end bodies."""
    s = params.string
    axial_speed_m_s = math.sqrt(s.youngs_modulus_pa / s.density_kg_m3)
    shear_speed_m_s = math.sqrt(s.shear_modulus_pa / s.density_kg_m3)
    r0, r1 = torsion_inertia_ratios(params)
    return ModalFrequencies(
        axial_rad_s=axial_eigenvalues(axial_mass_ratio(params), count)
        * axial_speed_m_s
        / s.length_m,
        torsional_rad_s=torsion_eigenvalues(r0, r1, count) * shear_speed_m_s / s.length_m,
    )
