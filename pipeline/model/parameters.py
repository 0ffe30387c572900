"""Model parameters: one frozen dataclass per group, the reference operating point as defaults.

Every parameter has one dotted name, ``group.field`` (``rock.wob_kn``), used in
Python, YAML, on the command line and as a Parquet column. Every field is declared
with :func:`declare` as its metadata: a one-line meaning, its unit and the values it
accepts (``pipeline params`` prints them; ``__post_init__`` checks them). User units
(RPM, kN) appear only in the names that say so, and the ``*_rad_s`` / ``*_n``
properties give the SI value. A parameter added later is declared with
``declare(..., added=True)`` (or ``ADDED`` merged in): see :data:`ADDED`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pipeline.errors import ParameterError
from pipeline.model.methods import EXPLICIT_FAST_METHODS, FAST_METHODS, SCIPY_METHODS

# Re-exported (``X as X``): the study room may import this module only.
from pipeline.model.sections import SECTION_KEYS as SECTION_KEYS
from pipeline.model.sections import TOOL_JOINT_KEYS as TOOL_JOINT_KEYS
from pipeline.model.sections import Section as Section
from pipeline.model.sections import ToolJoint as ToolJoint
from pipeline.model.sections import element_counts, parse_sections
from pipeline.model.sections import sections_data as sections_data

#: Bumped whenever a change alters simulated numbers; part of every run id.
MODEL_VERSION = "1"

#: Unit conversions the model and its readers share (one owner each).
RPM_TO_RAD_S = math.pi / 30.0
RAD_S_TO_RPM = 30.0 / math.pi
SECONDS_PER_HOUR = 3600.0

#: What a parameter's field metadata may say (:func:`declare` writes it).
_DECLARED_KEYS = ("meaning", "unit", "allowed", "added")

#: Allowed-value texts of the common ranges (what ``pipeline params`` prints).
ANY_NUMBER = "any number"
AT_LEAST_0 = "≥ 0"
ABOVE_0 = "> 0"
AT_LEAST_1 = "≥ 1"


def declare(
    meaning: str, unit: str = "–", allowed: str = AT_LEAST_0, *, added: bool = False
) -> Mapping[str, object]:
    """A parameter's field metadata: what it means, its unit and the values it accepts.

    ``meaning`` is one line an engineer understands without the code; ``unit`` the
    unit of the value as written (``kN``, ``RPM``; ``–`` dimensionless); ``allowed``
    the range ``__post_init__`` checks, in words (the choices of a ``str`` parameter
    come from :data:`CHOICES`). ``added=True`` marks a parameter added after run ids were
    first published: at its default it is left out of the run id (see :data:`ADDED`).
    """
    return {"meaning": meaning, "unit": unit, "allowed": allowed, "added": added}


#: Field metadata of a parameter added after run ids were first published
#: (``x: float = field(default=0.0, metadata=ADDED)``): at its default it is left out of
#: the run id, so every run of an earlier model keeps its id and its stored results.
#: Merged with a declaration: ``metadata={**declare("…", "kg/m³"), **ADDED}`` or
#: ``metadata=declare("…", "kg/m³", added=True)``.
ADDED: Mapping[str, bool] = {"added": True}


def _p(default: Any, meaning: str, unit: str = "–", allowed: str = AT_LEAST_0) -> Any:
    """A declared field (see :func:`declare`) with its default."""
    return field(default=default, metadata=declare(meaning, unit, allowed))


CHOICES: dict[str, tuple[str, ...]] = {
    "string.mass_matrix": ("consistent", "lumped"),
    "string.tool_joints": ("smeared", "lumped"),
    "string.damping_model": ("rayleigh", "stiffness"),
    "top_drive.controller": ("pi", "impedance", "softspeed", "prescribed"),
    "top_drive.axial": ("hook_load", "feed"),
    "bit.contact": ("locked", "unilateral"),
    "bit.law": ("tucker_wang", "rgd"),
    "rock.rop_law": ("linear", "regularized"),
    "simulation.method": ("default", *FAST_METHODS, *SCIPY_METHODS),
    "simulation.start": ("default", "steady"),
    "metrics.window": ("fixed", "auto"),
    "well.normal_force": ("soft_string", "weight"),
}


#: The unit each numeric parameter is in, spelled for the units library that converts a
#: value given with a unit (``30 klbf``) at the edges (``pipeline.study.units``): by the
#: parameter's name where its suffix does not say, else by the suffix (first match).
UNITS_BY_NAME: dict[str, str] = {
    "top_drive.kp": "N*m*s/rad",
    "top_drive.ki": "N*m/rad",
    "top_drive.kd": "N*s/m",
    "rock.a1_m_s": "m/s",
    "rock.a2_m_n_s": "m/(N*s)",
    "rock.a3_m_rad": "m/rad",
    "rock.a4_n_rad": "N*rad",
    "string.viscous_damping_axial": "N*s/m**2",
    "string.viscous_damping_torsional": "N*m*s/rad/m",
}
UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_kg_m3", "kg/m**3"), ("_kg_m2", "kg*m**2"), ("_m_s2", "m/s**2"), ("_rad_s", "rad/s"),
    ("_m_s", "m/s"), ("_n_m", "N*m"), ("_knm", "kN*m"), ("_kn", "kN"), ("_mm", "mm"),
    ("_kg", "kg"), ("_rpm", "rpm"), ("_pa", "Pa"), ("_s", "s"), ("_m", "m"), ("_n", "N"),
)  # fmt: skip


def parameter_unit(name: str) -> str | None:
    """The unit of a dotted parameter (or a section key such as ``od_mm``); None: a pure
    number, a count or a choice, which takes no unit."""
    if name in UNITS_BY_NAME:
        return UNITS_BY_NAME[name]
    spec = PARAMETERS.get(name)
    if spec is not None and spec.type is not float:
        return None
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return None


def _name(group: str, field_name: str) -> str:
    return f"{group}.{field_name}"


#: Most elements a string may have: 10-cm elements over 10 km (a run's state and its
#: matrices grow with it; beyond, one run would not fit in memory).
MAX_ELEMENTS = 100_000
#: Largest weight on bit [kN]: far beyond any rig (about 1 000 t), and well below where
#: the bit-rock law's products overflow.
MAX_WOB_KN = 1e4


def _require(condition: bool, name: str, allowed: str, value: object) -> None:
    if not condition:
        raise ParameterError(f"`{name}` must be {allowed}, got {value!r}")


def _positive(group: str, obj: object, *field_names: str) -> None:
    for f in field_names:
        value = getattr(obj, f)
        _require(math.isfinite(value) and value > 0, _name(group, f), "a finite number > 0", value)


def _non_negative(group: str, obj: object, *field_names: str) -> None:
    for f in field_names:
        value = getattr(obj, f)
        _require(
            math.isfinite(value) and value >= 0, _name(group, f), "a finite number >= 0", value
        )


def _finite(group: str, obj: object, *field_names: str) -> None:
    for f in field_names:
        value = getattr(obj, f)
        _require(math.isfinite(value), _name(group, f), "a finite number", value)


def _choice(group: str, obj: object, field_name: str) -> None:
    name = _name(group, field_name)
    value = getattr(obj, field_name)
    _require(value in CHOICES[name], name, "one of " + ", ".join(CHOICES[name]), value)


@dataclass(frozen=True)
class StringParams:
    """The drill pipe: a hollow steel tube hanging from the top drive."""

    length_m: float = field(
        default=3000.0,
        metadata=declare("length of the drill string from the top drive to the bit", "m", ABOVE_0),
    )
    outer_radius_m: float = field(
        default=0.0635, metadata=declare("outer radius of the drill pipe", "m", ABOVE_0)
    )
    inner_radius_m: float = field(
        default=0.0543,
        metadata=declare(
            "inner radius of the drill pipe (its bore)", "m", "≥ 0 and < string.outer_radius_m"
        ),
    )
    density_kg_m3: float = field(
        default=8010.0, metadata=declare("density of the pipe's steel", "kg/m³", ABOVE_0)
    )
    youngs_modulus_pa: float = field(
        default=207.0e9,
        metadata=declare(
            "Young's modulus of the steel: sets the axial stiffness and wave speed", "Pa", ABOVE_0
        ),
    )
    shear_modulus_pa: float = field(
        default=79.6e9,
        metadata=declare(
            "shear modulus of the steel: sets the torsional stiffness and wave speed", "Pa", ABOVE_0
        ),
    )
    gravity_m_s2: float = field(
        default=9.81,
        metadata=declare(
            "gravitational acceleration stretching the hanging string (0: no static stretch)",
            "m/s²",
        ),
    )
    n_elements: int = field(
        default=7,
        metadata=declare(
            "finite elements along the string, for both the axial and the torsional motion",
            "–",
            AT_LEAST_1,
        ),
    )
    mass_matrix: str = field(
        default="consistent",
        metadata=declare(
            "element mass matrix: consistent (from the shape functions) or lumped at the nodes"
        ),
    )
    damping_model: str = field(
        default="rayleigh",
        metadata=declare(
            "structural damping: Rayleigh (mass and stiffness) or proportional to stiffness only"
        ),
    )
    damping_ratio: float = field(
        default=0.0,
        metadata=declare(
            "structural damping ratio ζ on the first flexible mode(s) of each block", "–", "[0, 1)"
        ),
    )
    viscous_damping_axial: float = field(
        default=0.0,
        metadata=declare(
            "distributed viscous damping of the axial motion (the mud's drag), per metre of pipe",
            "N·s/m per m",
            added=True,
        ),
    )
    viscous_damping_torsional: float = field(
        default=0.0,
        metadata=declare(
            "distributed viscous damping of the rotation, per metre of pipe",
            "N·m·s/rad per m",
            added=True,
        ),
    )
    sections: tuple[Section, ...] = field(
        default=(),
        metadata=declare(
            "the string top to bottom (drill pipe, heavy-weight pipe, collars), each with name, "
            "length_m, od_mm, id_mm and optional tool_joint; empty: one uniform pipe",
            "–",
            "a list of sections (docs/model.md §12)",
            added=True,
        ),
    )
    element_length_m: float = field(
        default=0.0,
        metadata=declare(
            "target element length: each section gets elements no longer than this "
            "(0: string.n_elements elements in all)",
            "m",
            added=True,
        ),
    )
    tool_joints: str = field(
        default="smeared",
        metadata=declare(
            "tool joints: smeared over their spacing, or lumped as point bodies at the nodes",
            added=True,
        ),
    )

    def __post_init__(self) -> None:
        g = "string"
        _positive(g, self, "length_m", "outer_radius_m", "density_kg_m3")
        _positive(g, self, "youngs_modulus_pa", "shear_modulus_pa")
        _non_negative(g, self, "inner_radius_m", "gravity_m_s2", "element_length_m")
        _non_negative(g, self, "viscous_damping_axial", "viscous_damping_torsional")
        _choice(g, self, "tool_joints")
        _require(
            isinstance(self.sections, tuple) and all(isinstance(s, Section) for s in self.sections),
            "string.sections",
            "a list of sections",
            self.sections,
        )
        if self.sections:
            total = math.fsum(sec.length_m for sec in self.sections)
            _require(
                abs(self.length_m - total) <= 1e-9 * total,
                "string.length_m",
                f"the sum of string.sections' lengths ({total:g}) or left out",
                self.length_m,
            )
            if self.element_length_m == 0.0:
                _require(
                    isinstance(self.n_elements, int) and self.n_elements >= len(self.sections),
                    "string.n_elements",
                    f"at least the number of string.sections ({len(self.sections)}): every "
                    "section has an element",
                    self.n_elements,
                )
        _require(
            self.inner_radius_m < self.outer_radius_m,
            "string.inner_radius_m",
            f"smaller than string.outer_radius_m ({self.outer_radius_m})",
            self.inner_radius_m,
        )
        _require(
            isinstance(self.n_elements, int) and 1 <= self.n_elements <= MAX_ELEMENTS,
            "string.n_elements",
            f"an integer >= 1 and at most {MAX_ELEMENTS}",
            self.n_elements,
        )
        _require(
            math.isfinite(self.damping_ratio) and 0 <= self.damping_ratio < 1,
            "string.damping_ratio",
            "a number in [0, 1)",
            self.damping_ratio,
        )
        _choice(g, self, "mass_matrix")
        _choice(g, self, "damping_model")

    @property
    def area_m2(self) -> float:
        return math.pi * (self.outer_radius_m**2 - self.inner_radius_m**2)

    @property
    def polar_moment_m4(self) -> float:
        return 0.5 * math.pi * (self.outer_radius_m**4 - self.inner_radius_m**4)

    def resolved_sections(self) -> tuple[Section, ...]:
        """The sections with every material property filled in; without ``sections`` the
        uniform pipe as one section."""
        if not self.sections:
            return (
                Section(
                    "pipe",
                    self.length_m,
                    self.outer_radius_m,
                    self.inner_radius_m,
                    self.density_kg_m3,
                    self.youngs_modulus_pa,
                    self.shear_modulus_pa,
                    viscous_damping_axial=self.viscous_damping_axial,
                    viscous_damping_torsional=self.viscous_damping_torsional,
                ),
            )
        return tuple(
            dataclasses.replace(
                s,
                density_kg_m3=s.density_kg_m3 or self.density_kg_m3,
                youngs_modulus_pa=s.youngs_modulus_pa or self.youngs_modulus_pa,
                shear_modulus_pa=s.shear_modulus_pa or self.shear_modulus_pa,
                viscous_damping_axial=(
                    self.viscous_damping_axial
                    if s.viscous_damping_axial is None
                    else s.viscous_damping_axial
                ),
                viscous_damping_torsional=(
                    self.viscous_damping_torsional
                    if s.viscous_damping_torsional is None
                    else s.viscous_damping_torsional
                ),
            )
            for s in self.sections
        )

    @property
    def top_section(self) -> Section:
        """The section at the top drive (the pipe whose impedance the controllers see)."""
        return self.resolved_sections()[0]

    @property
    def element_count(self) -> int:
        """The mesh's number of elements: ``n_elements``, or as ``element_length_m`` sets it."""
        lengths = [s.length_m for s in self.resolved_sections()]
        return sum(element_counts(lengths, self.n_elements, self.element_length_m))


