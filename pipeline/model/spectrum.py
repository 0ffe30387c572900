"""The linearized torsional string under given PI gains: its eigenvalues named by mode, the
bit slope at which a mode turns unstable, and the mode's frequency there (model.md §11).

Modes are named by the undamped free–free mode of the string (rigid rotation
included) that dominates each eigenvector: the rigid rotation's pair is the
*controller mode* (top drive and string swinging against the PI loop near
``√(k_i / J_total)``), the others are *string mode n*.

The gains are given, not taken from ``top_drive.controller``: the controller designs
(:mod:`pipeline.model.controllers`) tune theirs from this spectrum, and the stability of
a parameter point (:mod:`pipeline.model.stability`) takes the gains of its controller.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import brentq, linear_sum_assignment

from pipeline.model import receptance
from pipeline.model.assembly import StringAssembly, assemble
from pipeline.model.parameters import ModelParams
from pipeline.model.tridiagonal import Tridiagonal
from pipeline.model.wall_friction import (
    friction_law,
    friction_law_derivatives,
    law_coefficients,
)

CONTROLLER_MODE = "controller"

#: Above this many nodes the torsional system is solved on its tridiagonal structure
#: (critical slopes from the bit's receptance, a few eigenvalues by shift-invert
#: Arnoldi); at and below it dense eigenproblems are quicker and name every mode.
DENSE_MAX_NODES = 121
#: Eigenvalues a banded spectrum holds: the lowest in frequency (nearest the origin),
#: where the least damped torsional modes of a drill string lie.
BANDED_EIGENVALUES = 24
#: Slopes ``c`` scanned for the critical one, in units of the slope scale
#: (largest of ``k_p``, the pipe's impedance and the bit torque's zero-speed slope).
_SLOPE_SCAN = -np.geomspace(1e-4, 1e3, 200)


def torsional_impedance(params: ModelParams) -> float:
    """The pipe's characteristic torsional impedance ``ζ = J √(G ρ)`` [N m s/rad].

    Of the top section (the pipe the top drive turns) when the string has sections.
    """
    s = params.string.top_section
    shear, density = s.shear_modulus_pa, s.density_kg_m3
    assert shear is not None and density is not None  # resolved: the string's if not given
    return s.polar_moment_m4 * math.sqrt(shear * density)


def string_mode_name(n: int) -> str:
    """The label of flexible torsional mode ``n`` (1 = the first)."""
    return f"string mode {n}"


@dataclass(frozen=True)
class TorsionalSystem:
    """The linear torsional system ``M ψ̈ + C ψ̇ + K ψ = 0`` without the bit's slope ``c``.

    Dense ``(n, n)`` matrices, ``n = N + 1`` nodes (node 0 the top drive, node N
    the bit); ``damping`` includes ``k_p`` and ``stiffness`` includes ``k_i`` at
    the top node. ``modes`` holds the undamped free–free mode shapes (columns,
    mass-normalized, rigid rotation first) used to name the eigenvectors: all of
    them, or with ``bands`` (a system above :data:`DENSE_MAX_NODES` nodes) the lowest
    few. ``bands`` holds the same three matrices as tridiagonal ``(diag, off)`` pairs.
    """

    mass: np.ndarray  #: [kg m²]
    damping: np.ndarray  #: [N m s/rad]
    stiffness: np.ndarray  #: [N m/rad]
    modes: np.ndarray
    kp: float  #: [N m s/rad]
    ki: float  #: [N m/rad]
    slope_scale: float  #: a typical damping coefficient, to scale slope searches [N m s/rad]
    #: (mass, damping, stiffness) as ``(diagonal, off-diagonal)`` pairs; None: solve dense
    bands: tuple[tuple[np.ndarray, np.ndarray], ...] | None = None
    #: (n,) the wall friction's slope at the target speed, per node, already in
    #: ``damping`` (no drag on the steady rotation: its torque is in the steady load)
    #: [N m s/rad]; None without wall friction
    friction_slope: np.ndarray | None = None
    #: (n,) the wall friction's torque on each node at the target speed, resisting [N m]
    friction_torque: np.ndarray | None = None

    @property
    def size(self) -> int:
        return self.mass.shape[0]

    @functools.cached_property
    def crossings(self) -> list[tuple[float, float]]:
        """``(−c, ω)`` of the banded system's imaginary-axis crossings at bit slopes
        ``c < 0``, nearest ``c = 0`` first (:func:`pipeline.model.receptance.crossings`),
        found once."""
        assert self.bands is not None
        return receptance.crossings(self.bands, self.modes, self.ki)

    @functools.cached_property
    def tridiagonal(self) -> receptance.Bands:
        """``(mass, damping, stiffness)`` as ``(diagonal, off-diagonal)`` pairs: the banded
        system's own, or read off the dense matrices (tridiagonal all the same)."""
        if self.bands is not None:
            return self.bands
        return tuple(
            (np.diag(a).copy(), np.diag(a, 1).copy())
            for a in (self.mass, self.damping, self.stiffness)
        )

    @functools.cached_property
    def _split(self) -> tuple[np.ndarray, np.ndarray]:
        """``A`` without the bit slope, and ``∂A/∂c`` (nonzero in one column)."""
        n = self.size
        rhs = np.hstack([self.stiffness, self.damping, np.eye(n)[:, -1:]])
        solved = scipy.linalg.solve(self.mass, rhs, assume_a="pos")
        base = np.zeros((2 * n, 2 * n))
        base[:n, n:] = np.eye(n)
        base[n:, :n] = -solved[:, :n]
        base[n:, n:] = -solved[:, n : 2 * n]
        per_slope = np.zeros((2 * n, 2 * n))
        per_slope[n:, -1] = -solved[:, -1]
        return base, per_slope

    def first_order(self, bit_slope: float) -> np.ndarray:
        """State matrix ``A`` (2n, 2n) of ``ẋ = A x``, ``x = [ψ, ψ̇]``, with bit slope ``c``."""
        base, per_slope = self._split
        return base + bit_slope * per_slope


