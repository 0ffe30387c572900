"""Readable labels with units for parameter and metric names.

Units come from the name's suffix (``_rad_s`` → rad/s, ``_kn`` → kN, ...), the
project's naming habit, with a short table for the names that carry none.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

#: Suffix → unit, longest suffixes first (``_m_h`` must win over ``_h``, ``_kg_m2`` over ``_m2``).
_SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_deg_30m", "°/30 m"),
    ("_deg", "°"),
    ("_m2_h2", "m²/h²"),
    ("_m_n_s", "m/(N·s)"),
    ("_kg_m3", "kg/m³"),
    ("_kg_m2", "kg·m²"),
    ("_rad_s", "rad/s"),
    ("_m_s2", "m/s²"),
    ("_n_rad", "N/rad"),
    ("_m_rad", "m/rad"),
    ("_knm", "kN·m"),
    ("_mpa", "MPa"),
    ("_rpm", "RPM"),
    ("_rad", "rad"),
    ("_m_h", "m/h"),
    ("_m_s", "m/s"),
    ("_mm", "mm"),
    ("_n_m", "N·m"),
    ("_kn", "kN"),
    ("_pa", "Pa"),
    ("_kg", "kg"),
    ("_m4", "m⁴"),
    ("_m2", "m²"),
    ("_s", "s"),
    ("_m", "m"),
)

#: Names whose unit is not in a suffix (controller gains, counts, ratios).
_NAME_UNITS: dict[str, str] = {
    "top_drive.kp": "N·m·s/rad",
    "top_drive.ki": "N·m/rad",
    "top_drive.kd": "N·s/m",
    "string.n_elements": "–",
    "string.damping_ratio": "–",
    "bit_rpm_mean": "RPM",
    "bit_rpm_max": "RPM",
    "bit_rpm_min": "RPM",
    "top_rpm_mean": "RPM",
    "top_rpm_max": "RPM",
    "top_rpm_min": "RPM",
    "rop_cv": "–",
    "stick_slip_severity": "–",
    "stick_time_fraction": "–",
    "n_steps": "–",
    "n_rhs": "–",
    "off_bottom_fraction": "–",
    "utr": "–",
    "axial_stick_fraction": "–",
    "bit.blades": "–",
    "impact_count": "–",
    "bit.restitution": "–",
    "bit_rpm_window_mean": "RPM",
    "wob_negative_fraction": "–",
    "backward_rotation_fraction": "–",
    "bit_speed_ratio": "–",
    "cycles_in_window": "–",
    "settle_drift": "–",
    "locking_ratio": "–",
    "wob_swing": "–",
    "lift_off_margin": "–",
}

#: Short human names; anything else is derived from the dotted name.
_PRETTY: dict[str, str] = {
    "excitation.frequency_rad_s": "Excitation frequency ω_ex",
    "excitation.amplitude_kn": "Excitation amplitude A_ex",
    "rock.wob_kn": "Target WOB",
    "rock.eps_rad_s": "Regularization speed ε",
    "rock.rop_law": "ROP law",
    "top_drive.target_rpm": "Target speed Ω_r",
    "top_drive.kp": "Proportional gain k_p",
    "top_drive.ki": "Integral gain k_i",
    "top_drive.kd": "Axial feedback gain k_d",
    "string.n_elements": "Number of elements",
    "string.length_m": "String length",
    "rop_mean_m_h": "Mean ROP",
    "rop_std_m_h": "ROP std. dev.",
    "rop_var_m2_h2": "ROP variance",
    "rop_cv": "ROP spread / mean ROP",
    "wob_swing": "WOB swing / mean WOB",
    "lift_off_margin": "Lift-off margin (min / mean WOB)",
    "penetration_m": "Penetration",
    "bit_rpm_mean": "Mean bit speed",
    "bit_rpm_max": "Max bit speed",
    "bit_rpm_min": "Min bit speed",
    "top_rpm_mean": "Mean top speed",
    "top_rpm_max": "Max top speed",
    "top_rpm_min": "Min top speed",
    "stick_slip_severity": "Stick-slip severity",
    "stick_time_fraction": "Stick time fraction",
    "oscillation_period_s": "Oscillation period",
    "tob_max_knm": "Max torque on bit",
    "tob_mean_knm": "Mean torque on bit",
    "torque_top_max_knm": "Max top-drive torque",
    "torque_top_mean_knm": "Mean top-drive torque",
    "wob_mean_kn": "Mean WOB",
    "wob_min_kn": "Min WOB",
    "wob_max_kn": "Max WOB",
    "wob_std_kn": "WOB std. dev.",
    "mse_mpa": "Mechanical specific energy",
    "off_bottom_fraction": "Time off bottom",
    "utr": "UTR (speed drop / target)",
    "depth_of_cut_mm": "Mean depth of cut per revolution",
    "axial_stick_fraction": "Time stuck axially",
    "bit_lift_max_mm": "Max bit lift",
    "impact_count": "Bit impacts",
    "impact_speed_max_m_s": "Max impact speed",
    "friction_torque_knm": "Wall friction torque",
    "off_bottom_torque_max_knm": "Off-bottom torque bound τ_max",
    "off_bottom_torque_min_knm": "Off-bottom torque bound τ_min",
    "bit.restitution": "Restitution e",
    "regime": "Regime",
    "rop_window_mean_m_h": "Window-mean ROP",
    "bit_rpm_window_mean": "Window-mean bit speed",
    "wob_negative_fraction": "Time with negative WOB",
    "backward_rotation_fraction": "Time turning backwards",
    "bit_speed_ratio": "Bit speed / target",
    "cycles_in_window": "Cycles in the window",
    "settle_drift": "Drift between window halves",
    "locking_ratio": "Excitation periods per repeat",
    "excitation_locking": "Locking to the excitation",
    "analysis_start_s": "Window start",
    "elapsed_s": "Wall time",
    # time-history columns (pipeline.model.result.TIMESERIES_NAMES)
    "t_s": "Time",
    "top_rpm": "Top-drive speed",
    "bit_rpm": "Bit speed",
    "top_angle_rad": "Top-drive angle",
    "bit_angle_rad": "Bit angle",
    "torque_top_knm": "Drive torque",
    "tob_knm": "Torque on bit",
    "wob_kn": "WOB",
    "hook_kn": "Hook load",
    "rop_m_h": "ROP",
    "bit_lift_mm": "Bit lift",  # friction_torque_knm: the metric's name above
}


#: Symbols for tight places (panel titles, legends); the rest use :func:`pretty_name`.
_SYMBOLS: dict[str, str] = {
    "excitation.frequency_rad_s": "ω_ex",
    "excitation.amplitude_kn": "A_ex",
    "rock.wob_kn": "WOB",
    "rock.eps_rad_s": "ε",
    "top_drive.target_rpm": "Ω_r",
    "top_drive.kp": "k_p",
    "top_drive.ki": "k_i",
    "top_drive.kd": "k_d",
    "string.n_elements": "elements",
}


def symbol(name: str) -> str:
    """A short symbol for ``name`` (``top_drive.kp`` → ``k_p``), else its pretty name."""
    return _SYMBOLS.get(name, pretty_name(name))


def point_label(names: Sequence[str], values: Sequence[Any]) -> str:
    """Where a run sits on the given axes: ``k_p = 200 N·m·s/rad, k_i = 100 N·m/rad``."""
    pairs = zip(names, values, strict=True)
    return ", ".join(f"{symbol(n)} = {short_value(n, v)}" for n, v in pairs)


def lower_first(text: str) -> str:
    """Lower-case the first letter unless it starts an acronym (``Target WOB`` → ``target WOB``)."""
    if len(text) > 1 and text[1].isupper():
        return text
    return text[:1].lower() + text[1:]


def upper_first(text: str) -> str:
    """Upper-case the first letter: the start of a sentence or a title."""
    return text[:1].upper() + text[1:]


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` with its noun in the number it takes: ``1 run``, ``3 runs``, ``2 varied axes``."""
    return f"{n} {noun if n == 1 else plural or noun + 's'}"