@dataclass(frozen=True)
class TopDriveParams:
    """Top drive: a rigid body with a PI speed controller and axial velocity feedback.

    ``controller`` picks the speed controller's gains (``pipeline.model.controllers``):
    ``pi`` uses ``kp`` and ``ki``; ``impedance`` and ``softspeed`` derive them from
    the string's properties (``impedance`` keeps ``ki``).
    """

    mass_kg: float = field(
        default=50_800.0,
        metadata=declare(
            "mass of the top drive and hook, moving axially with the top of the string",
            "kg",
            ABOVE_0,
        ),
    )
    inertia_kg_m2: float = field(
        default=500.0, metadata=declare("rotary inertia of the top drive", "kg·m²", ABOVE_0)
    )
    target_rpm: float = field(
        default=100.0,
        metadata=declare(
            "rotary speed the top drive's controller holds (the set point)", "RPM", ABOVE_0
        ),
    )
    kp: float = field(default=200.0, metadata=declare("proportional gain", "N·m·s/rad"))
    ki: float = field(default=100.0, metadata=declare("integral gain", "N·m/rad"))
    kd: float = field(default=0.0, metadata=declare("axial direct velocity feedback gain", "N·s/m"))
    controller: str = field(
        default="pi",
        metadata=declare(
            "speed controller: pi (kp, ki as given), impedance or softspeed (gains from the string)"
        ),
    )
    axial: str = field(
        default="hook_load",
        metadata=declare(
            "the top's axial boundary: hook_load (free, held by the hook load) or feed "
            "(it moves down at feed_rate_m_h; the hook force is what that motion takes)",
            added=True,
        ),
    )
    feed_rate_m_h: float = field(
        default=30.0,
        metadata=declare(
            "prescribed downward speed of the top under axial = feed", "m/h", added=True
        ),
    )

    def __post_init__(self) -> None:
        _positive("top_drive", self, "mass_kg", "inertia_kg_m2", "target_rpm")
        _non_negative("top_drive", self, "kp", "ki", "kd", "feed_rate_m_h")
        _choice("top_drive", self, "controller")
        _choice("top_drive", self, "axial")

    @property
    def prescribed(self) -> bool:
        """True when the top's rotation is prescribed at the target speed."""
        return self.controller == "prescribed"

    @property
    def feed(self) -> bool:
        """True when the top's axial motion is prescribed (``axial = feed``)."""
        return self.axial == "feed"

    @property
    def feed_rate_m_s(self) -> float:
        return self.feed_rate_m_h / 3600.0

    @property
    def target_rad_s(self) -> float:
        return self.target_rpm * RPM_TO_RAD_S