@dataclass(frozen=True)
class Spectrum:
    """Eigenvalues [1/s] of the torsional system, sorted by decreasing real part, and mode names."""

    eigenvalues: np.ndarray  #: (2n,) complex
    modes: tuple[str, ...]  #: name of each eigenvalue's mode

    def growth_rate(self, mode: str | None = None) -> float:
        """Largest real part [1/s], over all eigenvalues or those of ``mode``."""
        picked = [
            lam.real
            for lam, m in zip(self.eigenvalues, self.modes, strict=True)
            if mode is None or m == mode
        ]
        return max(picked) if picked else -math.inf


def system_with_gains(
    params: ModelParams, gains: tuple[float, float], *, banded: bool | None = None
) -> TorsionalSystem:
    """Assemble the torsional block of ``params`` with the PI gains ``(k_p, k_i)``.

    ``banded`` chooses the solution path (default: banded above :data:`DENSE_MAX_NODES`
    nodes).
    """
    assembly = assemble(params)
    torsion = assembly.torsion
    mass = torsion.mass.to_dense()
    stiffness = torsion.stiffness.to_dense()
    damping = torsion.damping.to_dense()
    slope = torque = None
    if params.well.friction:
        slope, torque = friction_linearization(params, assembly, params.top_drive.target_rad_s)
        damping += np.diag(slope)
    banded = mass.shape[0] > DENSE_MAX_NODES if banded is None else banded
    modes = _lowest_modes(torsion) if banded else scipy.linalg.eigh(stiffness, mass)[1]
    kp, ki = gains
    damping[0, 0] += kp
    stiffness[0, 0] += ki
    bands = None
    if banded:
        pairs = [(m.diag.astype(float), m.off.astype(float))
                 for m in (torsion.mass, torsion.damping, torsion.stiffness)]  # fmt: skip
        pairs[1][0][0] += kp
        pairs[2][0][0] += ki
        if slope is not None:
            pairs[1][0][:] += slope
        bands = tuple(pairs)
    rock = params.rock
    impedance = torsional_impedance(params)
    scale = max(kp, impedance, rock.a5_n_m / rock.eps_rad_s)
    return TorsionalSystem(mass, damping, stiffness, modes, kp, ki, scale, bands, slope, torque)


