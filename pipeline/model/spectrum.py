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

from pipeline.model.assembly import assemble
from pipeline.model.parameters import ModelParams

CONTROLLER_MODE = "controller"

#: Slopes ``c`` scanned for the critical one, in units of the slope scale
#: (largest of ``k_p``, the pipe's impedance and the bit torque's zero-speed slope).
_SLOPE_SCAN = -np.geomspace(1e-4, 1e3, 200)


def string_mode_name(n: int) -> str:
    """The label of flexible torsional mode ``n`` (1 = the first)."""
    return f"string mode {n}"


@dataclass(frozen=True)
class TorsionalSystem:
    """The linear torsional system ``M ψ̈ + C ψ̇ + K ψ = 0`` without the bit's slope ``c``.

    Dense ``(n, n)`` matrices, ``n = N + 1`` nodes (node 0 the top drive, node N
    the bit); ``damping`` includes ``k_p`` and ``stiffness`` includes ``k_i`` at
    the top node. ``modes`` holds the undamped free–free mode shapes (columns,
    mass-normalized, rigid rotation first) used to name the eigenvectors.
    """

    mass: np.ndarray  #: [kg m²]
    damping: np.ndarray  #: [N m s/rad]
    stiffness: np.ndarray  #: [N m/rad]
    modes: np.ndarray
    kp: float  #: [N m s/rad]
    ki: float  #: [N m/rad]
    slope_scale: float  #: a typical damping coefficient, to scale slope searches [N m s/rad]

    @property
    def size(self) -> int:
        return self.mass.shape[0]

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


def system_with_gains(params: ModelParams, gains: tuple[float, float]) -> TorsionalSystem:
    """Assemble the torsional block of ``params`` with the PI gains ``(k_p, k_i)``."""
    torsion = assemble(params).torsion
    mass = torsion.mass.to_dense()
    stiffness = torsion.stiffness.to_dense()
    damping = torsion.damping.to_dense()
    _, modes = scipy.linalg.eigh(stiffness, mass)
    kp, ki = gains
    damping[0, 0] += kp
    stiffness[0, 0] += ki
    s, rock = params.string, params.rock
    impedance = s.polar_moment_m4 * math.sqrt(s.shear_modulus_pa * s.density_kg_m3)
    scale = max(kp, impedance, rock.a5_n_m / rock.eps_rad_s)
    return TorsionalSystem(mass, damping, stiffness, modes, kp, ki, scale)


def spectrum(system: TorsionalSystem, bit_slope: float) -> Spectrum:
    """Eigenvalues and mode names of the torsional system with bit slope ``c``.

    Each free–free mode (rigid rotation, then flexible modes 1 … N) owns two
    eigenvalues; they are assigned to the modes so that the modal share of the
    eigenvectors' displacement parts is as large as possible. Without integral
    action (``k_i = 0``) the neutral eigenvalue of a uniform angle shift, which
    no speed sees, is dropped.
    """
    return spectrum_of(system, system.first_order(bit_slope))


def spectra(system: TorsionalSystem, bit_slopes: np.ndarray) -> list[Spectrum]:
    """:func:`spectrum` at each of ``bit_slopes``: the eigenproblems solved in one call."""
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
    modal = system.modes.T @ system.mass @ angles  # modal coordinates of each eigenvector
    share = np.abs(modal) ** 2
    share /= np.maximum(share.sum(axis=0, keepdims=True), 1e-300)
    # Two slots per mode: rows are slots, columns eigenvalues.
    rows, cols = linear_sum_assignment(-np.log(np.repeat(share, 2, axis=0) + 1e-300))
    owner = np.empty(2 * n, dtype=int)
    owner[cols] = rows // 2
    keep = np.ones(2 * n, dtype=bool)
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
