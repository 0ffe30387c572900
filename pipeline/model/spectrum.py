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

from pipeline.model.assembly import StringAssembly, assemble
from pipeline.model.parameters import ModelParams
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
#: Points per mode of the frequency scan for the receptance's real-part roots.
_POINTS_PER_MODE = 6
#: Sign changes of the scan refined to a crossing: those whose rough slope is nearest 0.
_REFINED_BRACKETS = 12
#: Most iterations of the vectorized root refinement.
_ROOT_ITERATIONS = 200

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
    def _crossings(self) -> list[tuple[float, float]]:
        """The banded system's imaginary-axis crossings (:func:`_scan_crossings`), once."""
        return _scan_crossings(self)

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
        weighted = _tri_matvec(*system.bands[0], angles)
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
        return _banded_critical_slope(system, mode)

    def growth(c: float) -> float:
        return spectrum(system, c).growth_rate(mode)

    previous_c, previous_g = 0.0, growth(0.0)
    if previous_g >= 0.0:
        return 0.0
    for c in _SLOPE_SCAN * system.slope_scale:
        g = growth(float(c))
        if g >= 0.0:
            return float(brentq(growth, c, previous_c, xtol=1e-10 * system.slope_scale, rtol=1e-12))
        previous_c, previous_g = float(c), g
    return math.nan


#: Entries of Z's diagonal held at once by :func:`_last_pivots` (nodes × frequencies).
_PIVOT_BLOCK_ENTRIES = 2_000_000


