"""The sections of a real string, top to bottom: their keys, their parsing from YAML or the
command line (errors name the section), and how a mesh's elements are shared among them.

:mod:`pipeline.model.parameters` re-exports what the other rooms use (they may import
that module only).
"""

from __future__ import annotations

import dataclasses
import heapq
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from pipeline.errors import ParameterError

#: The keys of one section in YAML, on the command line and in run ids (user units).
SECTION_KEYS = (
    "name", "length_m", "od_mm", "id_mm", "density_kg_m3", "youngs_modulus_pa",
    "shear_modulus_pa", "viscous_damping_axial", "viscous_damping_torsional", "tool_joint",
)  # fmt: skip
TOOL_JOINT_KEYS = ("od_mm", "id_mm", "length_m", "spacing_m")


@dataclass(frozen=True)
class ToolJoint:
    """The tool joints of a section: a short upset of larger diameter every ``spacing_m``."""

    outer_radius_m: float
    inner_radius_m: float
    length_m: float  #: length of one joint's upset (box and pin together) [m]
    spacing_m: float  #: distance between consecutive joints (9.1 m for range-2 pipe) [m]


@dataclass(frozen=True)
class Section:
    """One uniform length of the string (drill pipe, heavy-weight pipe, collars), top to bottom.

    ``None`` material properties take the string's (``string.density_kg_m3`` …).
    """

    name: str
    length_m: float
    outer_radius_m: float
    inner_radius_m: float
    density_kg_m3: float | None = None
    youngs_modulus_pa: float | None = None
    shear_modulus_pa: float | None = None
    tool_joint: ToolJoint | None = None
    #: the mud's drag on this section, per metre (None: the string's
    #: ``viscous_damping_axial`` / ``viscous_damping_torsional``) [N s/m per m], [N m s/rad per m]
    viscous_damping_axial: float | None = None
    viscous_damping_torsional: float | None = None

    @property
    def area_m2(self) -> float:
        return math.pi * (self.outer_radius_m**2 - self.inner_radius_m**2)

    @property
    def polar_moment_m4(self) -> float:
        return 0.5 * math.pi * (self.outer_radius_m**4 - self.inner_radius_m**4)


def _section_error(i: int, name: object, detail: str) -> ParameterError:
    label = f"string.sections[{i}]" + (f" ({name})" if isinstance(name, str) and name else "")
    return ParameterError(f"`{label}`: {detail}")


def _section_number(i: int, name: object, key: str, raw: object, *, positive: bool) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float | str):
        raise _section_error(i, name, f"{key} must be a number, got {raw!r}")
    try:
        value = float(raw)
    except ValueError:
        raise _section_error(i, name, f"{key} must be a number, got {raw!r}") from None
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        bound = "> 0" if positive else ">= 0"
        raise _section_error(i, name, f"{key} must be a finite number {bound}, got {raw!r}")
    return value


def _diameters(i: int, name: object, raw: Mapping[str, object], what: str) -> tuple[float, float]:
    od = _section_number(i, name, f"{what}od_mm", raw.get("od_mm"), positive=True)
    inner = _section_number(i, name, f"{what}id_mm", raw.get("id_mm", 0.0), positive=False)
    if inner >= od:
        raise _section_error(
            i, name, f"{what}id_mm ({inner:g}) must be smaller than {what}od_mm ({od:g})"
        )
    return od / 2000.0, inner / 2000.0