@dataclass(frozen=True)
class BitParams:
    """The bit: a rigid body at the bottom of the string."""

    mass_kg: float = field(
        default=5_000.0,
        metadata=declare(
            "mass of the bit and bottom-hole assembly, a rigid body at the string's end",
            "kg",
            ABOVE_0,
        ),
    )
    inertia_kg_m2: float = field(
        default=394.0,
        metadata=declare("rotary inertia of the bit and bottom-hole assembly", "kg·m²", ABOVE_0),
    )
    diameter_m: float = field(
        default=0.2159,
        metadata=declare("hole diameter, for the mechanical specific energy", "m", ABOVE_0),
    )
    contact: str = field(
        default="locked",
        metadata=declare(
            "bit–rock contact: locked (the bit may pull on the rock) or unilateral (lift-off)"
        ),
    )
    restitution: float = field(
        default=0.0,
        metadata=declare(
            "coefficient of restitution at touch-down under unilateral contact (0: plastic)",
            "–",
            "[0, 1]",
        ),
    )
    law: str = field(
        default="tucker_wang",
        metadata=declare(
            "bit–rock law: tucker_wang (the ROP correlation) or rgd (Richard–Germay–Detournay "
            "cutting and wear-flat contact with the blade delay)",
            added=True,
        ),
    )
    blades: int = field(
        default=4,
        metadata=declare("RGD: number of blades n of the bit", "–", AT_LEAST_1, added=True),
    )
    wear_flat_m: float = field(
        default=0.011, metadata=declare("RGD: wear-flat length l of the blades", "m", added=True)
    )
    friction: float = field(
        default=0.6,
        metadata=declare("RGD: friction coefficient μ under the wear flats", added=True),
    )
    geometry: float = field(
        default=1.0,
        metadata=declare("RGD: bit geometry number γ of the friction torque", added=True),
    )
    rgd_axial_speed_m_s: float = field(
        default=1e-4,
        metadata=declare(
            "RGD: axial speed scale below which the wear-flat contact force is regularized",
            "m/s",
            ABOVE_0,
            added=True,
        ),
    )
    rgd_angular_speed_rad_s: float = field(
        default=0.1,
        metadata=declare(
            "RGD: angular speed scale below which the bit torque is regularized",
            "rad/s",
            ABOVE_0,
            added=True,
        ),
    )
    on_bottom: bool = field(
        default=True,
        metadata=declare(
            "false: the bit turns off bottom (no weight, torque or penetration at the bit)",
            "–",
            "true | false",
            added=True,
        ),
    )

    def __post_init__(self) -> None:
        _positive("bit", self, "mass_kg", "inertia_kg_m2", "diameter_m")
        _choice("bit", self, "contact")
        _choice("bit", self, "law")
        _require(
            isinstance(self.blades, int) and self.blades >= 1,
            "bit.blades",
            "an integer >= 1",
            self.blades,
        )
        _non_negative("bit", self, "wear_flat_m", "friction", "geometry")
        _positive("bit", self, "rgd_axial_speed_m_s", "rgd_angular_speed_rad_s")
        _require(
            self.on_bottom or self.contact == "locked",
            "bit.on_bottom",
            "true with bit.contact = unilateral (off bottom the bit's axial dof stays held)",
            self.on_bottom,
        )
        _require(
            math.isfinite(self.restitution) and 0.0 <= self.restitution <= 1.0,
            "bit.restitution",
            "a number in [0, 1]",
            self.restitution,
        )

    @property
    def unilateral(self) -> bool:
        """True when the bit may leave the rock (``contact = "unilateral"``)."""
        return self.contact == "unilateral"

    @property
    def rgd(self) -> bool:
        """True under the RGD bit–rock law (``law = "rgd"``)."""
        return self.law == "rgd"

    @property
    def radius_m(self) -> float:
        """Bit radius a [m]."""
        return 0.5 * self.diameter_m

    @property
    def free_axial(self) -> bool:
        """True when the state carries the bit's axial dof (unilateral contact or RGD)."""
        return self.unilateral or self.rgd


