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

from pipeline.model.elements import element_masses, element_stiffnesses
from pipeline.model.mesh import Mesh, build_mesh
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
    element_length_m: float  #: the longest element's length [m]
    axial_full: Block
    axial: Block
    torsion: Block
    gravity_load_n: np.ndarray  #: (N + 1,) axial nodal weights, bit included [N]
    static_displacement_m: np.ndarray  #: (N + 1,) u_s with u_s(0) = 0 [m]
    static_hook_load_n: float  #: upward hook load at rest: suspended weight − WOB [N]
    suspended_weight_n: float  #: string plus bit [N]
    mesh: Mesh  #: element lengths and properties (:mod:`pipeline.model.mesh`)
    #: (N + 1,) static effective tension at each node, positive in tension: the buoyed
    #: weight of everything below it minus the WOB (the hook load at node 0, the bit's
    #: buoyed weight minus the WOB at node N) [N]
    static_tension_n: np.ndarray
    #: (N + 1,) each node's share of the wall's normal force, ∫ w_n over its half elements [N]
    wall_normal_n: np.ndarray
    #: (N + 1,) the lever arm of that force at each node: the contact radius of the
    #: elements beside it, weighted by their shares of the force [m]
    node_contact_radius_m: np.ndarray

    @property
    def n_elements(self) -> int:
        return self.mesh.n_elements

    @property
    def element_lengths_m(self) -> np.ndarray:
        """(N,) element lengths [m]."""
        return self.mesh.element_lengths_m

    @property
    def node_depth_m(self) -> np.ndarray:
        """(N + 1,) measured depth of each node below the top drive [m]."""
        return self.mesh.node_depth_m

    @property
    def element_outer_radius_m(self) -> np.ndarray:
        """(N,) the radius that touches the wall: the tool joints' where there are any [m]."""
        return self.mesh.contact_radius_m

    @property
    def element_buoyed_weight_n_m(self) -> np.ndarray:
        """(N,) buoyed weight per metre, tool joints' steel spread over their spacing [N/m]."""
        s = self.params.string
        buoyancy = 1.0 - self.params.well.mud_density_kg_m3 / self.mesh.density_kg_m3
        return self.mesh.steel_per_length_kg_m * s.gravity_m_s2 * buoyancy

    @property
    def n_axial(self) -> int:
        return self.axial.mass.size

    @property
    def n_torsion(self) -> int:
        return self.torsion.mass.size


def _field_matrices(
    inertia_per_length: np.ndarray, rigidity: np.ndarray, lengths_m: np.ndarray, lumped: bool
) -> tuple[Tridiagonal, Tridiagonal]:
    mass_e = element_masses(inertia_per_length, lengths_m, lumped)
    stiff_e = element_stiffnesses(rigidity, lengths_m)
    return assemble_tridiagonal(mass_e), assemble_tridiagonal(stiff_e)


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
    coefficient_per_m: np.ndarray, lengths_m: np.ndarray, lumped: bool
) -> Tridiagonal | None:
    """The damping matrix of a distributed drag ``c v`` per metre (``c`` in N s/m per m).

    ``c`` per element (each its section's). Its weak form is the mass matrix's with ``c`` in
    place of ``ρA``: consistent (or
    lumped) like the mass, so a uniform speed feels ``c L`` in all.
    """
    if not np.any(coefficient_per_m):
        return None
    return assemble_tridiagonal(element_masses(coefficient_per_m, lengths_m, lumped))


