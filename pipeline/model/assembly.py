"""Global matrices of the string, its end bodies, damping, and the static configuration.

Axial and torsional fields are uncoupled inside the tube, so each is its own
tridiagonal block on nodes ``0 … N`` (node 0 the top drive, node N the bit).
The axial block is reduced by locking the bit's axial dof (docs/model.md §5), leaving
``N`` axial and ``N + 1`` torsional dofs: ``2(N + 1) − 1`` in all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from pipeline.model.elements import element_mass, element_stiffness
from pipeline.model.parameters import ModelParams
from pipeline.model.tridiagonal import Tridiagonal, assemble_tridiagonal
from pipeline.model.well_path import build_and_hold, normal_force_per_length, path_at


@dataclass(frozen=True)
class Block:
    """One field's linear system ``M q̈ + D q̇ + K q`` (all tridiagonal)."""

    mass: Tridiagonal
    stiffness: Tridiagonal
    damping: Tridiagonal
    alpha_1_s: float  #: Rayleigh mass coefficient α [1/s]
    beta_s: float  #: Rayleigh stiffness coefficient β [s]
    #: the distributed viscous drag per unit inertia, c / (ρA) or c / (ρJ): the decay
    #: rate it adds to every mode of the string (the end bodies feel none) [1/s]
    viscous_rate_1_s: float = 0.0


@dataclass(frozen=True)
class StringAssembly:
    """The assembled drill string around its static configuration.

    ``axial_full`` keeps the bit row (needed for the reaction-force WOB);
    ``axial`` is the reduced block with the bit's axial dof locked.
    """

    params: ModelParams
    element_length_m: float
    axial_full: Block
    axial: Block
    torsion: Block
    gravity_load_n: np.ndarray  #: (N + 1,) axial nodal weights, bit included [N]
    static_displacement_m: np.ndarray  #: (N + 1,) u_s with u_s(0) = 0 [m]
    static_hook_load_n: float  #: upward hook load at rest: suspended weight − WOB [N]
    suspended_weight_n: float  #: string plus bit [N]
    element_lengths_m: np.ndarray  #: (N,) element lengths [m]
    node_depth_m: np.ndarray  #: (N + 1,) measured depth of each node [m]
    element_outer_radius_m: np.ndarray  #: (N,) contact radius on the wall [m]
    element_buoyed_weight_n_m: np.ndarray  #: (N,) buoyed weight per length w [N/m]
    #: (N + 1,) static effective tension, positive in tension (buoyed, axial weight only) [N]
    static_tension_n: np.ndarray
    #: (N + 1,) each node's share of the wall's normal force, ∫ w_n over its half elements [N]
    wall_normal_n: np.ndarray
    node_contact_radius_m: np.ndarray  #: (N + 1,) contact radius at each node [m]

    @property
    def n_elements(self) -> int:
        return self.params.string.n_elements

    @property
    def n_axial(self) -> int:
        return self.axial.mass.size

    @property
    def n_torsion(self) -> int:
        return self.torsion.mass.size


def _field_matrices(
    inertia_per_length: float, rigidity: float, n_elements: int, h: float, lumped: bool
) -> tuple[Tridiagonal, Tridiagonal]:
    mass_e = np.broadcast_to(element_mass(inertia_per_length, h, lumped), (n_elements, 2, 2))
    stiff_e = np.broadcast_to(element_stiffness(rigidity, h), (n_elements, 2, 2))
    return assemble_tridiagonal(np.asarray(mass_e)), assemble_tridiagonal(np.asarray(stiff_e))


def _with_end_bodies(mass: Tridiagonal, top: float, bit: float) -> Tridiagonal:
    diag = mass.diag.copy()
    diag[0] += top
    diag[-1] += bit
    return Tridiagonal(diag, mass.off.copy())


def flexible_frequencies(
    mass: Tridiagonal, stiffness: Tridiagonal, count: int, skip_rigid: bool
) -> np.ndarray:
    """The lowest ``count`` natural frequencies [rad/s] of ``K φ = ω² M φ``.

    With ``skip_rigid`` the lowest mode (the rigid rotation of a free–free
    block) is dropped. Fewer values are returned when the block has fewer modes.
    """
    first = 1 if skip_rigid else 0
    last = min(first + count, mass.size) - 1
    if last < first:
        return np.empty(0)
    eigenvalues = scipy.linalg.eigh(
        stiffness.to_dense(),
        mass.to_dense(),
        eigvals_only=True,
        subset_by_index=[first, last],
    )
    return np.sqrt(np.clip(eigenvalues, 0.0, None))