@dataclass(frozen=True)
class RockParams:
    """Bit-rock law of Tucker & Wang (2003), regularized at zero bit speed."""

    wob_kn: float = field(default=120.0, metadata=declare("target (static) weight on bit", "kN"))
    eps_rad_s: float = field(
        default=2.0,
        metadata=declare(
            "regularization speed ε: below it the torque on bit falls smoothly to 0",
            "rad/s",
            ABOVE_0,
        ),
    )
    rop_law: str = field(
        default="linear",
        metadata=declare(
            "rate-of-penetration law: linear in WOB and bit speed, or regularized (0 at rest)"
        ),
    )
    a1_m_s: float = field(
        default=3.429e-3,
        metadata=declare(
            "a1 of the bit–rock law ROP = −a1 + a2·WOB + a3·Ω: the ROP lost at zero WOB", "m/s"
        ),
    )
    a2_m_n_s: float = field(
        default=5.672e-8,
        metadata=declare("a2 of the bit–rock law: ROP gained per newton of WOB", "m/(N·s)"),
    )
    a3_m_rad: float = field(
        default=1.374e-4,
        metadata=declare(
            "a3 of the bit–rock law: ROP gained per rad/s of bit speed (depth per radian)", "m/rad"
        ),
    )
    a4_n_rad: float = field(
        default=9.537e6,
        metadata=declare(
            "a4 of the bit–rock law TOB = a4·DOC + a5: torque on bit per depth of cut per radian",
            "N/rad",
        ),
    )
    a5_n_m: float = field(
        default=1.475e3,
        metadata=declare(
            "a5 of the bit–rock law: torque on bit at zero depth of cut (friction of the bit)",
            "N·m",
        ),
    )
    intrinsic_energy_pa: float = field(
        default=60e6,
        metadata=declare(
            "RGD: intrinsic specific energy ε of the rock (cutting work per volume)",
            "Pa",
            ABOVE_0,
            added=True,
        ),
    )
    cutting_inclination: float = field(
        default=0.6,
        metadata=declare(
            "RGD: cutting-force inclination ζ (axial over tangential cutting force)", added=True
        ),
    )
    contact_stress_pa: float = field(
        default=60e6,
        metadata=declare("RGD: contact stress σ under the wear flats", "Pa", added=True),
    )

    def __post_init__(self) -> None:
        _non_negative("rock", self, "wob_kn", "a1_m_s", "a2_m_n_s", "a3_m_rad", "a4_n_rad")
        _non_negative("rock", self, "a5_n_m")
        _positive("rock", self, "intrinsic_energy_pa")
        _non_negative("rock", self, "cutting_inclination", "contact_stress_pa")
        limit = f"at most {MAX_WOB_KN:g} kN"
        _require(self.wob_kn <= MAX_WOB_KN, "rock.wob_kn", limit, self.wob_kn)
        _positive("rock", self, "eps_rad_s")
        _choice("rock", self, "rop_law")

    @property
    def wob_n(self) -> float:
        return self.wob_kn * 1e3


