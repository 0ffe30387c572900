"""Model parameters: one frozen dataclass per group, the reference operating point as defaults.

Every parameter has one dotted name, ``group.field`` (``rock.wob_kn``), used in
Python, YAML, on the command line and as a Parquet column. Fields carry their unit
in the name or in a ``#:`` comment; user units (RPM, kN) appear only in the names
that say so, and the ``*_rad_s`` / ``*_n`` properties give the SI value.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pipeline.errors import ParameterError
from pipeline.model.methods import FAST_METHODS, SCIPY_METHODS

#: Bumped whenever a change alters simulated numbers; part of every run id.
MODEL_VERSION = "1"

RPM_TO_RAD_S = math.pi / 30.0

#: Field metadata of a parameter added after run ids were first published
#: (``x: float = field(default=0.0, metadata=ADDED)``): at its default it is left out of
#: the run id, so every run of an earlier model keeps its id and its stored results.
ADDED: Mapping[str, bool] = {"added": True}


CHOICES: dict[str, tuple[str, ...]] = {
    "string.mass_matrix": ("consistent", "lumped"),
    "string.damping_model": ("rayleigh", "stiffness"),
    "top_drive.controller": ("pi", "impedance", "softspeed"),
    "bit.contact": ("locked", "unilateral"),
    "rock.rop_law": ("linear", "regularized"),
    "simulation.method": ("default", *FAST_METHODS, *SCIPY_METHODS),
    "metrics.window": ("fixed", "auto"),
    "well.normal_force": ("soft_string", "weight"),
}


def _name(group: str, field_name: str) -> str:
    return f"{group}.{field_name}"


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

    length_m: float = 3000.0
    outer_radius_m: float = 0.0635
    inner_radius_m: float = 0.0543
    density_kg_m3: float = 8010.0
    youngs_modulus_pa: float = 207.0e9
    shear_modulus_pa: float = 79.6e9
    gravity_m_s2: float = 9.81
    n_elements: int = 7
    mass_matrix: str = "consistent"  #: consistent | lumped
    damping_model: str = "rayleigh"  #: rayleigh | stiffness
    damping_ratio: float = 0.0  #: ζ on the first flexible mode(s) of each block [-]
    #: distributed viscous damping of the axial motion, force per velocity per metre
    #: (the mud's drag on the pipe) [N s/m per m]
    viscous_damping_axial: float = field(default=0.0, metadata=ADDED)
    #: distributed viscous damping of the rotation, torque per angular velocity per metre
    #: [N m s/rad per m]
    viscous_damping_torsional: float = field(default=0.0, metadata=ADDED)

    def __post_init__(self) -> None:
        g = "string"
        _positive(g, self, "length_m", "outer_radius_m", "density_kg_m3")
        _positive(g, self, "youngs_modulus_pa", "shear_modulus_pa")
        _non_negative(g, self, "inner_radius_m", "gravity_m_s2")
        _non_negative(g, self, "viscous_damping_axial", "viscous_damping_torsional")
        _require(
            self.inner_radius_m < self.outer_radius_m,
            "string.inner_radius_m",
            f"smaller than string.outer_radius_m ({self.outer_radius_m})",
            self.inner_radius_m,
        )
        _require(
            isinstance(self.n_elements, int) and self.n_elements >= 1,
            "string.n_elements",
            "an integer >= 1",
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


@dataclass(frozen=True)
class TopDriveParams:
    """Top drive: a rigid body with a PI speed controller and axial velocity feedback.

    ``controller`` picks the speed controller's gains (``pipeline.model.controllers``):
    ``pi`` uses ``kp`` and ``ki``; ``impedance`` and ``softspeed`` derive them from
    the string's properties (``impedance`` keeps ``ki``).
    """

    mass_kg: float = 50_800.0
    inertia_kg_m2: float = 500.0
    target_rpm: float = 100.0
    kp: float = 200.0  #: proportional gain [N m s/rad]
    ki: float = 100.0  #: integral gain [N m/rad]
    kd: float = 0.0  #: axial direct velocity feedback gain [N s/m]
    controller: str = "pi"  #: pi | impedance | softspeed

    def __post_init__(self) -> None:
        _positive("top_drive", self, "mass_kg", "inertia_kg_m2", "target_rpm")
        _non_negative("top_drive", self, "kp", "ki", "kd")
        _choice("top_drive", self, "controller")

    @property
    def target_rad_s(self) -> float:
        return self.target_rpm * RPM_TO_RAD_S


@dataclass(frozen=True)
class BitParams:
    """The bit: a rigid body at the bottom of the string."""

    mass_kg: float = 5_000.0
    inertia_kg_m2: float = 394.0
    diameter_m: float = 0.2159  #: hole diameter, for the mechanical specific energy
    #: bit–rock contact: ``locked`` (the bit's axial dof held, it may pull on the rock)
    #: or ``unilateral`` (the bit lifts off when the contact force falls to 0)
    contact: str = "locked"
    #: coefficient of restitution at touch-down under ``unilateral`` (0: plastic) [-]
    restitution: float = 0.0
    #: false: the bit turns off bottom (no weight, torque or penetration at the bit)
    on_bottom: bool = field(default=True, metadata=ADDED)

    def __post_init__(self) -> None:
        _positive("bit", self, "mass_kg", "inertia_kg_m2", "diameter_m")
        _choice("bit", self, "contact")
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


@dataclass(frozen=True)
class RockParams:
    """Bit-rock law of Tucker & Wang (2003), regularized at zero bit speed."""

    wob_kn: float = 120.0  #: target (static) weight on bit [kN]
    eps_rad_s: float = 2.0  #: regularization speed ε [rad/s]
    rop_law: str = "linear"  #: linear | regularized
    a1_m_s: float = 3.429e-3
    a2_m_n_s: float = 5.672e-8
    a3_m_rad: float = 1.374e-4
    a4_n_rad: float = 9.537e6
    a5_n_m: float = 1.475e3

    def __post_init__(self) -> None:
        _non_negative("rock", self, "wob_kn", "a1_m_s", "a2_m_n_s", "a3_m_rad", "a4_n_rad")
        _non_negative("rock", self, "a5_n_m")
        _positive("rock", self, "eps_rad_s")
        _choice("rock", self, "rop_law")

    @property
    def wob_n(self) -> float:
        return self.wob_kn * 1e3


@dataclass(frozen=True)
class ExcitationParams:
    """Sinusoidal axial force at the top drive; a positive amplitude first raises the hook load."""

    amplitude_kn: float = 0.0
    frequency_rad_s: float = 0.0

    def __post_init__(self) -> None:
        _finite("excitation", self, "amplitude_kn")
        _non_negative("excitation", self, "frequency_rad_s")

    @property
    def amplitude_n(self) -> float:
        return self.amplitude_kn * 1e3


@dataclass(frozen=True)
class SimulationParams:
    """Time integration and output sampling."""

    duration_s: float = 100.0
    output_dt_s: float = 0.01
    initial_rpm: float = 70.0  #: every node's initial rotary speed [RPM]
    method: str = "default"  #: default, fast or a name of ``methods.INTEGRATORS``
    rtol: float = 1e-6
    atol: float = 1e-8
    divergence_rpm: float = 5_000.0  #: a bit or top speed beyond this ends the run as failed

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

    window_start_s: float = 0.0  #: earliest start of the analysis window [s]
    #: with a fixed window, start no earlier than this share of the run [-]
    window_start_fraction: float = 0.3
    window: str = "fixed"  #: fixed | auto (start where the transient ends)
    stick_threshold_rpm: float = 1.0  #: bit speeds below this count as stuck
    severity_threshold: float = 0.2  #: severity at or above this is 'oscillating'
    stall_ratio: float = 0.5  #: mean bit speed / target speed below this is 'stalled' [-]
    min_cycles: float = 3.0  #: whole dominant cycles a settled window holds at least [-]
    settle_tolerance: float = 0.05  #: largest drift between window halves of a settled run [-]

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

    #: density of the drilling mud; it buoys the string in the static state and the
    #: hook load (0: a string in air, the reference study) [kg/m³]
    mud_density_kg_m3: float = field(default=0.0, metadata=ADDED)
    #: build-and-hold path: measured depth where the well leaves the vertical [m]
    kickoff_depth_m: float = field(default=0.0, metadata=ADDED)
    #: build-and-hold path: inclination gained per 30 m of measured depth [deg/30 m]
    build_rate_deg_30m: float = field(default=0.0, metadata=ADDED)
    #: build-and-hold path: inclination held below the build (0: a vertical well) [deg]
    hold_inclination_deg: float = field(default=0.0, metadata=ADDED)
    #: azimuth of the build-and-hold path, clockwise from north [deg]
    azimuth_deg: float = field(default=0.0, metadata=ADDED)
    #: static Coulomb coefficient of the string on the wall (0: no wall friction) [-]
    friction_static: float = field(default=0.0, metadata=ADDED)
    #: kinetic Coulomb coefficient of the string on the wall, at most the static one [-]
    friction_kinetic: float = field(default=0.0, metadata=ADDED)
    #: sliding speed at which the regularized friction reaches the static coefficient [m/s]
    friction_speed_m_s: float = field(default=0.01, metadata=ADDED)
    #: speed scale of the fall from static to kinetic friction beyond that speed [m/s]
    friction_stribeck_m_s: float = field(default=0.05, metadata=ADDED)
    #: wall normal force: soft_string (Johancsik: weight and tension in curved hole) or
    #: weight (w sin θ alone, as in Aarsnes & Shor 2018)
    normal_force: str = field(default="soft_string", metadata=ADDED)

    def __post_init__(self) -> None:
        g = "well"
        _non_negative(g, self, "mud_density_kg_m3", "kickoff_depth_m", "build_rate_deg_30m")
        _non_negative(g, self, "friction_static", "friction_kinetic")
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
        _require(
            self.well.mud_density_kg_m3 < self.string.density_kg_m3,
            "well.mud_density_kg_m3",
            f"smaller than string.density_kg_m3 ({self.string.density_kg_m3}): the string sinks",
            self.well.mud_density_kg_m3,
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

    def with_overrides(self, overrides: Mapping[str, object]) -> ModelParams:
        """Return a copy with dotted-name overrides applied (values coerced and checked)."""
        per_group: dict[str, dict[str, Any]] = {}
        for name, raw in overrides.items():
            spec = parameter_spec(name)
            group, field_name = name.split(".", 1)
            per_group.setdefault(group, {})[field_name] = coerce_value(spec, raw)
        changes = {
            group: dataclasses.replace(getattr(self, group), **fields)
            for group, fields in per_group.items()
        }
        return dataclasses.replace(self, **changes)

    def flat(self) -> dict[str, float | int | str]:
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
    type: type  #: float, int, str or bool
    default: float | int | str | bool
    choices: tuple[str, ...] | None
    added: bool = False  #: left out of the run id while at its default (see ``ADDED``)


def _collect_specs() -> dict[str, ParameterSpec]:
    specs: dict[str, ParameterSpec] = {}
    for group, cls in GROUPS.items():
        instance = cls()
        for f in dataclasses.fields(cls):
            name = _name(group, f.name)
            default = getattr(instance, f.name)
            specs[name] = ParameterSpec(
                name,
                group,
                f.name,
                type(default),
                default,
                CHOICES.get(name),
                added=bool(f.metadata.get("added", False)),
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


def coerce_value(spec: ParameterSpec, raw: object) -> float | int | str:
    """Convert a YAML or CLI value to the parameter's type, or raise naming the parameter."""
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
        return float(number)
    raise ParameterError(f"`{spec.name}` must be {_type_word(spec)}, got {raw!r}")


def _type_word(spec: ParameterSpec) -> str:
    if spec.choices is not None:
        return "one of " + ", ".join(spec.choices)
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}[spec.type]


def build_params(overrides: Mapping[str, object] | None = None) -> ModelParams:
    """The reference operating point with dotted-name ``overrides`` applied."""
    return ModelParams().with_overrides(overrides or {})