def _section_from_mapping(i: int, raw: object) -> Section:
    if not isinstance(raw, Mapping):
        raise _section_error(i, None, f"a section is a mapping of {', '.join(SECTION_KEYS)}")
    name = raw.get("name")
    unknown = [str(k) for k in raw if k not in SECTION_KEYS]
    if unknown:
        raise _section_error(
            i, name, f"unknown key {unknown[0]!r}; allowed: {', '.join(SECTION_KEYS)}"
        )
    if not isinstance(name, str) or not name.strip():
        raise _section_error(i, None, f"every section needs a name (text), got {name!r}")
    missing = [k for k in ("length_m", "od_mm") if k not in raw]
    if missing:
        raise _section_error(i, name, f"{missing[0]} is missing")
    length = _section_number(i, name, "length_m", raw["length_m"], positive=True)
    outer, inner = _diameters(i, name, raw, "")
    material = {
        key: _section_number(i, name, key, raw[key], positive=True)
        for key in ("density_kg_m3", "youngs_modulus_pa", "shear_modulus_pa")
        if raw.get(key) is not None
    } | {
        key: _section_number(i, name, key, raw[key], positive=False)
        for key in ("viscous_damping_axial", "viscous_damping_torsional")
        if raw.get(key) is not None
    }
    joint = None
    tj = raw.get("tool_joint")
    if tj is not None:
        if not isinstance(tj, Mapping):
            raise _section_error(
                i, name, f"tool_joint is a mapping of {', '.join(TOOL_JOINT_KEYS)}"
            )
        bad = [str(k) for k in tj if k not in TOOL_JOINT_KEYS] + [
            k for k in TOOL_JOINT_KEYS if k not in tj
        ]
        if bad:
            raise _section_error(
                i, name, f"tool_joint needs exactly the keys {', '.join(TOOL_JOINT_KEYS)}"
            )
        j_outer, j_inner = _diameters(i, name, tj, "tool_joint.")
        j_length = _section_number(i, name, "tool_joint.length_m", tj["length_m"], positive=True)
        spacing = _section_number(i, name, "tool_joint.spacing_m", tj["spacing_m"], positive=True)
        if j_length >= spacing:
            raise _section_error(
                i, name, f"tool_joint.length_m ({j_length:g}) must be shorter than "
                f"tool_joint.spacing_m ({spacing:g})",
            )  # fmt: skip
        joint = ToolJoint(j_outer, j_inner, j_length, spacing)
    return Section(name.strip(), length, outer, inner, tool_joint=joint, **material)


def parse_sections(raw: object) -> tuple[Section, ...]:
    """``string.sections`` from its YAML form: a list of mappings (or their JSON text), or
    sections already built. Lengths in m, diameters in mm, as the keys say."""
    if isinstance(raw, str):
        try:
            raw = json.loads(raw) if raw.strip() else []
        except ValueError:
            raise ParameterError(
                f"`string.sections` must be a list of sections, got {raw[:60]!r}"
            ) from None
    if isinstance(raw, tuple) and all(isinstance(s, Section) for s in raw):
        return raw
    if not isinstance(raw, list | tuple):
        raise ParameterError(f"`string.sections` must be a list of sections, got {raw!r}")
    return tuple(
        s if isinstance(s, Section) else _section_from_mapping(i, s) for i, s in enumerate(raw)
    )


def sections_data(sections: tuple[Section, ...]) -> list[dict[str, Any]]:
    """The sections as plain data in SI (the run id's canonical form): ``dataclasses.asdict``,
    without the keys added later while unset (so earlier run ids stay)."""
    later = ("viscous_damping_axial", "viscous_damping_torsional")
    return [
        {k: v for k, v in dataclasses.asdict(s).items() if not (k in later and v is None)}
        for s in sections
    ]


def element_counts(
    lengths_m: Sequence[float], n_elements: int, element_length_m: float = 0.0
) -> list[int]:
    """Elements per section: ``element_length_m > 0`` gives ``ceil(L_i / h)`` each (at least
    one); otherwise ``n_elements`` in all, handed out one at a time to the section whose
    elements are currently the longest (ties to the upper one), each section starting with
    one. With one section this is ``[n_elements]``."""
    if element_length_m > 0.0:
        return [
            max(1, math.ceil(length / element_length_m * (1.0 - 1e-12))) for length in lengths_m
        ]
    counts = [1] * len(lengths_m)
    heap = [(-length, i) for i, length in enumerate(lengths_m)]
    heapq.heapify(heap)
    for _ in range(n_elements - len(lengths_m)):
        _, i = heapq.heappop(heap)
        counts[i] += 1
        heapq.heappush(heap, (-lengths_m[i] / counts[i], i))
    return counts