def damping_coefficients(
    model: str, ratio: float, frequencies_rad_s: np.ndarray
) -> tuple[float, float]:
    """Rayleigh ``(α, β)`` giving damping ratio ``ratio`` on the given flexible modes.

    ``rayleigh``: ζ on the first two modes (on the single mode when only one
    exists, split equally between the two terms); ``stiffness``: ``α = 0`` and
    ζ on the first mode.
    """
    if ratio == 0.0 or frequencies_rad_s.size == 0:
        return 0.0, 0.0
    w1 = float(frequencies_rad_s[0])
    if model == "stiffness":
        return 0.0, 2.0 * ratio / w1
    if frequencies_rad_s.size == 1:
        return ratio * w1, ratio / w1
    w2 = float(frequencies_rad_s[1])
    return 2.0 * ratio * w1 * w2 / (w1 + w2), 2.0 * ratio / (w1 + w2)


def _block(
    mass: Tridiagonal,
    stiffness: Tridiagonal,
    alpha: float,
    beta: float,
    viscous: Tridiagonal | None = None,
    viscous_rate_1_s: float = 0.0,
) -> Block:
    damping = mass.scaled_sum(alpha, stiffness, beta)
    if viscous is not None:
        damping = damping.scaled_sum(1.0, viscous, 1.0)
    return Block(mass, stiffness, damping, alpha, beta, viscous_rate_1_s)


def _viscous_damping(
    coefficient_per_m: float, n_elements: int, h: float, lumped: bool
) -> Tridiagonal | None:
    """The damping matrix of a distributed drag ``c v`` per metre (``c`` in N s/m per m).

    Its weak form is the mass matrix's with ``c`` in place of ``ρA``: consistent (or
    lumped) like the mass, so a uniform speed feels ``c L`` in all.
    """
    if coefficient_per_m == 0.0:
        return None
    shape = np.broadcast_to(element_mass(coefficient_per_m, h, lumped), (n_elements, 2, 2))
    return assemble_tridiagonal(np.asarray(shape))


def assemble(params: ModelParams) -> StringAssembly:
    """Assemble both fields for ``params`` and solve the static configuration (model.md §4–5)."""
    s = params.string
    n = s.n_elements
    h = s.length_m / n
    lumped = s.mass_matrix == "lumped"
    rho_a = s.density_kg_m3 * s.area_m2
    rho_j = s.density_kg_m3 * s.polar_moment_m4

    mass_a, stiff_a = _field_matrices(rho_a, s.youngs_modulus_pa * s.area_m2, n, h, lumped)
    mass_t, stiff_t = _field_matrices(rho_j, s.shear_modulus_pa * s.polar_moment_m4, n, h, lumped)
    mass_a = _with_end_bodies(mass_a, params.top_drive.mass_kg, params.bit.mass_kg)
    mass_t = _with_end_bodies(mass_t, params.top_drive.inertia_kg_m2, params.bit.inertia_kg_m2)

    mass_a_red, stiff_a_red = mass_a.leading(n), stiff_a.leading(n)
    alpha_a = beta_a = alpha_t = beta_t = 0.0
    if s.damping_ratio > 0.0:  # the eigenproblems only set the damping coefficients
        alpha_a, beta_a = damping_coefficients(
            s.damping_model,
            s.damping_ratio,
            flexible_frequencies(mass_a_red, stiff_a_red, 2, skip_rigid=False),
        )
        alpha_t, beta_t = damping_coefficients(
            s.damping_model,
            s.damping_ratio,
            flexible_frequencies(mass_t, stiff_t, 2, skip_rigid=True),
        )

    viscous_a = _viscous_damping(s.viscous_damping_axial, n, h, lumped)
    viscous_t = _viscous_damping(s.viscous_damping_torsional, n, h, lumped)
    rate_a, rate_t = s.viscous_damping_axial / rho_a, s.viscous_damping_torsional / rho_j

    # Buoyancy in the effective-tension (pressure-area) form: the mud takes ρ_mud A g off
    # every metre's weight, and a steel bit loses the same share of its weight.
    buoyancy = 1.0 - params.well.mud_density_kg_m3 / s.density_kg_m3
    wob = params.rock.wob_n if params.bit.on_bottom else 0.0
    lengths = np.full(n, h)
    depth = np.r_[0.0, np.cumsum(lengths)]
    radius = np.full(n, s.outer_radius_m)
    w = np.full(n, rho_a * s.gravity_m_s2 * buoyancy)
    path = WellPath.of(params, depth)
    gravity = np.zeros(n + 1)
    axial_weight = w * np.cos(path.element_inclination_rad)  # only the axial part loads the bar
    gravity[:-1] += axial_weight * lengths / 2.0
    gravity[1:] += axial_weight * lengths / 2.0
    bit_weight = params.bit.mass_kg * s.gravity_m_s2 * buoyancy * np.cos(path.bit_inclination_rad)
    gravity[-1] += bit_weight  # the top drive's weight is the derrick's
    displacement = static_displacement(stiff_a, gravity, wob)
    weight = (
        float(np.sum(axial_weight * lengths)) if params.well.inclined else w[0] * s.length_m
    ) + bit_weight
    # The tension in the pipe at each node: what hangs below it, less the WOB.
    tension = np.r_[np.cumsum((axial_weight * lengths)[::-1])[::-1], 0.0] + bit_weight - wob
    normal = np.zeros(n + 1)
    if params.well.friction:
        per_length = wall_normal_per_length(params, w, tension, path)
        normal[:-1] += per_length * lengths / 2.0
        normal[1:] += per_length * lengths / 2.0
    node_radius = np.r_[radius[0], np.maximum(radius[:-1], radius[1:]), radius[-1]]

    return StringAssembly(
        params=params,
        element_length_m=h,
        axial_full=_block(mass_a, stiff_a, alpha_a, beta_a, viscous_a, rate_a),
        axial=_block(
            mass_a_red,
            stiff_a_red,
            alpha_a,
            beta_a,
            None if viscous_a is None else viscous_a.leading(n),
            rate_a,
        ),
        torsion=_block(mass_t, stiff_t, alpha_t, beta_t, viscous_t, rate_t),
        gravity_load_n=gravity,
        static_displacement_m=displacement,
        static_hook_load_n=weight - wob,
        suspended_weight_n=weight,
        element_lengths_m=lengths,
        node_depth_m=depth,
        element_outer_radius_m=radius,
        element_buoyed_weight_n_m=w,
        static_tension_n=tension,
        wall_normal_n=normal,
        node_contact_radius_m=node_radius,
    )


