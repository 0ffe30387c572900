"""Parameters: Table 1 defaults, physical checks naming the dotted parameter, coercion."""

from __future__ import annotations

import dataclasses
import math

import pytest

from pipeline.errors import ParameterError, PipelineError
from pipeline.model.parameters import (
    CHOICES,
    PARAMETERS,
    ModelParams,
    build_params,
    coerce_value,
    parameter_names,
    parameter_spec,
)


def test_defaults_are_table_1_and_the_operating_point() -> None:
    """Table 1: ρ = 8010 kg/m³, E = 207 GPa, G = 79.6 GPa, L = 3000 m, R_o = 0.0635 m,
    R_i = 0.0543 m, g = 9.81 m/s², M_top = 50 800 kg, J_top = 500 kg m², M_bit = 5000 kg,
    J_bit = 394 kg m²; operating point Ω_r = 100 RPM, WOB = 120 kN, kp = 200, ki = 100, ε = 2 rad/s,
    7 elements, 100 s, 70 RPM initially; Tucker & Wang a1…a5; ζ = 0, consistent mass, Rayleigh
    damping, linear ROP law, no excitation, kd = 0."""
    p = ModelParams()
    s, top, bit, rock = p.string, p.top_drive, p.bit, p.rock
    assert (s.density_kg_m3, s.youngs_modulus_pa, s.shear_modulus_pa) == (8010.0, 207.0e9, 79.6e9)
    assert (s.length_m, s.outer_radius_m, s.inner_radius_m) == (3000.0, 0.0635, 0.0543)
    assert s.gravity_m_s2 == 9.81
    assert (top.mass_kg, top.inertia_kg_m2, bit.mass_kg, bit.inertia_kg_m2) == (
        50_800.0,
        500.0,
        5_000.0,
        394.0,
    )
    assert (top.target_rpm, rock.wob_kn, top.kp, top.ki, rock.eps_rad_s) == (
        100.0,
        120.0,
        200.0,
        100.0,
        2.0,
    )
    assert (s.n_elements, p.simulation.duration_s, p.simulation.initial_rpm) == (7, 100.0, 70.0)
    assert (rock.a1_m_s, rock.a2_m_n_s, rock.a3_m_rad) == (3.429e-3, 5.672e-8, 1.374e-4)
    assert (rock.a4_n_rad, rock.a5_n_m) == (9.537e6, 1.475e3)
    assert (s.damping_ratio, s.mass_matrix, s.damping_model, rock.rop_law) == (
        0.0,
        "consistent",
        "rayleigh",
        "linear",
    )
    assert (p.excitation.amplitude_kn, top.kd) == (0.0, 0.0)
    assert build_params() == p


def test_derived_quantities() -> None:
    """A = π(R_o² − R_i²) = 3.4047e-3 m², J = π/2 (R_o⁴ − R_i⁴) = 1.1884e-5 m⁴;
    100 RPM = 10π/3 rad/s; 120 kN = 1.2e5 N; 70 RPM = 7π/3 rad/s."""
    p = ModelParams()
    assert p.string.area_m2 == pytest.approx(math.pi * (0.0635**2 - 0.0543**2), rel=1e-15)
    assert p.string.area_m2 == pytest.approx(3.4047e-3, rel=1e-4)
    assert p.string.polar_moment_m4 == pytest.approx(math.pi / 2 * (0.0635**4 - 0.0543**4))
    assert p.string.polar_moment_m4 == pytest.approx(1.1884e-5, rel=1e-4)
    assert p.top_drive.target_rad_s == pytest.approx(10 * math.pi / 3, rel=1e-15)
    assert p.rock.wob_n == 1.2e5
    assert p.simulation.initial_rad_s == pytest.approx(7 * math.pi / 3, rel=1e-15)


