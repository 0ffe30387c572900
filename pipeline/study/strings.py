"""String files and section lists as study values; ``--config`` files of dotted names.

A section list (``string.sections``) is a value like any other:

- inline, a YAML list of sections (``name``, ``length_m``, ``od_mm``, ``id_mm``, optional
  ``density_kg_m3``, ``youngs_modulus_pa``, ``shear_modulus_pa``, ``tool_joint``);
- ``{ref: NAME}`` (or, on the command line, just ``NAME``): the ``string.sections`` of
  the string file ``strings/NAME.yaml`` (a path ending in ``.yaml`` is taken as it is);
- in a ``grid:`` or ``zip:`` axis, a list of such values: ``[{ref: a}, {ref: b}, []]``
  (``[]``: the uniform pipe of ``string.outer_radius_m`` …).

Numbers in a section may carry units (``od_mm: 5 in``). The value a run records (its
``overrides`` and results column) is the list's canonical JSON, sections in order with
their numbers in the units the keys name, so the same string always gets the same run
id. A ``--config`` file is a mapping of dotted names to values, as a study's ``base:``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import ParameterError
from pipeline.model.parameters import SECTION_KEYS, TOOL_JOINT_KEYS, parameter_spec
from pipeline.study.units import convert

#: Where ``{ref: NAME}`` looks for ``NAME.yaml``: the working directory's ``strings/``,
#: then the one shipped beside the package.
STRING_DIRS = (Path("strings"), Path(__file__).resolve().parents[2] / "strings")
SECTIONS = "string.sections"


def string_file(name: str) -> Path:
    """The string file of a ``ref``: a path to a ``.yaml`` file, or ``strings/NAME.yaml``."""
    if name.endswith((".yaml", ".yml")):
        if Path(name).is_file():
            return Path(name)
        raise ParameterError(f"`{SECTIONS}`: no string file {name}")
    for folder in STRING_DIRS:
        path = folder / f"{name}.yaml"
        if path.is_file():
            return path
    shipped = sorted({p.stem for folder in STRING_DIRS for p in folder.glob("*.yaml")})
    raise ParameterError(
        f"`{SECTIONS}`: unknown string {name!r}; strings: {', '.join(shipped) or 'none'}"
    )


def _read_yaml(path: Path) -> Any:
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as error:
        raise ParameterError(f"{path}: cannot read: {error}") from None
    except yaml.YAMLError as error:
        raise ParameterError(f"{path}: invalid YAML: {' '.join(str(error).split())}") from None


def _referenced(name: str) -> object:
    path = string_file(name)
    data = _read_yaml(path)
    if not isinstance(data, Mapping) or SECTIONS not in data:
        raise ParameterError(f"{path}: a string file sets `{SECTIONS}`")
    return data[SECTIONS]


def _converted(i: int, section: object) -> object:
    """A section mapping with its numbers' units converted (other problems are the model's)."""
    if not isinstance(section, Mapping):
        return section
    name = section.get("name")
    label = f"{SECTIONS}[{i}]" + (f" ({name})" if isinstance(name, str) else "")
    out: dict[str, object] = {}
    for key, raw in section.items():
        if key == "tool_joint" and isinstance(raw, Mapping):
            out[key] = {
                k: convert(str(k), v, f"{label}.tool_joint.{k}") if k in TOOL_JOINT_KEYS else v
                for k, v in raw.items()
            }
        elif key in SECTION_KEYS and key != "name":
            out[str(key)] = convert(str(key), raw, f"{label}.{key}")
        else:
            out[str(key)] = raw
    return out


def sections_value(raw: object) -> str:
    """The canonical JSON text of a section list given inline, as ``{ref: NAME}``, as a
    name, or as JSON text; raises :class:`ParameterError` naming the section."""
    if isinstance(raw, Mapping):
        if set(raw) != {"ref"} or not isinstance(raw["ref"], str):
            raise ParameterError(
                f"`{SECTIONS}` is a list of sections or {{ref: NAME}} of a string file, "
                f"got {dict(raw)!r}"
            )
        raw = _referenced(raw["ref"])
    elif isinstance(raw, str):
        text = raw.strip()
        raw = json.loads(text) if text.startswith("[") else _referenced(text)
    if raw is None:
        raw = []
    if not isinstance(raw, list):
        raise ParameterError(f"`{SECTIONS}` must be a list of sections, got {raw!r}")
    converted = [_converted(i, s) for i, s in enumerate(raw)]
    spec = parameter_spec(SECTIONS)
    from pipeline.model.parameters import coerce_value

    coerce_value(spec, converted)  # every section checked here, with its name in errors
    return json.dumps(converted, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def axis_sections(raw: object) -> tuple[str, ...]:
    """The values of a ``string.sections`` axis: a list of section lists or references."""
    if not isinstance(raw, list) or not raw:
        raise ParameterError(
            f"an axis over `{SECTIONS}` is a list of values such as [{{ref: a}}, {{ref: b}}]"
        )
    return tuple(sections_value(item) for item in raw)


def value_of(name: str, raw: object, key: str | None = None) -> object:
    """``raw`` as the parameter ``name`` takes it from YAML or the command line: units
    converted, section lists resolved (:func:`sections_value`)."""
    if name == SECTIONS:
        return sections_value(raw)
    return convert(name, raw, key)


def normalize_overrides(overrides: Mapping[str, object]) -> dict[str, object]:
    """Dotted-name ``overrides`` with units converted and section lists resolved."""
    out: dict[str, object] = {}
    for name, raw in overrides.items():
        parameter_spec(str(name))  # an unknown name: the close matches
        out[str(name)] = value_of(str(name), raw)
    return out


def load_config(path: Path | str) -> dict[str, object]:
    """A ``--config`` file: a YAML mapping of dotted names to values (a study's ``base:``),
    converted and checked; a problem raises naming the file and the key."""
    path = Path(path)
    data = _read_yaml(path)
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ParameterError(f"{path}: a config file is a mapping of dotted names to values")
    out: dict[str, object] = {}
    for name, raw in data.items():
        try:
            spec = parameter_spec(str(name))
            if isinstance(raw, list | Mapping) and spec.type is not tuple:
                raise ParameterError(f"`{name}` takes one value, got {raw!r}")
            out[spec.name] = value_of(spec.name, raw)
        except ParameterError as error:
            where = "" if f"`{name}" in str(error) else f"{name}: "
            raise ParameterError(f"{path}: {where}{error}") from None
    return out