def assemble(params: ModelParams) -> StringAssembly:
    """Assemble both fields for ``params`` and solve the static configuration (model.md §4–5)."""
    s = params.string
    mesh = build_mesh(s)
    n = mesh.n_elements
    h = mesh.element_lengths_m
    lumped = s.mass_matrix == "lumped"
    rho_a, rho_j = mesh.mass_per_length_kg_m, mesh.inertia_per_length_kg_m

    mass_a, stiff_a = _field_matrices(rho_a, mesh.axial_rigidity_n, h, lumped)
    mass_t, stiff_t = _field_matrices(rho_j, mesh.torsional_rigidity_n_m2, h, lumped)
    if mesh.joint_mass_kg.size:  # lumped tool joints: point bodies on the nodes
        mass_a = Tridiagonal(mass_a.diag + mesh.node_mass_kg, mass_a.off)
        mass_t = Tridiagonal(mass_t.diag + mesh.node_inertia_kg_m2, mass_t.off)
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

    sections = s.resolved_sections()
    drag_a = np.array([float(sections[k].viscous_damping_axial or 0.0)
                       for k in mesh.section_of_element])  # fmt: skip
    drag_t = np.array([float(sections[k].viscous_damping_torsional or 0.0)
                       for k in mesh.section_of_element])  # fmt: skip
    viscous_a = _viscous_damping(drag_a, h, lumped)
    viscous_t = _viscous_damping(drag_t, h, lumped)
    # The fastest decay the drag gives a mode: on the element with the most drag per inertia.
    rate_a = float(np.max(drag_a / rho_a))
    rate_t = float(np.max(drag_t / rho_j))

    # Buoyancy in the effective-tension (pressure-area) form: the mud takes ρ_mud A g off
    # every metre's weight, and a steel bit loses the same share of its weight.
    mud = params.well.mud_density_kg_m3
    g = s.gravity_m_s2
    wob = params.rock.wob_n if params.bit.on_bottom else 0.0
    path = WellPath.of(params, mesh.node_depth_m)
    cos_mid = np.cos(path.element_inclination_rad)
    cos_bit = float(np.cos(path.bit_inclination_rad))
    gravity = np.zeros(n + 1)
    w = rho_a * g * (1.0 - mud / mesh.density_kg_m3)
    w_axial = w * cos_mid  # only the axial part of the weight loads the bar
    load = w_axial * h / 2.0  # the consistent nodal load of a uniform weight, on each node
    gravity[:-1] += load
    gravity[1:] += load
    joint_weight = mesh.joint_mass_kg * g * (1.0 - mud / mesh.joint_density_kg_m3)
    if joint_weight.size:
        joint_weight = joint_weight * np.cos(path.element_inclination_rad[mesh.joint_element])
        gravity += mesh.on_nodes(joint_weight)
    bit_weight = params.bit.mass_kg * g * (1.0 - mud / s.density_kg_m3) * cos_bit
    gravity[-1] += bit_weight  # the top drive's weight is the derrick's
    displacement = static_displacement(stiff_a, gravity, wob)
    if params.well.inclined:
        body = float(np.sum(w_axial * h))
    else:  # Σ per section of w L (one section: exactly w L, as a uniform pipe always had it)
        first = mesh.boundary_nodes[:-1]
        section_lengths = [p.length_m for p in s.resolved_sections()]
        body = sum(float(w[e]) * length for e, length in zip(first, section_lengths, strict=True))
    weight = body + float(np.sum(joint_weight)) + bit_weight

    # Effective tension at each node: the (axial) weight below it, less the WOB.
    below = np.concatenate([np.cumsum((w_axial * h)[::-1])[::-1], [0.0]])
    if joint_weight.size:
        below += np.array([joint_weight[mesh.joint_depth_m > x].sum() for x in mesh.node_depth_m])
    tension = below + bit_weight - wob

    normal = np.zeros(n + 1)
    lever = np.zeros(n + 1)
    if params.well.friction:
        weight_per_length = mesh.steel_per_length_kg_m * g * (1.0 - mud / mesh.density_kg_m3)
        per_length = wall_normal_per_length(params, weight_per_length, tension, path)
        for share in (slice(0, -1), slice(1, None)):
            normal[share] += per_length * h / 2.0
            lever[share] += per_length * mesh.contact_radius_m * h / 2.0
    widest = np.r_[
        mesh.contact_radius_m[0],
        np.maximum(mesh.contact_radius_m[:-1], mesh.contact_radius_m[1:]),
        mesh.contact_radius_m[-1],
    ]
    node_radius = np.where(normal > 0.0, lever / np.where(normal > 0.0, normal, 1.0), widest)

    return StringAssembly(
        params=params,
        element_length_m=float(np.max(h)),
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
        mesh=mesh,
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
