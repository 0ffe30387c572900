"""Values with units at the edges: ``rock.wob_kn: 30 klbf`` is read as 133.45 kN.

A value given as text with a unit (in a study, a ``--config`` file or ``--set``) is
converted once, when it is read, into the unit the parameter's name states
(:func:`pipeline.model.parameters.parameter_unit`); run ids hash the converted number.
The conversion is pint's, with a few oilfield names added (``klbf``, ``ppg``, ``ppf``).
pint is imported only when a value carries a unit, so commands that never see one do
not pay for it (about a second on a cold start).
"""

from __future__ import annotations

import functools
from typing import Any

from pipeline.errors import ParameterError
from pipeline.model.parameters import parameter_unit

#: Oilfield names pint does not define: kilo-pound-force, pounds per US gallon, per foot.
OILFIELD_UNITS = (
    "klbf = 1000 * force_pound",
    "ppg = pound / gallon",
    "ppf = pound / foot",
)

#: Units to suggest for each unit a parameter is in (any of the same kind converts).
EXAMPLES = {
    "kN": "N, kN, lbf, klbf",
    "N": "N, kN, lbf, klbf",
    "mm": "mm, m, in, ft",
    "m": "m, mm, in, ft",
    "kg": "kg, t, lb",
    "kg/m**3": "kg/m³, g/cm³, ppg, lb/ft³",
    "rpm": "rpm, rad/s, Hz",
    "rad/s": "rad/s, rpm, Hz",
    "N*m": "N·m, kN·m, ft·lbf",
    "kN*m": "kN·m, N·m, ft·lbf",
    "Pa": "Pa, GPa, psi",
    "s": "s, min, h",
    "kg*m**2": "kg·m², lb·ft²",
}


@functools.cache
def _registry() -> Any:
    import pint  # lazy: only a value with a unit needs it

    registry: Any = pint.UnitRegistry()
    for definition in OILFIELD_UNITS:
        registry.define(definition)
    return registry


def _plain_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def has_unit(raw: object) -> bool:
    """True for text that is not a plain number but starts like one (``30 klbf``)."""
    if not isinstance(raw, str) or _plain_number(raw):
        return False
    stripped = raw.strip()
    return bool(stripped) and (stripped[0].isdigit() or stripped[0] in "+-.")


def convert(name: str, raw: object, key: str | None = None) -> object:
    """``raw`` in the unit of parameter (or section key) ``name`` if it carries a unit, else
    unchanged. ``key`` names it in errors (default ``name``)."""
    if not has_unit(raw):
        return raw
    text = str(raw).strip()
    label = key or name
    unit = parameter_unit(name)
    if unit is None:
        raise ParameterError(f"`{label}` is a pure number and takes no unit, got {text!r}")
    registry = _registry()
    import pint

    try:
        quantity = registry.Quantity(text)
    except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError):
        raise ParameterError(
            f"`{label}`: cannot read {text!r} as a number with a unit; allowed units: "
            f"{EXAMPLES.get(unit, unit)}"
        ) from None
    if not isinstance(quantity, registry.Quantity):  # "5" parsed as a bare number
        return raw
    try:
        value = float(quantity.to(unit).magnitude)
    except pint.errors.DimensionalityError:
        raise ParameterError(
            f"`{label}`: {text!r} is in {quantity.units:~P}, not a unit of the kind "
            f"{unit.replace('**', '^')} is; allowed units: {EXAMPLES.get(unit, unit)}"
        ) from None
    return value
