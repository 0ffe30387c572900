"""Linear stability of steady drilling: the torsional eigenproblem at steady state (model.md §11).

At constant WOB the model has a steady state in which every node turns at the
target speed ``Ω_r``, the string is twisted so that the drive torque balances the
bit torque, and the PI integral sits at the matching value. In the rotating
frame ``ψ = φ − Ω_r t`` small torsional perturbations obey

    M ψ̈ + (D + k_p e_top e_topᵀ + c e_bit e_bitᵀ) ψ̇ + (K + k_i e_top e_topᵀ) ψ = 0

with ``c = ∂T_bit/∂w`` at ``(Ω_r, WOB, ε)``. The axial field and the penetration
are decoupled from these perturbations, so this ``2(N + 1)``-dimensional system
decides stability. WOB, target speed and ε enter only through ``c``, so one
critical slope ``c*`` per gains and mesh gives the boundary on any map.

Modes are named by the undamped free–free mode of the string (rigid rotation
included) that dominates each eigenvector: the rigid rotation's pair is the
*controller mode* (top drive and string swinging against the PI loop near
``√(k_i / J_total)``), the others are *string mode n*.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import brentq, linear_sum_assignment

from pipeline.model.assembly import StringAssembly, assemble
from pipeline.model.bit_rock import acting_rock, torque_law, torque_law_derivatives
from pipeline.model.controllers import controller_gains
from pipeline.model.parameters import ModelParams
from pipeline.model.wall_friction import friction_law, friction_law_derivatives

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
    #: (n,) the wall friction's slope at the target speed, per node, already in
    #: ``damping`` (no drag on the steady rotation: its torque is in the steady load)
    #: [N m s/rad]
    friction_slope: np.ndarray | None = None
    #: (n,) the wall friction's torque on each node at the target speed, resisting [N m]
    friction_torque: np.ndarray | None = None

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


@dataclass(frozen=True)
class SteadyState:
    """Steady drilling: uniform rotation at ``speed_rad_s`` with a constant twist."""

    speed_rad_s: float  #: every node's rotary speed (the target with integral action)
    twist_rad: np.ndarray  #: (n,) angles at t = 0, node 0 the top drive
    drive_torque_n_m: float
    bit_torque_n_m: float
    bit_slope: float  #: c = ∂T_bit/∂w [N m s/rad]
    bit_slope_per_wob: float  #: ∂c/∂WOB [N m s/(rad N)]


@dataclass(frozen=True)
class StabilityResult:
    """The linear analysis of one parameter set."""

    params: ModelParams
    steady: SteadyState
    spectrum: Spectrum
    kp: float  #: gains of the chosen controller [N m s/rad]
    ki: float  #: [N m/rad]
    critical_slope: float  #: c* of the controller mode [N m s/rad] (NaN: no crossing)
    critical_slope_any: float  #: c* of any mode [N m s/rad]
    critical_wob_kn: float | None  #: WOB where the controller mode crosses (None: never)
    critical_wob_any_kn: float | None  #: WOB where the first mode crosses (None: never)

    @property
    def leading(self) -> complex:
        """The eigenvalue of largest real part, taken with non-negative imaginary part."""
        lam = complex(self.spectrum.eigenvalues[0])
        return complex(lam.real, abs(lam.imag))

    @property
    def growth_rate_1_s(self) -> float:
        return self.leading.real

    @property
    def frequency_rad_s(self) -> float:
        return self.leading.imag

    @property
    def mode(self) -> str:
        return self.spectrum.modes[0]

    @property
    def stable(self) -> bool:
        return self.growth_rate_1_s < 0.0

    def as_dict(self) -> dict[str, object]:
        """The JSON document of ``pipeline stability --json``."""
        return {
            "stable": self.stable,
            "growth_rate_1_s": self.growth_rate_1_s,
            "frequency_rad_s": self.frequency_rad_s,
            "mode": self.mode,
            "critical_wob_kn": self.critical_wob_kn,
            "critical_wob_any_kn": self.critical_wob_any_kn,
            "eigenvalues": [
                [float(lam.real), float(lam.imag)] for lam in self.spectrum.eigenvalues
            ],
        }


def torsional_system(
    params: ModelParams, gains: tuple[float, float] | None = None
) -> TorsionalSystem:
    """Assemble the torsional block of ``params`` with ``gains`` ``(k_p, k_i)``.

    Without ``gains``, those of ``top_drive.controller``.
    """
    assembly = assemble(params)
    torsion = assembly.torsion
    mass = torsion.mass.to_dense()
    stiffness = torsion.stiffness.to_dense()
    damping = torsion.damping.to_dense()
    _, modes = scipy.linalg.eigh(stiffness, mass)
    kp, ki = controller_gains(params) if gains is None else gains
    damping[0, 0] += kp
    stiffness[0, 0] += ki
    s, rock = params.string, acting_rock(params)
    impedance = s.polar_moment_m4 * math.sqrt(s.shear_modulus_pa * s.density_kg_m3)
    scale = max(kp, impedance, rock.a5_n_m / rock.eps_rad_s)
    slope = torque = None
    if params.well.friction:
        slope, torque = friction_linearization(params, assembly, params.top_drive.target_rad_s)
        damping += np.diag(slope)
    return TorsionalSystem(mass, damping, stiffness, modes, kp, ki, scale, slope, torque)


def friction_linearization(
    params: ModelParams, assembly: StringAssembly, speed_rad_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(slope, torque)`` per node of the wall friction in steady rotation at ``speed_rad_s``
    with no axial sliding: the torque ``N r_o μ(r_o Ω)`` that resists it and its slope
    ``−∂T/∂φ̇ = N r_o² μ'(r_o Ω)`` (negative on the falling, Stribeck branch: it feeds the
    torsional modes like the bit's velocity weakening). Both from the same law as the
    simulation (:mod:`pipeline.model.wall_friction`)."""
    w = params.well
    args = (
        assembly.wall_normal_n,
        assembly.node_contact_radius_m,
        w.friction_static,
        w.friction_kinetic,
        w.friction_speed_m_s,
        w.friction_stribeck_m_s,
    )
    still = np.zeros(assembly.wall_normal_n.size)
    speed = np.full(still.size, speed_rad_s)
    _, torque = friction_law(still, speed, *args)
    *_, d_twist = friction_law_derivatives(still, speed, *args)
    return -np.asarray(d_twist), -np.asarray(torque)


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
    system = torsional_system(params, (kp, ki))
    slope = critical_slope(system, CONTROLLER_MODE)
    if not math.isfinite(slope):
        return math.nan
    found = spectrum(system, slope)
    return max(
        abs(lam.imag)
        for lam, m in zip(found.eigenvalues, found.modes, strict=True)
        if m == CONTROLLER_MODE
    )