def friction_linearization(
    params: ModelParams, assembly: StringAssembly, speed_rad_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(slope, torque)`` per node of the wall friction in steady rotation at ``speed_rad_s``
    with no axial sliding: the torque ``N r_o μ(r_o Ω)`` that resists it and its slope
    ``−∂T/∂φ̇ = N r_o² μ'(r_o Ω)`` (negative on the falling, Stribeck branch: it feeds the
    torsional modes like the bit's velocity weakening). Both from the same law as the
    simulation (:mod:`pipeline.model.wall_friction`)."""
    args = (assembly.wall_normal_n, assembly.node_contact_radius_m, *law_coefficients(params.well))
    still = np.zeros(assembly.wall_normal_n.size)
    speed = np.full(still.size, speed_rad_s)
    _, torque = friction_law(still, speed, *args)
    *_, d_twist = friction_law_derivatives(still, speed, *args)
    return -np.asarray(d_twist), -np.asarray(torque)


def _lowest_modes(torsion: object) -> np.ndarray:
    """The lowest free–free mode shapes (mass-normalized columns), rigid rotation first."""
    import scipy.sparse.linalg

    mass, stiffness = torsion.mass, torsion.stiffness  # type: ignore[attr-defined]
    count = BANDED_EIGENVALUES // 2 + 8
    if count >= mass.size - 1:
        return np.asarray(scipy.linalg.eigh(stiffness.to_dense(), mass.to_dense())[1])
    # Shift below the rigid rotation's zero: K - σM is then positive definite.
    shift = -1e-3 * float(np.min(stiffness.diag / mass.diag))
    values, vectors = scipy.sparse.linalg.eigsh(
        stiffness.to_sparse(), k=count, M=mass.to_sparse(), sigma=shift, which="LM"
    )
    return np.asarray(vectors[:, np.argsort(values)])


def spectrum(system: TorsionalSystem, bit_slope: float) -> Spectrum:
    """Eigenvalues and mode names of the torsional system with bit slope ``c``.

    Each free–free mode (rigid rotation, then flexible modes 1 … N) owns two
    eigenvalues; they are assigned to the modes so that the modal share of the
    eigenvectors' displacement parts is as large as possible. Without integral
    action (``k_i = 0``) the neutral eigenvalue of a uniform angle shift, which
    no speed sees, is dropped.
    """
    if system.bands is not None:
        return _banded_spectrum(system, bit_slope)
    return spectrum_of(system, system.first_order(bit_slope))


def _banded_spectrum(system: TorsionalSystem, bit_slope: float) -> Spectrum:
    """The :data:`BANDED_EIGENVALUES` eigenvalues nearest the origin, by shift-invert Arnoldi
    on the sparse first-order pencil ``[[0, I], [-K, -C]] x = λ [[I, 0], [0, M]] x``."""
    import scipy.sparse as sp
    import scipy.sparse.linalg

    assert system.bands is not None
    n = system.size
    (m_d, m_o), (c_d, c_o), (k_d, k_o) = system.bands
    c_d = c_d.copy()
    c_d[-1] += bit_slope

    def tri(d: np.ndarray, o: np.ndarray) -> sp.csc_matrix:
        return sp.diags([o, d, o], [-1, 0, 1], format="csc")

    eye = sp.identity(n, format="csc")
    a = sp.bmat([[None, eye], [-tri(k_d, k_o), -tri(c_d, c_o)]], format="csc")
    b = sp.bmat([[eye, None], [None, tri(m_d, m_o)]], format="csc")
    # A small shift off the origin: without integral action λ = 0 is an eigenvalue.
    # Arnoldi on (A − σB)⁻¹B, whose largest eigenvalues μ are λ = σ + 1/μ nearest σ.
    shift = 1e-6 * system.slope_scale / float(np.sum(m_d))
    solve = scipy.sparse.linalg.splu((a - shift * b).tocsc()).solve
    operator = scipy.sparse.linalg.LinearOperator(
        (2 * n, 2 * n), matvec=lambda x: solve(np.asarray(b @ x)), dtype=float
    )
    k = min(BANDED_EIGENVALUES, 2 * n - 2)
    mu, vectors = scipy.sparse.linalg.eigs(operator, k=k, which="LM", ncv=min(2 * n, 2 * k + 20))
    values = shift + 1.0 / mu
    vectors = vectors / np.linalg.norm(vectors, axis=0, keepdims=True)
    return named_spectrum(system, values, vectors)


def spectra(system: TorsionalSystem, bit_slopes: np.ndarray) -> list[Spectrum]:
    """:func:`spectrum` at each of ``bit_slopes``: the eigenproblems solved in one call."""
    if system.bands is not None:
        return [_banded_spectrum(system, float(c)) for c in bit_slopes]
    stack = np.stack([system.first_order(float(c)) for c in bit_slopes])
    values, vectors = np.linalg.eig(stack)
    return [named_spectrum(system, v, w) for v, w in zip(values, vectors, strict=True)]


def spectrum_of(system: TorsionalSystem, state_matrix: np.ndarray) -> Spectrum:
    """:func:`spectrum` of a given state matrix (``system`` names the modes)."""
    values, vectors = np.linalg.eig(state_matrix)
    return named_spectrum(system, values, vectors)


def named_spectrum(system: TorsionalSystem, values: np.ndarray, vectors: np.ndarray) -> Spectrum:
    """The eigenvalues (with their unit eigenvectors, columns of ``vectors``) of a state
    matrix of ``system``, sorted, each named after the mode its eigenvector lies in most."""
    n = system.size
    angles = vectors[:n]
    if system.bands is not None:
        weighted = Tridiagonal(*system.bands[0]).matvec(angles)
    else:
        weighted = system.mass @ angles
    modal = system.modes.T @ weighted  # modal coordinates of each eigenvector
    share = np.abs(modal) ** 2
    share /= np.maximum(share.sum(axis=0, keepdims=True), 1e-300)
    # Two slots per mode: rows are slots, columns eigenvalues.
    rows, cols = linear_sum_assignment(-np.log(np.repeat(share, 2, axis=0) + 1e-300))
    owner = np.empty(values.size, dtype=int)
    owner[cols] = rows // 2
    keep = np.ones(values.size, dtype=bool)
    if system.ki == 0.0:
        keep[int(np.argmin(np.abs(values)))] = False
    order = [i for i in np.lexsort((-values.imag, -values.real)) if keep[i]]
    names = tuple(
        CONTROLLER_MODE if owner[i] == 0 else string_mode_name(int(owner[i])) for i in order
    )
    return Spectrum(values[order], names)


def critical_slope(system: TorsionalSystem, mode: str | None = CONTROLLER_MODE) -> float:
    """The largest bit slope ``c*`` [N m s/rad] at which ``mode`` (None: any mode) turns unstable.

    Bit slopes above it keep the mode stable, up to ``c = 0`` (the bit cannot
    feed energy into the string with ``c ≥ 0``). The scan steps down from
    ``c = 0`` over seven decades of the slope scale and refines the first sign
    change of the growth rate; NaN when no slope on the scan destabilizes it.
    """

    if system.bands is not None:
        found = system.crossings
        args = (system.bands, system.modes, found, system.ki)
        return receptance.banded_critical_slope(*args, mode, CONTROLLER_MODE)

    def growth(c: float) -> float:
        found = spectrum(system, c)
        values = found.eigenvalues
        # The eigensolver's real parts carry round-off of some 1e-14 1/s; a string that
        # is nearly undamped has many modes within it of neutral near c*, so those are
        # polished on the characteristic equation itself (exact to 1e-17 there).
        near = np.abs(values.real) <= 1e-9 * np.maximum(1.0, np.abs(values))
        if np.any(near):
            slopes = np.full(int(near.sum()), c)
            polished, ok = receptance.polish(system.tridiagonal, values[near], slopes)
            values = values.copy()
            values[np.flatnonzero(near)[ok]] = polished[ok]
        picked = [lam.real for lam, m in zip(values, found.modes, strict=True)
                  if mode is None or m == mode]  # fmt: skip
        return max(picked) if picked else -math.inf

    previous_c, previous_g = 0.0, growth(0.0)
    if previous_g >= 0.0:
        return 0.0
    for c in _SLOPE_SCAN * system.slope_scale:
        g = growth(float(c))
        if g >= 0.0:
            return float(brentq(growth, c, previous_c, xtol=1e-10 * system.slope_scale, rtol=1e-12))
        previous_c, previous_g = float(c), g
    return math.nan


def onset_frequency(params: ModelParams, kp: float, ki: float) -> float:
    """Frequency [rad/s] of the controller mode where it turns unstable, with gains ``kp, ki``.

    NaN when no bit slope destabilizes it.
    """
    system = system_with_gains(params, (kp, ki))
    slope = critical_slope(system, CONTROLLER_MODE)
    if not math.isfinite(slope):
        return math.nan
    found = spectrum(system, slope)
    return max(
        abs(lam.imag)
        for lam, m in zip(found.eigenvalues, found.modes, strict=True)
        if m == CONTROLLER_MODE
    )
