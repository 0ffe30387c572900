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

The torsional system under given gains, its spectrum and critical slopes are
:mod:`pipeline.model.spectrum`'s; here they are taken with the gains of the point's
controller (:mod:`pipeline.model.controllers`, whose designs tune theirs from that
spectrum).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import brentq

from pipeline.model.bit_rock import (
    acting_rock,
    torque_coefficients,
    torque_law,
    torque_law_derivatives,
)
from pipeline.model.controllers import controller_gains
from pipeline.model.parameters import ModelParams
from pipeline.model.spectrum import (
    CONTROLLER_MODE,
    Spectrum,
    TorsionalSystem,
    critical_slope,
    spectrum,
    system_with_gains,
)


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
    params: ModelParams, gains: tuple[float, float] | None = None, *, banded: bool | None = None
) -> TorsionalSystem:
    """Assemble the torsional block of ``params`` with ``gains`` ``(k_p, k_i)``.

    Without ``gains``, those of ``top_drive.controller``. ``banded`` chooses the solution
    path (default: banded above :data:`~pipeline.model.spectrum.DENSE_MAX_NODES` nodes).
    """
    chosen = controller_gains(params) if gains is None else gains
    return system_with_gains(params, chosen, banded=banded)


def bit_slope(
    params: ModelParams, speed_rad_s: float | np.ndarray, wob_n: float | np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(c, ∂c/∂WOB)``: the bit torque's slope at ``speed_rad_s`` and its rate per newton of WOB.

    ``c`` is affine in WOB: ``c = c₀ + (∂c/∂WOB) · WOB``; arrays broadcast.
    """
    rock = acting_rock(params)
    wob = rock.wob_n if wob_n is None else wob_n
    coefficients = torque_coefficients(rock)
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
    coefficients = torque_coefficients(rock)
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
    # The clamped-top stiffness is tridiagonal: solved in O(n) (a dense least-squares
    # solve cost 1 ms a point at 100 elements, half of a 19 206-point stability map).
    sub = elastic[1:, 1:]
    banded = np.zeros((3, system.size - 1))
    banded[0, 1:], banded[1], banded[2, :-1] = np.diag(sub, 1), np.diag(sub), np.diag(sub, -1)
    twist[1:] += scipy.linalg.solve_banded((1, 1), banded, load[1:])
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
    n = params.string.element_count
    layout = StateLayout(n, n + 1, params.bit.unilateral)
    y = np.zeros(layout.size)
    y[layout.twist] = steady.twist_rad
    y[layout.twist_rate] = steady.speed_rad_s
    if layout.contact:
        y[layout.phase] = 1.0  # on bottom, at the static WOB
    return y