def one_or_many(n: int, one: str, many: str) -> str:
    """The word that agrees with a count of ``n``: ``one_or_many(n, "lies", "lie")``."""
    return one if n == 1 else many


def and_list(items: Sequence[str], conjunction: str = "and") -> str:
    """``a``, ``a and b``, ``a, b and c``: items as a sentence lists them (``conjunction="or"``:
    ``a, b or c``)."""
    if len(items) == 1:
        return items[0]
    return ", ".join(items[:-1]) + f" {conjunction} " + items[-1]


#: The report's unit systems (``report.units`` of a study).
UNIT_SYSTEMS = ("si", "oilfield")
#: SI unit (as :func:`unit_of` names it) → its oilfield unit and the factor from one to
#: the other. RPM, seconds, radians and ratios are the same in both.
OILFIELD_UNITS: dict[str, tuple[str, float]] = {
    "kN": ("klbf", 1e3 / 4448.2216152605),
    "kN·m": ("kft·lbf", 1e3 / 1355.8179483314),
    "N·m": ("ft·lbf", 1.0 / 1.3558179483314),
    "m/h": ("ft/h", 1.0 / 0.3048),
    "m/s": ("ft/s", 1.0 / 0.3048),
    "m": ("ft", 1.0 / 0.3048),
    "mm": ("in", 1.0 / 25.4),
    "kg": ("lb", 1.0 / 0.45359237),
    "kg/m³": ("ppg", 3.785411784e-3 / 0.45359237),
    "MPa": ("psi", 1e6 / 6894.757293168),
    "°/30 m": ("°/100 ft", 30.48 / 30.0),
    "m²/h²": ("ft²/h²", 1.0 / 0.3048**2),
}
_display = {"system": "si"}