@dataclass(frozen=True)
class ExcitationParams:
    """Sinusoidal axial force at the top drive; a positive amplitude first raises the hook load."""

    amplitude_kn: float = field(
        default=0.0,
        metadata=declare(
            "amplitude of the sinusoidal axial force at the top drive (> 0: first lifts)",
            "kN",
            ANY_NUMBER,
        ),
    )
    frequency_rad_s: float = field(
        default=0.0, metadata=declare("angular frequency of the axial excitation force", "rad/s")
    )

    def __post_init__(self) -> None:
        _finite("excitation", self, "amplitude_kn")
        _non_negative("excitation", self, "frequency_rad_s")

    @property
    def amplitude_n(self) -> float:
        return self.amplitude_kn * 1e3


@dataclass(frozen=True)
class SimulationParams:
    """Time integration and output sampling."""

    duration_s: float = field(
        default=100.0, metadata=declare("simulated time of a run", "s", ABOVE_0)
    )
    output_dt_s: float = field(
        default=0.01,
        metadata=declare(
            "step of the stored output samples, at most the duration",
            "s",
            "> 0 and ≤ simulation.duration_s",
        ),
    )
    initial_rpm: float = field(
        default=70.0, metadata=declare("every node's initial rotary speed", "RPM", ANY_NUMBER)
    )
    start: str = field(
        default="default",
        metadata=declare(
            "initial state: default (no twist, every node at initial_rpm) or steady (steady "
            "drilling at the target, the string below the top kicked by start_kick)",
            added=True,
        ),
    )
    start_kick: float = field(
        default=0.01,
        metadata=declare(
            "with start = steady: every node below the top starts this share faster than the "
            "target (the disturbance an unstable steady state grows from)",
            "–",
            "[0, 1)",
            added=True,
        ),
    )
    method: str = field(
        default="default",
        metadata=declare(
            "integration method: default, fast or a name of the integrator registry (see docs)"
        ),
    )
    rtol: float = field(
        default=1e-6,
        metadata=declare(
            "relative error tolerance of the integrator's step control", "–", "(0, 1)"
        ),
    )
    atol: float = field(
        default=1e-8,
        metadata=declare(
            "absolute error tolerance of the integrator's step control (in SI state units)",
            "–",
            ABOVE_0,
        ),
    )
    divergence_rpm: float = field(
        default=5_000.0,
        metadata=declare(
            "a bit or top speed beyond this ends the run as failed (diverged)", "RPM", ABOVE_0
        ),
    )

    def __post_init__(self) -> None:
        g = "simulation"
        _positive(g, self, "duration_s", "output_dt_s", "rtol", "atol", "divergence_rpm")
        _finite(g, self, "initial_rpm")
        _require(
            self.output_dt_s <= self.duration_s,
            "simulation.output_dt_s",
            f"at most simulation.duration_s ({self.duration_s})",
            self.output_dt_s,
        )
        _require(self.rtol < 1, "simulation.rtol", "a number in (0, 1)", self.rtol)
        _choice(g, self, "method")
        _choice(g, self, "start")
        _require(
            math.isfinite(self.start_kick) and 0 <= self.start_kick < 1,
            "simulation.start_kick",
            "a number in [0, 1)",
            self.start_kick,
        )

    @property
    def initial_rad_s(self) -> float:
        return self.initial_rpm * RPM_TO_RAD_S