@dataclass(frozen=True)
class WellPath:
    """The hole's direction along the string: at element midpoints and at the bit."""

    element_inclination_rad: np.ndarray  #: (N,) θ at each element's midpoint [rad]
    element_inclination_rate_rad_m: np.ndarray  #: (N,) θ' there [rad/m]
    element_azimuth_rate_rad_m: np.ndarray  #: (N,) α' there [rad/m]
    bit_inclination_rad: float  #: θ at the bit [rad]

    @staticmethod
    def of(params: ModelParams, node_depth_m: np.ndarray) -> WellPath:
        """The path of ``params.well`` (vertical by default) on nodes at ``node_depth_m``."""
        wp = params.well
        n = node_depth_m.size - 1
        if not wp.inclined:
            zero = np.zeros(n)
            return WellPath(zero, zero, zero, 0.0)
        stations = build_and_hold(
            wp.kickoff_depth_m, wp.build_rate_deg_30m, wp.hold_inclination_deg, wp.azimuth_deg
        )
        mid = path_at(stations, 0.5 * (node_depth_m[:-1] + node_depth_m[1:]))
        bit = path_at(stations, node_depth_m[-1:])
        return WellPath(
            mid.inclination_rad,
            mid.inclination_rate_rad_m,
            mid.azimuth_rate_rad_m,
            float(bit.inclination_rad[0]),
        )


def wall_normal_per_length(
    params: ModelParams, weight_n_m: np.ndarray, tension_n: np.ndarray, path: WellPath
) -> np.ndarray:
    """(N,) wall contact force per metre at the element midpoints [N/m]: Johancsik's
    soft-string form with the static tension (``well.normal_force = soft_string``), or the
    weight's low-side part ``w sin θ`` alone (``weight``)."""
    theta = path.element_inclination_rad
    if params.well.normal_force == "weight":
        return np.abs(weight_n_m * np.sin(theta))
    mid_tension = 0.5 * (tension_n[:-1] + tension_n[1:])
    return np.asarray(
        normal_force_per_length(
            weight_n_m,
            mid_tension,
            theta,
            path.element_inclination_rate_rad_m,
            path.element_azimuth_rate_rad_m,
        )
    )


def static_displacement(stiffness: Tridiagonal, gravity_n: np.ndarray, wob_n: float) -> np.ndarray:
    """Hanging string, top fixed, bit pushed up by ``wob_n``: solve ``K u = F`` with ``u_0 = 0``."""
    load = gravity_n.copy()
    load[-1] -= wob_n
    inner = Tridiagonal(stiffness.diag[1:], stiffness.off[1:])
    bands = np.zeros((3, inner.size))
    bands[0, 1:] = inner.off
    bands[1] = inner.diag
    bands[2, :-1] = inner.off
    u = np.zeros_like(load)
    u[1:] = scipy.linalg.solve_banded((1, 1), bands, load[1:])
    return u


def wall_torque_n_m(assembly: StringAssembly, friction: float) -> float:
    """``Σ μ N_i r_i`` over the nodes: the wall's torque on the whole string when every
    node slides in rotation with friction coefficient ``friction`` [N m]."""
    return float(friction * np.sum(assembly.wall_normal_n * assembly.node_contact_radius_m))
