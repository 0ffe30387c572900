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

A string of sections (model.md §12) is a piecewise-uniform bar. Its frequencies are
the roots of transfer matrices: across a uniform length ``l`` with mass (or polar
inertia) ``m`` per metre and rigidity ``R`` (EA or GJ), ``k = ω √(m / R)``, the state
``(u, N = R u')`` goes through

    [[cos kl, sin kl / (R k)], [−R k sin kl, cos kl]],

and across a point body of mass ``M`` (an end body, a lumped tool joint) through
``[[1, 0], [−M ω², 1]]``. From ``(1, 0)`` above the top drive, the axial frequency
function is ``u`` at the locked bit; the torsional one is ``N`` below the bit body (free).
Both are entire in ``ω`` (``sin(kl)/k`` has no pole), so their roots are bracketed by
sign changes on a grid fine against the string's travel time (:func:`transfer_roots`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from pipeline.model.assembly import assemble, flexible_frequencies
from pipeline.model.mesh import section_properties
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


#: Grid cells per π/τ of frequency (τ the wave's travel time down the string) when
#: bracketing transfer-matrix roots; consecutive roots of a uniform bar are π/τ apart.
TRANSFER_CELLS_PER_ROOT = 64


@dataclass(frozen=True)
class BarPiece:
    """A uniform length of bar, or (``length_m = 0``) a point body, for transfer matrices."""

    length_m: float  #: [m]; 0 for a point body
    inertia_per_length: float  #: ρA [kg/m] or ρJ [kg m]; a point body's mass or inertia
    rigidity: float  #: EA [N] or GJ [N m²]; unused for a point body


def transfer_state(pieces: list[BarPiece], omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(u, N)`` below the last piece for ``(1, 0)`` above the first, at each ``ω`` [rad/s]."""
    w = np.asarray(omega, dtype=float)
    u, force = np.ones_like(w), np.zeros_like(w)
    for piece in pieces:
        if piece.length_m == 0.0:
            force = force - piece.inertia_per_length * w * w * u
            continue
        k = w * math.sqrt(piece.inertia_per_length / piece.rigidity)
        kl = k * piece.length_m
        cos, sin = np.cos(kl), np.sin(kl)
        # sin(kl) / (R k) = l sinc(kl) / R: finite at ω = 0.
        compliance = piece.length_m * np.sinc(kl / math.pi) / piece.rigidity
        u, force = cos * u + compliance * force, -piece.rigidity * k * sin * u + cos * force
    return u, force


def string_pieces(params: ModelParams, field: str) -> list[BarPiece]:
    """The string of ``params`` as pieces, top drive to bit (``field``: axial or torsion).

    Tool joints as ``string.tool_joints`` says: smeared into the sections, or lumped point
    bodies at the joints. The end bodies are point bodies at both ends.
    """
    axial = field == "axial"
    top = params.top_drive.mass_kg if axial else params.top_drive.inertia_kg_m2
    bit = params.bit.mass_kg if axial else params.bit.inertia_kg_m2
    pieces = [BarPiece(0.0, top, 0.0)]
    for p in section_properties(params.string):
        m = p.mass_per_length_kg_m if axial else p.inertia_per_length_kg_m
        rigidity = p.axial_rigidity_n if axial else p.torsional_rigidity_n_m2
        joint = p.joint_mass_kg if axial else p.joint_inertia_kg_m2
        at = 0.0
        for depth in p.joint_depths_m:
            pieces += [BarPiece(depth - at, m, rigidity), BarPiece(0.0, joint, 0.0)]
            at = depth
        pieces.append(BarPiece(p.section.length_m - at, m, rigidity))
    pieces.append(BarPiece(0.0, bit, 0.0))
    return pieces


def _frequency_function(pieces: list[BarPiece], axial: bool) -> Callable[[np.ndarray], np.ndarray]:
    if axial:  # the bit's axial dof is locked: its body plays no part
        inner = pieces[:-1]
        return lambda w: transfer_state(inner, w)[0]
    return lambda w: transfer_state(pieces, w)[1]


def transfer_roots(pieces: list[BarPiece], axial: bool, count: int) -> np.ndarray:
    """The lowest ``count`` positive roots [rad/s] of the string's frequency function.

    Sign changes on a grid of :data:`TRANSFER_CELLS_PER_ROOT` cells per ``π/τ``, refined by
    Brent's method; ``ω = 0`` (the free–free torsion's rigid rotation) is excluded.
    """
    f = _frequency_function(pieces, axial)
    travel_s = sum(
        p.length_m * math.sqrt(p.inertia_per_length / p.rigidity) for p in pieces if p.length_m
    )
    step = math.pi / travel_s / TRANSFER_CELLS_PER_ROOT
    roots: list[float] = []
    start = step * 1e-3
    while len(roots) < count:
        grid = start + step * np.arange(TRANSFER_CELLS_PER_ROOT * (count + 2) + 1)
        values = f(grid)
        for i in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) <= 0):
            a, b = float(grid[i]), float(grid[i + 1])
            if values[i] == 0.0:
                roots.append(a)
            elif values[i + 1] != 0.0:
                roots.append(brentq(lambda w: float(f(np.array([w]))[0]), a, b, xtol=1e-13,
                                    rtol=4 * np.finfo(float).eps))  # fmt: skip
            if len(roots) == count:
                break
        start = float(grid[-1])
    return np.asarray(roots)


def transfer_frequencies(params: ModelParams, count: int) -> ModalFrequencies:
    """Lowest ``count`` frequencies [rad/s] of the piecewise-uniform bar by transfer matrices."""
    return ModalFrequencies(
        axial_rad_s=transfer_roots(string_pieces(params, "axial"), True, count),
        torsional_rad_s=transfer_roots(string_pieces(params, "torsion"), False, count),
    )


def exact_frequencies(params: ModelParams, count: int) -> ModalFrequencies:
    """Lowest ``count`` frequencies [rad/s] of the continuous bar with the same end bodies.

    A uniform pipe by its closed-form frequency equations; a string of sections by
    :func:`transfer_frequencies`.
    """
    if params.string.sections:
        return transfer_frequencies(params, count)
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