@dataclass(frozen=True)
class MetricsParams:
    """How time histories are reduced to numbers, and when a run's numbers can be believed.

    The analysis window ends at the run's end. With ``window = "fixed"`` it starts
    at the later of ``window_start_s`` and ``window_start_fraction`` of the run, so
    the start-up transient is left out by default; with ``"auto"`` it starts where
    the bit speed has reached its long-run behaviour (never before ``window_start_s``).
    """

    window_start_s: float = field(
        default=0.0,
        metadata=declare(
            "earliest start of the analysis window the metrics reduce",
            "s",
            "≥ 0 and < simulation.duration_s",
        ),
    )
    window_start_fraction: float = field(
        default=0.3,
        metadata=declare(
            "with a fixed window, start it no earlier than this share of the run", "–", "[0, 1)"
        ),
    )
    window: str = field(
        default="fixed",
        metadata=declare(
            "analysis window: fixed (start time or fraction) or auto (where the transient ends)"
        ),
    )
    stick_threshold_rpm: float = field(
        default=1.0,
        metadata=declare(
            "bit speeds below this count as stuck (for the stick time and severity)", "RPM"
        ),
    )
    severity_threshold: float = field(
        default=0.2,
        metadata=declare(
            "stick-slip severity at or above this makes a run 'oscillating'", "–", ABOVE_0
        ),
    )
    stall_ratio: float = field(
        default=0.5,
        metadata=declare(
            "mean bit speed / target speed below this makes a run 'stalled'", "–", ABOVE_0
        ),
    )
    min_cycles: float = field(
        default=3.0,
        metadata=declare("whole dominant cycles a settled analysis window holds at least", "–"),
    )
    settle_tolerance: float = field(
        default=0.05,
        metadata=declare(
            "largest relative drift between the window's halves of a settled run", "–", ABOVE_0
        ),
    )

    def __post_init__(self) -> None:
        g = "metrics"
        _non_negative(g, self, "window_start_s", "stick_threshold_rpm", "min_cycles")
        _positive(g, self, "severity_threshold", "stall_ratio", "settle_tolerance")
        _require(
            math.isfinite(self.window_start_fraction) and 0 <= self.window_start_fraction < 1,
            "metrics.window_start_fraction",
            "a number in [0, 1)",
            self.window_start_fraction,
        )
        _choice(g, self, "window")


@dataclass(frozen=True)
class WellParams:
    """The hole the string turns in: its drilling fluid (and, later, its path)."""

    mud_density_kg_m3: float = field(
        default=0.0,
        metadata=declare(
            "density of the drilling mud, which buoys the string (0: a string in air)",
            "kg/m³",
            "≥ 0 and < string.density_kg_m3",
            added=True,
        ),
    )
    kickoff_depth_m: float = field(
        default=0.0,
        metadata=declare(
            "build-and-hold path: measured depth where the well leaves the vertical",
            "m",
            added=True,
        ),
    )
    build_rate_deg_30m: float = field(
        default=0.0,
        metadata=declare(
            "build-and-hold path: inclination gained per 30 m of measured depth",
            "deg/30 m",
            "≥ 0 and > 0 when well.hold_inclination_deg is set",
            added=True,
        ),
    )
    hold_inclination_deg: float = field(
        default=0.0,
        metadata=declare(
            "build-and-hold path: inclination held below the build (0: a vertical well)",
            "deg",
            "[0, 90]",
            added=True,
        ),
    )
    azimuth_deg: float = field(
        default=0.0,
        metadata=declare(
            "azimuth of the build-and-hold path, clockwise from north",
            "deg",
            ANY_NUMBER,
            added=True,
        ),
    )
    friction_static: float = field(
        default=0.0,
        metadata=declare(
            "static Coulomb coefficient of the string on the wall (0: no wall friction)",
            added=True,
        ),
    )
    friction_kinetic: float = field(
        default=0.0,
        metadata=declare(
            "kinetic Coulomb coefficient of the string on the wall",
            "–",
            "≥ 0 and ≤ well.friction_static",
            added=True,
        ),
    )
    friction_speed_m_s: float = field(
        default=0.01,
        metadata=declare(
            "sliding speed at which the regularized wall friction reaches the static coefficient",
            "m/s",
            ABOVE_0,
            added=True,
        ),
    )
    friction_stribeck_m_s: float = field(
        default=0.05,
        metadata=declare(
            "speed scale of the fall from static to kinetic wall friction beyond that speed",
            "m/s",
            ABOVE_0,
            added=True,
        ),
    )
    friction_plateau_rad_s: float = field(
        default=0.0,
        metadata=declare(
            "angular speed up to which the wall friction stays static before it falls to "
            "kinetic (Aarsnes & Shor's threshold; 0: it falls from the regularization speed)",
            "rad/s",
            added=True,
        ),
    )
    normal_force: str = field(
        default="soft_string",
        metadata=declare(
            "wall normal force: soft_string (Johancsik: weight and tension in curved hole) or "
            "weight (w sin θ alone, as in Aarsnes & Shor 2018)",
            added=True,
        ),
    )

    def __post_init__(self) -> None:
        g = "well"
        _non_negative(g, self, "mud_density_kg_m3", "kickoff_depth_m", "build_rate_deg_30m")
        _non_negative(g, self, "friction_static", "friction_kinetic", "friction_plateau_rad_s")
        _positive(g, self, "friction_speed_m_s", "friction_stribeck_m_s")
        _finite(g, self, "azimuth_deg")
        _require(
            math.isfinite(self.hold_inclination_deg) and 0 <= self.hold_inclination_deg <= 90,
            "well.hold_inclination_deg",
            "a number in [0, 90]",
            self.hold_inclination_deg,
        )
        _require(
            self.hold_inclination_deg == 0 or self.build_rate_deg_30m > 0,
            "well.build_rate_deg_30m",
            "a number > 0 when well.hold_inclination_deg is set",
            self.build_rate_deg_30m,
        )
        _require(
            self.friction_kinetic <= self.friction_static,
            "well.friction_kinetic",
            f"at most well.friction_static ({self.friction_static})",
            self.friction_kinetic,
        )
        _choice(g, self, "normal_force")

    @property
    def inclined(self) -> bool:
        """True when the path leaves the vertical."""
        return self.hold_inclination_deg > 0.0

    @property
    def friction(self) -> bool:
        """True when the string rubs on the wall (a friction coefficient > 0)."""
        return self.friction_static > 0.0