@pytest.mark.parametrize(
    ("overrides", "named"),
    [
        ({"string.inner_radius_m": 0.0635}, "string.inner_radius_m"),  # R_i = R_o
        ({"string.inner_radius_m": 0.07}, "string.inner_radius_m"),  # R_i > R_o
        ({"string.outer_radius_m": 0.05}, "string.inner_radius_m"),  # R_o shrunk below R_i
        ({"string.n_elements": 0}, "string.n_elements"),
        ({"string.n_elements": -3}, "string.n_elements"),
        ({"string.damping_ratio": 1.0}, "string.damping_ratio"),
        ({"string.damping_ratio": -0.1}, "string.damping_ratio"),
        ({"rock.eps_rad_s": 0.0}, "rock.eps_rad_s"),
        ({"rock.eps_rad_s": -1.0}, "rock.eps_rad_s"),
        ({"top_drive.kp": -1.0}, "top_drive.kp"),
        ({"top_drive.ki": -1.0}, "top_drive.ki"),
        ({"top_drive.kd": -1.0}, "top_drive.kd"),
        ({"string.length_m": 0.0}, "string.length_m"),
        ({"string.density_kg_m3": float("nan")}, "string.density_kg_m3"),
        ({"rock.wob_kn": -5.0}, "rock.wob_kn"),
        ({"bit.inertia_kg_m2": 0.0}, "bit.inertia_kg_m2"),
        ({"excitation.frequency_rad_s": -1.0}, "excitation.frequency_rad_s"),
        ({"excitation.amplitude_kn": float("inf")}, "excitation.amplitude_kn"),
        ({"simulation.rtol": 1.0}, "simulation.rtol"),
        ({"simulation.output_dt_s": 200.0}, "simulation.output_dt_s"),
        ({"metrics.window_start_s": 100.0}, "metrics.window_start_s"),
    ],
)
def test_physical_checks_name_the_parameter(overrides: dict[str, object], named: str) -> None:
    """Each violated check raises ParameterError (a PipelineError) whose message names the
    dotted parameter in backticks."""
    with pytest.raises(ParameterError) as info:
        build_params(overrides)
    assert f"`{named}`" in str(info.value)
    assert isinstance(info.value, PipelineError)


@pytest.mark.parametrize("name", sorted(CHOICES))
def test_unknown_choice_lists_the_allowed_values(name: str) -> None:
    """An unknown choice value is rejected naming the parameter and every allowed value."""
    with pytest.raises(ParameterError) as info:
        build_params({name: "no-such-choice"})
    message = str(info.value)
    assert name in message and all(choice in message for choice in CHOICES[name])


def test_every_choice_is_accepted() -> None:
    """Each allowed value of each choice parameter builds (e.g. rock.rop_law=regularized)."""
    for name, choices in CHOICES.items():
        for choice in choices:
            assert build_params({name: choice}).flat()[name] == choice


@pytest.mark.parametrize(
    ("name", "suggestion"),
    [
        ("rock.wob", "rock.wob_kn"),
        ("string.n_element", "string.n_elements"),
        ("top_drive.kpp", "top_drive.kp"),
    ],
)
def test_unknown_name_lists_close_matches(name: str, suggestion: str) -> None:
    """A misspelt dotted name raises ParameterError naming it and suggesting the close match."""
    with pytest.raises(ParameterError) as info:
        build_params({name: 1})
    assert f"`{name}`" in str(info.value) and suggestion in str(info.value)
    with pytest.raises(ParameterError):
        parameter_spec("nothing_like_it")


@pytest.mark.parametrize(
    ("name", "raw", "expected"),
    [
        ("rock.wob_kn", "100", 100.0),
        ("rock.wob_kn", "1.5e2", 150.0),
        ("rock.wob_kn", 90, 90.0),
        ("rock.wob_kn", 95.5, 95.5),
        ("string.n_elements", "12", 12),
        ("string.n_elements", "12.0", 12),
        ("string.n_elements", 12.0, 12),
        ("string.n_elements", 12, 12),
        ("string.mass_matrix", "lumped", "lumped"),
    ],
)
def test_type_coercion(name: str, raw: object, expected: object) -> None:
    """Strings, ints and floats become the parameter's type: floats stay float, integral values
    of an int parameter become int, choices stay strings."""
    value = coerce_value(parameter_spec(name), raw)
    assert value == expected and type(value) is type(expected)
    assert build_params({name: raw}).flat()[name] == expected


@pytest.mark.parametrize(
    ("name", "raw"),
    [
        ("string.n_elements", "7.5"),
        ("string.n_elements", 7.5),
        ("rock.wob_kn", "heavy"),
        ("rock.wob_kn", True),
        ("string.mass_matrix", 3),
        ("rock.wob_kn", None),
        ("rock.wob_kn", [1, 2]),
    ],
)
def test_bad_types_are_rejected(name: str, raw: object) -> None:
    """Non-integral ints, non-numeric strings, booleans, None and lists raise ParameterError
    naming the parameter."""
    with pytest.raises(ParameterError) as info:
        build_params({name: raw})
    assert f"`{name}`" in str(info.value)


def test_with_overrides_does_not_mutate() -> None:
    """with_overrides returns a new object; the original (and its groups) keep their values and
    the groups are frozen."""
    base = build_params()
    flat_before = base.flat()
    changed = base.with_overrides({"rock.wob_kn": 80, "string.n_elements": 3})
    assert base.flat() == flat_before
    assert (changed.rock.wob_kn, changed.string.n_elements) == (80.0, 3)
    assert changed.top_drive is base.top_drive  # untouched groups are shared, not copied
    with pytest.raises(dataclasses.FrozenInstanceError):
        base.rock.wob_kn = 1.0  # type: ignore[misc]
    with pytest.raises(ParameterError):
        base.with_overrides({"string.n_elements": 0})
    assert base.flat() == flat_before