def _last_pivots(system: TorsionalSystem, omega: np.ndarray) -> np.ndarray:
    """``1 / e_bitᵀ Z(ω)⁻¹ e_bit`` with ``Z = K − ω²M + iωC`` (no bit slope), per ``ω``.

    The last pivot of ``Z``'s LDLᵀ elimination from the top drive down: ``n`` steps,
    each vectorized over the frequencies.
    """
    assert system.bands is not None
    (m_d, m_o), (c_d, c_o), (k_d, k_o) = system.bands
    w = np.asarray(omega, dtype=float).ravel()
    out = np.empty(w.size, dtype=complex)
    # Z's diagonal and squared off-diagonal for a block of frequencies at once, then the
    # sequential elimination in real arithmetic: numpy's complex division (Smith's
    # algorithm, with its branches) costs several times these few real operations.
    block = max(1, _PIVOT_BLOCK_ENTRIES // system.size)
    for start in range(0, w.size, block):
        wb = w[start : start + block]
        w2 = wb * wb
        diag_re = k_d[:, None] - w2 * m_d[:, None]
        diag_im = wb * c_d[:, None]
        off_re = k_o[:, None] - w2 * m_o[:, None]
        off_im = wb * c_o[:, None]
        sq_re = off_re * off_re - off_im * off_im
        sq_im = 2.0 * off_re * off_im
        p_re, p_im = diag_re[0].copy(), diag_im[0].copy()
        for i in range(1, system.size):
            norm = p_re * p_re + p_im * p_im
            q_re = (sq_re[i - 1] * p_re + sq_im[i - 1] * p_im) / norm
            q_im = (sq_im[i - 1] * p_re - sq_re[i - 1] * p_im) / norm
            p_re = diag_re[i] - q_re
            p_im = diag_im[i] - q_im
        out[start : start + block] = p_re + 1j * p_im
    return out.reshape(np.shape(omega))


def _illinois(system: TorsionalSystem, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Roots of ``Re d(ω)`` in each bracket ``[low, high]`` at once (Illinois regula falsi)."""
    f_low = _last_pivots(system, low).real
    f_high = _last_pivots(system, high).real
    root = low.copy()
    side = np.zeros(low.size)
    for _ in range(_ROOT_ITERATIONS):
        root = (low * f_high - high * f_low) / (f_high - f_low)
        root = np.where(np.isfinite(root), np.clip(root, low, high), 0.5 * (low + high))
        f_root = _last_pivots(system, root).real
        left = np.sign(f_root) == np.sign(f_low)
        low, f_low = np.where(left, root, low), np.where(left, f_root, f_low)
        high, f_high = np.where(left, high, root), np.where(left, f_high, f_root)
        # Illinois: halve the value at the end that stayed, so both ends converge
        f_high = np.where(left & (side > 0), 0.5 * f_high, f_high)
        f_low = np.where(~left & (side < 0), 0.5 * f_low, f_low)
        side = np.where(left, 1.0, -1.0)
        if np.all(high - low <= 1e-13 * high):
            break
    return np.asarray(root)


def _top_value(value: float, n: int) -> np.ndarray:
    out = np.zeros(n)
    out[0] = value
    return out


def _tri_matvec(diag: np.ndarray, off: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``T @ x`` for the symmetric tridiagonal ``T`` of ``(diag, off)``; ``x`` (n,) or (n, m)."""
    d = diag.reshape(-1, *([1] * (x.ndim - 1)))
    o = off.reshape(-1, *([1] * (x.ndim - 1)))
    y = d * x
    y[:-1] += o * x[1:]
    y[1:] += o * x[:-1]
    return np.asarray(y)


def _scan_crossings(system: TorsionalSystem) -> list[tuple[float, float]]:
    """``(−c, ω)`` of the imaginary-axis crossings ``iω`` at bit slopes ``c < 0``, nearest
    ``c = 0`` first (see :func:`_banded_critical_slope`)."""
    assert system.bands is not None
    n = system.size
    (m_d, m_o), (c_d, c_o), (k_d, k_o) = system.bands
    rows = np.abs(k_d).copy()
    rows[:-1] += np.abs(k_o)
    rows[1:] += np.abs(k_o)
    lumped = m_d.copy()
    lumped[:-1] -= np.abs(m_o)
    lumped[1:] -= np.abs(m_o)
    omega_max = 1.5 * math.sqrt(float(np.max(rows / np.maximum(lumped, 1e-300))))
    theta = np.linspace(0.0, math.pi, _POINTS_PER_MODE * n + 1)[1:]
    omega = omega_max * np.sin(theta / 2.0)
    # The end bodies pull the lowest modes far below a uniform bar's: sample between the
    # lowest free–free frequencies too, finely.
    k_modes = system.modes.T @ _tri_matvec(k_d - _top_value(system.ki, n), k_o, system.modes)
    low = np.sqrt(np.maximum(np.diag(k_modes), 0.0))
    knots = np.concatenate([[0.0], np.sort(low), [1.5 * float(np.max(low))]])
    fine = [np.linspace(a, b, 8 * _POINTS_PER_MODE, endpoint=False)
            for a, b in zip(knots[:-1], knots[1:], strict=True)]  # fmt: skip
    omega = np.unique(np.concatenate([*fine, omega]))
    omega = omega[omega > 0.0]
    pivots = _last_pivots(system, omega)
    real = pivots.real
    brackets = np.flatnonzero(np.sign(real[:-1]) * np.sign(real[1:]) < 0)
    # c = −Im d / ω at the bracket's ends: a pole's bracket has |c| huge, a root's near
    # its value. Only the brackets nearest c = 0 are refined.
    ends = -np.stack([pivots[brackets].imag / omega[brackets],
                      pivots[brackets + 1].imag / omega[brackets + 1]])  # fmt: skip
    rough = np.where(np.all(ends < 0.0, axis=0), np.max(ends, axis=0), -np.inf)
    order = np.argsort(-rough)[:_REFINED_BRACKETS]
    picked = brackets[order][np.isfinite(rough[order])]
    roots = _illinois(system, omega[picked], omega[picked + 1])
    pivots = _last_pivots(system, roots)
    slopes = -pivots.imag / roots
    genuine = (np.abs(pivots.real) <= 1e-6 * np.abs(pivots)) & (slopes < 0.0)  # not poles
    pairs = zip(slopes[genuine], roots[genuine], strict=True)
    candidates = [(float(-c), float(w)) for c, w in pairs]
    return sorted(candidates)


def _banded_critical_slope(system: TorsionalSystem, mode: str | None) -> float:
    """:func:`critical_slope` from the bit's receptance: ``O(n)`` per frequency.

    An eigenvalue ``iω`` with bit slope ``c`` makes ``Z(ω) + iωc e eᵀ`` singular, that is
    ``d(ω) + iωc = 0`` for the last pivot ``d`` of :func:`_last_pivots`: ``Re d(ω) = 0``
    and ``c = −Im d(ω) / ω``. The roots of ``Re d`` are scanned for over the whole
    spectrum (:data:`_POINTS_PER_MODE` points per mode, spaced as a uniform bar's
    modes are, and finely between the lowest modes), refined by Brent's method, and
    the crossing nearest ``c = 0`` from below is the critical slope. Without integral
    action the rigid rotation's real eigenvalue also crosses, at ``c = −1ᵀC1``. The
    crossing's eigenvector ``Z(ω)⁻¹e`` names its mode: the controller mode when the
    rigid rotation holds the largest share of it.
    """
    import scipy.linalg

    assert system.bands is not None
    n = system.size
    (m_d, m_o), (c_d, c_o), (k_d, k_o) = system.bands
    candidates = list(system._crossings)
    if system.ki == 0.0 and mode in (None, CONTROLLER_MODE):
        drag = float(np.sum(c_d) + 2.0 * np.sum(c_o))  # 1ᵀC1
        candidates = sorted([*candidates, (drag, 0.0)])
    if mode is None:
        return -candidates[0][0] if candidates else math.nan
    rigid = np.ones(n) / math.sqrt(float(np.sum(m_d) + 2.0 * np.sum(m_o)))
    for neg_slope, w in candidates:  # nearest c = 0 first: the first the mode owns
        if w == 0.0:
            return -neg_slope  # the rigid rotation itself
        off = k_o - w**2 * m_o + 1j * w * c_o
        rhs = np.zeros(n, dtype=complex)
        rhs[-1] = 1.0
        banded = np.zeros((3, n), dtype=complex)
        banded[0, 1:], banded[1], banded[2, :-1] = off, k_d - w**2 * m_d + 1j * w * c_d, off
        shape = scipy.linalg.solve_banded((1, 1), banded, rhs)  # Z(ω)⁻¹ e: the eigenvector
        weighted = _tri_matvec(m_d, m_o, shape)
        total = float(np.real(np.vdot(shape, weighted)))
        shares = np.abs(system.modes.T @ weighted) ** 2 / max(total, 1e-300)
        rest = 1.0 - float(np.sum(shares))  # the modes above the lowest few, together
        rigid_share = abs(rigid @ weighted) ** 2 / max(total, 1e-300)
        if rigid_share >= max(float(np.max(shares[1:])), rest):
            return -neg_slope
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


#: Slopes at which :func:`leading_roots` solves the whole eigenproblem before polishing
#: every point's roots, and the bisections that close in on a change of leading mode.
ROOT_SAMPLES = 129
ROOT_SWITCH_BISECTIONS = 12
_NEWTON_STEPS = 12


@dataclass(frozen=True)
class LeadingRoots:
    """Per bit slope: the leading eigenvalue and its mode, and the controller mode's."""

    leading: np.ndarray  #: (P,) complex [1/s]
    leading_mode: tuple[str, ...]
    controller: np.ndarray  #: (P,) complex [1/s]; its real part is the mode's growth rate


def leading_roots(system: TorsionalSystem, slopes: np.ndarray) -> LeadingRoots:
    """:func:`spectrum`'s leading eigenvalue, its mode, and the controller mode's
    eigenvalue at every bit slope of ``slopes``, without an eigenproblem per slope.

    The whole spectrum is solved at :data:`ROOT_SAMPLES` slopes over their range (and,
    where the leading mode changes between two, bisected until the change is pinned to
    2⁻¹² of the interval). Each point's roots start from the samples' roots interpolated
    in ``c`` and are polished by Newton's method on the bit's receptance,
    ``d(λ) + λ c = 0`` (``d`` the last pivot of ``K + λC + λ²M``, O(n) a point): exact
    to round-off. A point whose Newton step fails, or that lies where the leading mode
    changes, gets its own eigenproblem.
    """
    slopes = np.asarray(slopes, dtype=float)
    low, high = float(np.min(slopes)), float(np.max(slopes))
    samples = np.unique(np.linspace(low, high, ROOT_SAMPLES)) if high > low else np.array([low])
    found = dict(zip(samples.tolist(), spectra(system, samples), strict=True))

    def lead_name(c: float) -> str:
        return found[c].modes[0]

    # Pin each change of leading mode between neighbouring samples.
    for _ in range(ROOT_SWITCH_BISECTIONS):
        ordered = sorted(found)
        mids = [0.5 * (a + b) for a, b in zip(ordered[:-1], ordered[1:], strict=True)
                if lead_name(a) != lead_name(b)]  # fmt: skip
        if not mids:
            break
        found.update(zip(mids, spectra(system, np.array(mids)), strict=True))
    keys = np.array(sorted(found))
    lead = np.array([found[float(c)].eigenvalues[0] for c in keys])
    control = np.array([_controller_root(found[float(c)]) for c in keys])
    names = [lead_name(float(c)) for c in keys]

    right = np.clip(np.searchsorted(keys, slopes), 1, max(keys.size - 1, 1))
    left = right - 1 if keys.size > 1 else np.zeros_like(right)
    right = right if keys.size > 1 else np.zeros_like(right)
    span = np.where(keys[right] > keys[left], keys[right] - keys[left], 1.0)
    weight = np.clip((slopes - keys[left]) / span, 0.0, 1.0)

    def guess(values: np.ndarray) -> np.ndarray:
        return values[left] * (1.0 - weight) + values[right] * weight

    same = np.array([names[i] == names[j] for i, j in zip(left, right, strict=True)])
    lead_roots, lead_ok = _polish(system, guess(lead), slopes)
    control_roots, control_ok = _polish(system, guess(control), slopes)
    mode = [names[i] if w < 0.5 else names[j] for i, j, w in zip(left, right, weight, strict=True)]
    for p in np.flatnonzero(~(same & lead_ok & control_ok)):  # the few left: solve them whole
        exact = spectrum(system, float(slopes[p]))
        lead_roots[p], mode[p] = exact.eigenvalues[0], exact.modes[0]
        control_roots[p] = _controller_root(exact)
    return LeadingRoots(lead_roots, tuple(mode), control_roots)


def _controller_root(found: Spectrum) -> complex:
    """The controller mode's eigenvalue of largest real part (upper half-plane on ties)."""
    picked = [lam for lam, m in zip(found.eigenvalues, found.modes, strict=True)
              if m == CONTROLLER_MODE]  # fmt: skip
    if not picked:
        return complex(-math.inf, 0.0)
    best = max(picked, key=lambda lam: (lam.real, lam.imag))
    return complex(best.real, abs(best.imag))


def _tridiagonal_bands(system: TorsionalSystem) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """``(mass, damping, stiffness)`` as ``(diagonal, off-diagonal)`` pairs: the banded
    system's own, or read off the dense matrices (tridiagonal all the same)."""
    if system.bands is not None:
        return system.bands
    return tuple(
        (np.diag(a).copy(), np.diag(a, 1).copy())
        for a in (system.mass, system.damping, system.stiffness)
    )


def _receptance(
    bands: tuple[tuple[np.ndarray, np.ndarray], ...], lam: np.ndarray, slopes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``d(λ) + λ c`` per point, with its derivative in ``λ``: the last pivot of
    ``K + λC + λ²M`` (and its derivative, by the same recurrence) plus the bit's slope."""
    (m_d, m_o), (c_d, c_o), (k_d, k_o) = bands
    lam2 = lam * lam
    pivot = k_d[0] + lam * c_d[0] + lam2 * m_d[0]
    rate = c_d[0] + 2.0 * lam * m_d[0]
    for i in range(1, m_d.size):
        off = k_o[i - 1] + lam * c_o[i - 1] + lam2 * m_o[i - 1]
        off_rate = c_o[i - 1] + 2.0 * lam * m_o[i - 1]
        ratio = off / pivot
        rate = (c_d[i] + 2.0 * lam * m_d[i]) - ratio * (2.0 * off_rate - ratio * rate)
        pivot = (k_d[i] + lam * c_d[i] + lam2 * m_d[i]) - off * ratio
    return np.asarray(pivot + lam * slopes), np.asarray(rate + slopes)


def _polish(
    system: TorsionalSystem, start: np.ndarray, slopes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Newton's method on :func:`_receptance` from ``start``: the roots, and where it
    converged (its last step within 1e-10 of the root's size, the next one then at
    round-off; within a tenth of it from the start)."""
    lam = np.asarray(start, dtype=complex).copy()
    finite = np.isfinite(lam)
    lam[~finite] = 0.0
    done = np.zeros(lam.size, dtype=bool)
    bands = _tridiagonal_bands(system)
    for _ in range(_NEWTON_STEPS):
        f, slope = _receptance(bands, lam, slopes)
        step = np.where(slope != 0.0, f / np.where(slope != 0.0, slope, 1.0), 0.0)
        lam = np.where(done, lam, lam - step)
        done |= np.abs(step) <= 1e-10 * np.maximum(1.0, np.abs(lam))  # round-off: 1e-12
        if np.all(done):
            break
    near = np.abs(lam - start) <= 0.1 * np.maximum(1.0, np.abs(start))
    return lam, done & near & finite