GROUPS: dict[str, type] = {
    "string": StringParams,
    "top_drive": TopDriveParams,
    "bit": BitParams,
    "rock": RockParams,
    "excitation": ExcitationParams,
    "simulation": SimulationParams,
    "metrics": MetricsParams,
    "well": WellParams,
}


@dataclass(frozen=True)
class ModelParams:
    """All parameters of one simulation; variants by :meth:`with_overrides`."""

    string: StringParams = field(default_factory=StringParams)
    top_drive: TopDriveParams = field(default_factory=TopDriveParams)
    bit: BitParams = field(default_factory=BitParams)
    rock: RockParams = field(default_factory=RockParams)
    excitation: ExcitationParams = field(default_factory=ExcitationParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)
    metrics: MetricsParams = field(default_factory=MetricsParams)
    well: WellParams = field(default_factory=WellParams)

    def __post_init__(self) -> None:
        lightest = min(
            [self.string.density_kg_m3]
            + [s.density_kg_m3 for s in self.string.sections if s.density_kg_m3 is not None]
        )
        _require(
            self.well.mud_density_kg_m3 < lightest,
            "well.mud_density_kg_m3",
            f"smaller than the string's density ({lightest}): the string sinks",
            self.well.mud_density_kg_m3,
        )
        _require(
            not (
                self.well.friction
                and (self.bit.rgd or self.top_drive.prescribed or self.top_drive.feed)
            ),
            "well.friction_static",
            "0 with bit.law = rgd, top_drive.controller = prescribed or top_drive.axial = feed "
            "(wall friction acts under the Tucker–Wang law and a PI top with a hook load)",
            self.well.friction_static,
        )
        _require(
            not (self.well.friction and self.bit.unilateral),
            "well.friction_static",
            "0 with bit.contact = unilateral (wall friction needs the bit held axially)",
            self.well.friction_static,
        )
        _require(
            self.metrics.window_start_s < self.simulation.duration_s,
            "metrics.window_start_s",
            f"smaller than simulation.duration_s ({self.simulation.duration_s})",
            self.metrics.window_start_s,
        )

        reference_only = not self.bit.rgd and (self.top_drive.prescribed or self.top_drive.feed)
        _require(
            not reference_only or self.simulation.method not in FAST_METHODS,
            "simulation.method",
            "default or a scipy method ("
            + ", ".join(SCIPY_METHODS)
            + ") under top_drive.controller = prescribed or top_drive.axial = feed with "
            "bit.law = tucker_wang (the compiled kernels carry them under rgd only)",
            self.simulation.method,
        )
        _require(
            not self.bit.rgd or self.simulation.method not in EXPLICIT_FAST_METHODS,
            "simulation.method",
            "default, "
            + ", ".join(m for m in FAST_METHODS if m not in EXPLICIT_FAST_METHODS)
            + " or a scipy method under bit.law = rgd (its regularized stick terms are "
            "stiff: the explicit " + ", ".join(EXPLICIT_FAST_METHODS) + " would crawl)",
            self.simulation.method,
        )

    def with_overrides(self, overrides: Mapping[str, object]) -> ModelParams:
        """Return a copy with dotted-name overrides applied (values coerced and checked)."""
        per_group: dict[str, dict[str, Any]] = {}
        for name, raw in overrides.items():
            spec = parameter_spec(name)
            group, field_name = name.split(".", 1)
            per_group.setdefault(group, {})[field_name] = coerce_value(spec, raw)
        string_changes = per_group.get("string", {})
        if "sections" in string_changes and "length_m" not in string_changes:
            # With sections the length is their sum; without, the default pipe's.
            sections = string_changes["sections"]
            string_changes["length_m"] = (
                math.fsum(s.length_m for s in sections)
                if sections
                else PARAMETERS["string.length_m"].default
            )
        changes = {
            group: dataclasses.replace(getattr(self, group), **fields)
            for group, fields in per_group.items()
        }
        return dataclasses.replace(self, **changes)

    def flat(self) -> dict[str, Any]:
        """Every parameter under its dotted name, in declaration order."""
        return {
            spec.name: getattr(getattr(self, spec.group), spec.field)
            for spec in PARAMETERS.values()
        }