def test_flat_round_trips() -> None:
    """flat() lists every dotted name once, and building from it reproduces the parameters."""
    params = build_params({"rock.wob_kn": 100, "string.mass_matrix": "lumped"})
    flat = params.flat()
    assert tuple(flat) == parameter_names()
    assert build_params(flat) == params


def test_every_parameter_declares_a_meaning_unit_and_range() -> None:
    """Each field's metadata (``declare``) gives a sentence, a unit and its allowed values.

    A meaning is more than the name spelled out (``rock.a1_m_s`` → "rock a1"); a unit in
    the name's suffix is the declared one (``_kn`` → kN, ``_rpm`` → RPM, ``_n_m`` → N·m).
    """
    suffix_units = {"_kn": "kN", "_rpm": "RPM", "_rad_s": "rad/s", "_n_m": "N·m", "_m": "m"}
    for name, spec in PARAMETERS.items():
        assert len(spec.meaning.split()) >= 2, name
        assert spec.meaning.lower() != name.split(".")[1].replace("_", " "), name
        assert spec.allowed, name
        for suffix, unit in suffix_units.items():
            if name.endswith(suffix):
                assert spec.unit == unit, name
                break


#: Parameters whose range holds only beside another's value (an inclination needs a build).
_COMPANIONS: dict[str, dict[str, object]] = {
    "well.hold_inclination_deg": {"well.build_rate_deg_30m": 3.0},
}


def _accepts(name: str, value: object) -> bool:
    try:
        build_params({**_COMPANIONS.get(name, {}), name: value})
    except ParameterError:
        return False
    return True


def test_the_declared_ranges_are_what_the_checks_accept() -> None:
    """A number's declared range agrees with ``__post_init__``: "any number" takes -1,
    "≥ 0" takes 0 but not -1, "> 0" and "≥ 1" neither; "[0, 1)" takes 0 not 1, "[0, 1]"
    takes 1, "(0, 1)" neither 0 nor 1, "[0, 90]" 90 but not 90.1; a flag both values."""
    probes = {
        "any number": {-1: True, 0: True},
        "≥ 0": {-1: False, 0: True},
        "> 0": {-1: False, 0: False},
        "≥ 1": {0: False, 1: True},
        "[0, 1)": {-0.1: False, 0: True, 1: False},
        "[0, 1]": {-0.1: False, 0: True, 1: True},
        "(0, 1)": {0: False, 1: False, 0.5: True},
        "[0, 90]": {-0.1: False, 0: True, 90: True, 90.1: False},
        "true | false": {True: True, False: True},
    }
    checked = 0
    for name, spec in PARAMETERS.items():
        if spec.choices is not None:
            assert spec.allowed == " | ".join(spec.choices)
            continue
        if spec.type is tuple:  # a structured value (string.sections): its own tests
            assert spec.allowed.startswith("a list of")
            continue
        head = spec.allowed.split(" and ")[0]  # "≥ 0 and < string.outer_radius_m"
        expected = probes[head]
        for value, ok in expected.items():
            if name == "simulation.output_dt_s" and value == 1:
                continue
            assert _accepts(name, spec.type(value)) == ok, (name, value)
        checked += 1
    assert checked >= 40


def test_declare_composes_with_added() -> None:
    """``declare(..., added=True)`` and ``{**declare(...), **ADDED}`` both mark a parameter
    added later; a field without ``added`` is not; an unknown metadata key is refused."""
    import dataclasses

    from pipeline.model import parameters as p

    @dataclasses.dataclass(frozen=True)
    class Extra:
        a: float = dataclasses.field(default=0.0, metadata=p.declare("a thing", "m", added=True))
        b: float = dataclasses.field(default=0.0, metadata={**p.declare("b thing", "m"), **p.ADDED})
        c: float = dataclasses.field(default=1.0, metadata=p.declare("c thing", "s", p.ABOVE_0))

    fields = {f.name: f.metadata for f in dataclasses.fields(Extra)}
    assert fields["a"]["added"] is True and fields["b"]["added"] is True
    assert fields["c"]["added"] is False and fields["b"]["meaning"] == "b thing"
    assert PARAMETERS["well.mud_density_kg_m3"].added
    assert not PARAMETERS["rock.wob_kn"].added

    @dataclasses.dataclass(frozen=True)
    class Typo:
        d: float = dataclasses.field(default=0.0, metadata={"meening": "oops"})

    saved = dict(p.GROUPS)
    try:
        p.GROUPS["typo"] = Typo
        with pytest.raises(TypeError, match="meening"):
            p._collect_specs()
    finally:
        p.GROUPS.clear()
        p.GROUPS.update(saved)
