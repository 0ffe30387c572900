"""The mesh of a string of sections: element lengths and properties per element (model.md §12).

Every section boundary is a node. ``string.n_elements`` elements in all are shared out
so that the longest element is as short as the boundaries allow (each section at least
one), or ``string.element_length_m`` gives each section the fewest equal elements no
longer than that. Within a section the elements are equal.

Tool joints (``string.tool_joints``):

- ``smeared`` (default): each joint's extra steel (its upset's area and polar moment
  beyond the pipe body's, over the upset's length) is spread over the joint spacing, as
  extra mass and polar inertia per metre; the stiffness stays the pipe body's;
- ``lumped``: the same extra mass and inertia as point bodies at the joints
  (``round(L / spacing)`` joints, the first half a spacing below the section's top),
  each shared between the two nodes of its element by the linear shape functions.

Both carry the same total steel, so the string's weight and inertia do not depend on
the choice.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from pipeline.model.parameters import StringParams
from pipeline.model.sections import Section, element_counts


@dataclass(frozen=True)
class SectionProperties:
    """One section's properties per metre, tool joints smeared or not (see the module notes)."""

    section: Section  #: with the material filled in
    mass_per_length_kg_m: float  #: ρA, with smeared joints [kg/m]
    inertia_per_length_kg_m: float  #: ρJ, with smeared joints [kg m]
    axial_rigidity_n: float  #: EA of the pipe body [N]
    torsional_rigidity_n_m2: float  #: GJ of the pipe body [N m²]
    contact_radius_m: float  #: the outermost radius: the joints' where there are joints [m]
    joint_mass_kg: float  #: extra mass of one joint (0: no joints) [kg]
    joint_inertia_kg_m2: float  #: extra polar inertia of one joint [kg m²]
    joint_depths_m: tuple[float, ...]  #: joints' positions below the section's top [m]
    #: the joints' extra mass per metre when smeared (0 without joints) [kg/m]
    joint_mass_per_length_kg_m: float = 0.0
    joint_inertia_per_length_kg_m: float = 0.0


def section_properties(string: StringParams) -> tuple[SectionProperties, ...]:
    """Per-metre properties of each section of ``string``, joints as ``string.tool_joints``."""
    smeared = string.tool_joints == "smeared"
    out = []
    for sec in string.resolved_sections():
        rho = float(sec.density_kg_m3)  # type: ignore[arg-type]
        rho_a, rho_j = rho * sec.area_m2, rho * sec.polar_moment_m4
        tj = sec.tool_joint
        joint_m = joint_i = extra_m = extra_i = 0.0
        depths: tuple[float, ...] = ()
        radius = sec.outer_radius_m
        if tj is not None:
            joint_area = math.pi * (tj.outer_radius_m**2 - tj.inner_radius_m**2)
            joint_polar = 0.5 * math.pi * (tj.outer_radius_m**4 - tj.inner_radius_m**4)
            extra_m = rho * (joint_area - sec.area_m2) * tj.length_m / tj.spacing_m
            extra_i = rho * (joint_polar - sec.polar_moment_m4) * tj.length_m / tj.spacing_m
            n_joints = max(1, round(sec.length_m / tj.spacing_m))
            # The same total as smeared: extra per metre times the section's length.
            joint_m, joint_i = extra_m * sec.length_m / n_joints, extra_i * sec.length_m / n_joints
            pitch = sec.length_m / n_joints
            depths = tuple((k + 0.5) * pitch for k in range(n_joints))
            radius = max(radius, tj.outer_radius_m)
        out.append(
            SectionProperties(
                section=sec,
                mass_per_length_kg_m=rho_a + extra_m if smeared else rho_a,
                inertia_per_length_kg_m=rho_j + extra_i if smeared else rho_j,
                axial_rigidity_n=float(sec.youngs_modulus_pa) * sec.area_m2,  # type: ignore[arg-type]
                torsional_rigidity_n_m2=float(sec.shear_modulus_pa) * sec.polar_moment_m4,  # type: ignore[arg-type]
                contact_radius_m=radius,
                joint_mass_kg=0.0 if smeared else joint_m,
                joint_inertia_kg_m2=0.0 if smeared else joint_i,
                joint_depths_m=() if smeared else depths,
                joint_mass_per_length_kg_m=extra_m,
                joint_inertia_per_length_kg_m=extra_i,
            )
        )
    return tuple(out)