def bit_slope(
    params: ModelParams, speed_rad_s: float | np.ndarray, wob_n: float | np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(c, ∂c/∂WOB)``: the bit torque's slope at ``speed_rad_s`` and its rate per newton of WOB.

    ``c`` is affine in WOB: ``c = c₀ + (∂c/∂WOB) · WOB``; arrays broadcast.
    """
    rock = acting_rock(params)
    wob = rock.wob_n if wob_n is None else wob_n
    coefficients = (
        rock.eps_rad_s,
        rock.a1_m_s,
        rock.a2_m_n_s,
        rock.a3_m_rad,
        rock.a4_n_rad,
        rock.a5_n_m,
    )
    w = np.asarray(speed_rad_s, dtype=float)
    c, _ = torque_law_derivatives(w, np.asarray(wob, dtype=float), *coefficients)
    c_plus, _ = torque_law_derivatives(w, np.asarray(wob, dtype=float) + 1.0, *coefficients)
    return np.asarray(c, dtype=float), np.asarray(c_plus - c, dtype=float)


def critical_wob_n(
    params: ModelParams, slope: float, speed_rad_s: float | np.ndarray
) -> np.ndarray:
    """WOB [N] at which the bit slope equals ``slope`` at each speed; NaN where none ≥ 0 exists."""
    c0, per_wob = bit_slope(params, speed_rad_s, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        wob = (slope - c0) / per_wob
    return np.where(np.isfinite(wob) & (wob >= 0.0), wob, np.nan)


def steady_state(params: ModelParams, system: TorsionalSystem | None = None) -> SteadyState:
    """Uniform rotation at the target speed (below it without integral action), twist at t = 0.

    Torque balance: the drive torque carries the bit torque plus the viscous drag
    that Rayleigh mass damping puts on a uniform rotation, ``α Ω J_total``.
    """
    system = system if system is not None else torsional_system(params)
    td, rock = params.top_drive, acting_rock(params)
    coefficients = (
        rock.eps_rad_s,
        rock.a1_m_s,
        rock.a2_m_n_s,
        rock.a3_m_rad,
        rock.a4_n_rad,
        rock.a5_n_m,
    )
    ones = np.ones(system.size)
    drag = system.damping - _top(system.kp, system.size)
    wall = np.zeros(system.size)
    if system.friction_slope is not None and system.friction_torque is not None:
        drag -= np.diag(system.friction_slope)  # a slope, not a drag on the steady rotation
        wall = system.friction_torque  # at the target speed
    drag_per_speed = float(ones @ drag @ ones)

    def needed(speed: float) -> float:
        return (
            float(torque_law(speed, rock.wob_n, *coefficients))
            + drag_per_speed * speed
            + float(wall.sum())
        )

    if system.ki > 0.0:
        speed = td.target_rad_s
    else:  # proportional only: the speed error carries the load
        speed = float(
            brentq(
                lambda w: system.kp * (td.target_rad_s - w) - needed(w),
                -td.target_rad_s,
                td.target_rad_s,
            )
        )
    torque = needed(speed)
    bit = float(torque_law(speed, rock.wob_n, *coefficients))
    # K ψ = T e_top − T_bit e_bit − drag, with ψ_top fixed by the PI integral.
    load = -drag @ ones * speed - wall
    load[0] += torque
    load[-1] -= bit
    elastic = system.stiffness - _top(system.ki, system.size)
    top = -torque / system.ki if system.ki > 0.0 else 0.0
    twist = np.full(system.size, top)
    twist[1:] += np.linalg.lstsq(elastic[1:, 1:], load[1:], rcond=None)[0]
    c, per_wob = bit_slope(params, speed)
    return SteadyState(speed, twist, torque, bit, float(c), float(per_wob))


def _top(value: float, n: int) -> np.ndarray:
    matrix = np.zeros((n, n))
    matrix[0, 0] = value
    return matrix


def analyze(params: ModelParams) -> StabilityResult:
    """Eigenvalues at the steady state of ``params`` and the critical WOBs at its speed."""
    system = torsional_system(params)
    steady = steady_state(params, system)
    c_ctrl = critical_slope(system, CONTROLLER_MODE)
    c_any = critical_slope(system, None)

    def wob_kn(slope: float) -> float | None:
        if not math.isfinite(slope):
            return None
        value = float(critical_wob_n(params, slope, steady.speed_rad_s))
        return value / 1e3 if math.isfinite(value) else None

    return StabilityResult(
        params=params,
        steady=steady,
        spectrum=spectrum(system, steady.bit_slope),
        kp=system.kp,
        ki=system.ki,
        critical_slope=c_ctrl,
        critical_slope_any=c_any,
        critical_wob_kn=wob_kn(c_ctrl),
        critical_wob_any_kn=wob_kn(c_any),
    )


def steady_drilling_state(params: ModelParams) -> np.ndarray:
    """The steady state at t = 0 in the simulator's state layout (``DrillStringODE``).

    Axial field at its static configuration, twist of :func:`steady_state`, every
    node turning at the steady speed, no penetration yet.
    """
    from pipeline.model.dynamics import StateLayout  # dynamics assembles more than we need

    steady = steady_state(params)
    n = params.string.n_elements
    layout = StateLayout(n, n + 1, params.bit.unilateral)
    y = np.zeros(layout.size)
    y[layout.twist] = steady.twist_rad
    y[layout.twist_rate] = steady.speed_rad_s
    if layout.contact:
        y[layout.phase] = 1.0  # on bottom, at the static WOB
    return y