def set_unit_system(system: str) -> None:
    """Show units (and, via :func:`display_factor`, values) in ``system`` from now on:
    one report at a time, in this process and the figure workers it forks."""
    if system not in UNIT_SYSTEMS:
        raise ValueError(f"unit system must be one of {', '.join(UNIT_SYSTEMS)}, got {system!r}")
    _display["system"] = system


def unit_system() -> str:
    """The unit system the report is shown in (``si`` unless set)."""
    return _display["system"]


def display_factor(name: str) -> float:
    """The factor from a value of ``name`` as stored (SI and the name's unit) to the one
    shown in the report's unit system (1 in SI)."""
    if _display["system"] == "si":
        return 1.0
    return OILFIELD_UNITS.get(stored_unit(name), ("", 1.0))[1]


def unit_of(name: str) -> str:
    """The unit of a parameter or metric name as the report shows it ("–" when
    dimensionless, "" when unknown): its stored unit, or that unit in oilfield units."""
    unit = stored_unit(name)
    if _display["system"] == "oilfield" and unit in OILFIELD_UNITS:
        return OILFIELD_UNITS[unit][0]
    return unit


def stored_unit(name: str) -> str:
    """The unit ``name``'s values are stored in ("–" when dimensionless, "" when unknown)."""
    if name in _NAME_UNITS:
        return _NAME_UNITS[name]
    leaf = name.rsplit(".", 1)[-1]
    for suffix, unit in _SUFFIX_UNITS:
        if leaf.endswith(suffix) and len(leaf) > len(suffix):
            return unit
    return ""


def pretty_name(name: str) -> str:
    """A short human name without the unit: ``rock.wob_kn`` → ``Target WOB``."""
    if name in _PRETTY:
        return _PRETTY[name]
    group, _, leaf = name.rpartition(".")
    for suffix, _unit in _SUFFIX_UNITS:
        if leaf.endswith(suffix) and len(leaf) > len(suffix):
            leaf = leaf[: -len(suffix)]
            break
    words = (group.replace("_", " ") + " " if group else "") + leaf.replace("_", " ")
    return upper_first(words)


def axis_label(name: str) -> str:
    """Axis label with unit, e.g. ``Target WOB [kN]``; string-valued names get none."""
    unit = unit_of(name)
    return f"{pretty_name(name)} [{unit}]" if unit else pretty_name(name)


def short_value(name: str, value: object) -> str:
    """``value`` with its unit for legends and captions: ``120 kN``."""
    return with_unit(format_number(value), name)


def with_unit(text: str, name: str) -> str:
    """A number already written out, followed by the unit of ``name``: ``120 kN``; alone when
    the name has no unit or is dimensionless, or the number is missing (``–``)."""
    unit = unit_of(name)
    return f"{text} {unit}" if unit and unit != "–" and text != "–" else text


def format_number(value: object, digits: int = 4) -> str:
    """Numbers to ``digits`` significant figures (the report's stated rounding); others as text."""
    if value is None:
        return "–"
    if isinstance(value, bool | np.bool_):  # before the numbers: a numpy bool is not a 1
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value:  # NaN
            return "–"
        if value.is_integer() and abs(value) < 1e15:
            return str(int(value))
        return f"{value:.{digits}g}"
    try:
        as_float = float(value)  # type: ignore[arg-type]  # numpy scalars
    except (TypeError, ValueError):
        return str(value)
    if hasattr(value, "dtype") and getattr(value.dtype, "kind", "") in "iu":
        return str(int(as_float))
    return format_number(as_float, digits)