@dataclass(frozen=True)
class Mesh:
    """Per-element (N,) and per-node (N + 1,) arrays of the string's mesh, node 0 at the top."""

    element_lengths_m: np.ndarray  #: (N,) [m]
    node_depth_m: np.ndarray  #: (N + 1,) measured depth of each node [m]
    section_of_element: np.ndarray  #: (N,) index into the sections
    boundary_nodes: np.ndarray  #: (S + 1,) node index of each section boundary
    mass_per_length_kg_m: np.ndarray  #: (N,) ρA with smeared joints [kg/m]
    inertia_per_length_kg_m: np.ndarray  #: (N,) ρJ with smeared joints [kg m]
    axial_rigidity_n: np.ndarray  #: (N,) EA [N]
    torsional_rigidity_n_m2: np.ndarray  #: (N,) GJ [N m²]
    density_kg_m3: np.ndarray  #: (N,) steel density, for buoyancy [kg/m³]
    contact_radius_m: np.ndarray  #: (N,) outer radius touching the wall [m]
    #: (N,) the steel's mass per metre with the joints always smeared (weights, friction)
    steel_per_length_kg_m: np.ndarray
    node_mass_kg: np.ndarray  #: (N + 1,) lumped joints' mass on each node [kg]
    node_inertia_kg_m2: np.ndarray  #: (N + 1,) lumped joints' polar inertia [kg m²]
    joint_depth_m: np.ndarray  #: (J,) lumped joints' measured depths [m]
    joint_mass_kg: np.ndarray  #: (J,) their extra masses [kg]
    joint_density_kg_m3: np.ndarray  #: (J,) their steel's density [kg/m³]
    joint_element: np.ndarray  #: (J,) the element each lumped joint lies in
    joint_share: np.ndarray  #: (J,) the share ξ of it on the element's lower node [-]

    def on_nodes(self, per_joint: np.ndarray) -> np.ndarray:
        """(N + 1,) a quantity of each lumped joint shared onto the nodes (shape functions)."""
        out = np.zeros(self.node_depth_m.size)
        np.add.at(out, self.joint_element, (1.0 - self.joint_share) * per_joint)
        np.add.at(out, self.joint_element + 1, self.joint_share * per_joint)
        return out

    @property
    def n_elements(self) -> int:
        return int(self.element_lengths_m.size)


def build_mesh(string: StringParams) -> Mesh:
    """The mesh of ``string`` (see the module notes)."""
    props = section_properties(string)
    counts = element_counts([p.section.length_m for p in props], string.n_elements,
                            string.element_length_m)  # fmt: skip
    n = sum(counts)
    lengths = np.concatenate(
        [np.full(c, p.section.length_m / c) for c, p in zip(counts, props, strict=True)]
    )
    which = np.repeat(np.arange(len(props)), counts)
    boundaries = np.concatenate([[0], np.cumsum(counts)])
    depth = np.zeros(n + 1)
    # Section tops exactly at the sums of the section lengths; equal steps in between.
    tops = np.concatenate([[0.0], np.cumsum([p.section.length_m for p in props])])
    for k, c in enumerate(counts):
        depth[boundaries[k] : boundaries[k + 1] + 1] = np.linspace(tops[k], tops[k + 1], c + 1)

    def per_element(attribute: str) -> np.ndarray:
        return np.array([getattr(props[k], attribute) for k in which], dtype=float)

    joint_depths, joint_masses, joint_inertias, joint_density = [], [], [], []
    joint_element, joint_share = [], []
    for k, p in enumerate(props):
        for local in p.joint_depths_m:
            x = tops[k] + local
            first, last = int(boundaries[k]), int(boundaries[k + 1])
            e = min(first + int(np.searchsorted(depth[first : last + 1], x, side="right")) - 1,
                    last - 1)  # fmt: skip
            joint_element.append(e)
            joint_share.append((x - depth[e]) / (depth[e + 1] - depth[e]))
            joint_depths.append(x)
            joint_masses.append(p.joint_mass_kg)
            joint_inertias.append(p.joint_inertia_kg_m2)
            joint_density.append(float(p.section.density_kg_m3))  # type: ignore[arg-type]
    rho = np.array([float(props[k].section.density_kg_m3) for k in which])  # type: ignore[arg-type]
    steel = np.array(
        [props[k].section.area_m2 * float(props[k].section.density_kg_m3)  # type: ignore[arg-type]
         + props[k].joint_mass_per_length_kg_m for k in which]
    )  # fmt: skip
    mesh = Mesh(
        element_lengths_m=lengths,
        node_depth_m=depth,
        section_of_element=which,
        boundary_nodes=boundaries,
        mass_per_length_kg_m=per_element("mass_per_length_kg_m"),
        inertia_per_length_kg_m=per_element("inertia_per_length_kg_m"),
        axial_rigidity_n=per_element("axial_rigidity_n"),
        torsional_rigidity_n_m2=per_element("torsional_rigidity_n_m2"),
        density_kg_m3=rho,
        contact_radius_m=per_element("contact_radius_m"),
        steel_per_length_kg_m=steel,
        node_mass_kg=np.zeros(n + 1),
        node_inertia_kg_m2=np.zeros(n + 1),
        joint_depth_m=np.array(joint_depths),
        joint_mass_kg=np.array(joint_masses),
        joint_density_kg_m3=np.array(joint_density),
        joint_element=np.array(joint_element, dtype=np.int64),
        joint_share=np.array(joint_share),
    )
    if not joint_masses:
        return mesh
    return dataclasses.replace(
        mesh,
        node_mass_kg=mesh.on_nodes(mesh.joint_mass_kg),
        node_inertia_kg_m2=mesh.on_nodes(np.array(joint_inertias)),
    )