@dataclass(frozen=True)
class ParameterSpec:
    """What a dotted parameter name accepts."""

    name: str
    group: str
    field: str
    type: type  #: float, int, str, bool, or tuple (``string.sections``)
    default: Any
    choices: tuple[str, ...] | None
    added: bool = False  #: left out of the run id while at its default (see ``ADDED``)
    meaning: str = ""  #: one line on what it is (its :func:`declare`)
    unit: str = "–"  #: unit of the value as written
    allowed: str = ""  #: the values ``__post_init__`` accepts, in words


def _collect_specs() -> dict[str, ParameterSpec]:
    specs: dict[str, ParameterSpec] = {}
    for group, cls in GROUPS.items():
        instance = cls()
        for f in dataclasses.fields(cls):
            name = _name(group, f.name)
            default = getattr(instance, f.name)
            declared = f.metadata
            unknown = set(declared) - set(_DECLARED_KEYS)
            if unknown:  # a typo in a declaration would silently lose what it says
                raise TypeError(f"{name}: unknown field metadata {sorted(unknown)}")
            choices = CHOICES.get(name)
            allowed = " | ".join(choices) if choices else str(declared.get("allowed", ""))
            specs[name] = ParameterSpec(
                name,
                group,
                f.name,
                type(default),
                default,
                choices,
                added=bool(declared.get("added", False)),
                meaning=str(declared.get("meaning", "")),
                unit=str(declared.get("unit", "–")),
                allowed=allowed,
            )
    return specs


PARAMETERS: dict[str, ParameterSpec] = _collect_specs()


def parameter_names() -> tuple[str, ...]:
    """All dotted parameter names, in declaration order."""
    return tuple(PARAMETERS)


def parameter_spec(name: str) -> ParameterSpec:
    """The spec of a dotted name; an unknown name raises with the close matches."""
    try:
        return PARAMETERS[name]
    except (KeyError, TypeError):
        close = difflib.get_close_matches(str(name), PARAMETERS, n=4, cutoff=0.6)
        hint = f"; did you mean {', '.join(close)}?" if close else "; see `pipeline params`"
        raise ParameterError(f"unknown parameter `{name}`{hint}") from None


def coerce_value(spec: ParameterSpec, raw: object) -> Any:
    """Convert a YAML or CLI value to the parameter's type, or raise naming the parameter."""
    if spec.type is tuple:
        return parse_sections(raw)
    if spec.type is bool:
        if isinstance(raw, str) and raw.strip().lower() in ("true", "false"):
            return raw.strip().lower() == "true"
        if not isinstance(raw, bool):
            raise ParameterError(f"`{spec.name}` must be true or false, got {raw!r}")
        return raw
    if isinstance(raw, bool):
        raise ParameterError(f"`{spec.name}` must be {_type_word(spec)}, got {raw!r}")
    if spec.type is str:
        if not isinstance(raw, str):
            raise ParameterError(f"`{spec.name}` must be {_type_word(spec)}, got {raw!r}")
        if spec.choices is not None and raw not in spec.choices:
            raise ParameterError(
                f"`{spec.name}` must be one of {', '.join(spec.choices)}, got {raw!r}"
            )
        return raw
    try:
        number = float(raw) if isinstance(raw, str) else raw
    except ValueError:
        raise ParameterError(f"`{spec.name}` must be {_type_word(spec)}, got {raw!r}") from None
    if spec.type is int:
        if isinstance(number, float) and number.is_integer():
            return int(number)
        if isinstance(number, int):
            return number
        raise ParameterError(f"`{spec.name}` must be an integer, got {raw!r}")
    if isinstance(number, int | float):
        try:
            return float(number)
        except OverflowError:  # an integer of hundreds of digits
            digits = len(str(abs(number)))
            raise ParameterError(
                f"`{spec.name}` must be a finite number, got an integer of {digits} digits"
            ) from None
    raise ParameterError(f"`{spec.name}` must be {_type_word(spec)}, got {raw!r}")


def _type_word(spec: ParameterSpec) -> str:
    if spec.choices is not None:
        return "one of " + ", ".join(spec.choices)
    return {
        float: "a number",
        int: "an integer",
        str: "a string",
        bool: "true or false",
        tuple: "a list of sections",
    }[spec.type]


def build_params(overrides: Mapping[str, object] | None = None) -> ModelParams:
    """The reference operating point with dotted-name ``overrides`` applied."""
    return ModelParams().with_overrides(overrides or {})
