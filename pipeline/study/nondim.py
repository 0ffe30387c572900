"""A study written in Aarsnes & van de Wouw's non-dimensional numbers (``nondim.*`` keys).

``base``, ``grid`` and ``zip`` may set ``nondim.<number>`` (the numbers of
:mod:`pipeline.study.nondim_numbers`: ``c_bar``, ``eta_a``, ``eta_t``, ``k_a``, ``beta``,
``w_f``, ``omega0`` and ``v0`` or ``w0``). :func:`resolve` rewrites such a
document into model parameters before anything else reads it: each number becomes
the one parameter it sets (``omega0`` → ``top_drive.target_rpm``, ``v0`` →
``top_drive.feed_rate_m_h``, …), computed with the study's dimensional base
(string, bit radius and blades, ε, σ, γ), and an axis of a number becomes the
axis of that parameter, value by value. The numbers that set the scales
(``c_bar``, ``eta_a``, ``eta_t``, ``w_f``) are one value each, in ``base``.
:func:`with_columns` then adds every run's numbers to its parameters, so its row
carries them as columns (``nondim.omega0``, ``nondim.v0``, …).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from pipeline.errors import ParameterError
from pipeline.model.parameters import build_params
from pipeline.study._problem import SpecProblem
from pipeline.study.expand import number, raw_axis_values
from pipeline.study.nondim_numbers import NUMBERS, PREFIX, SCALE_NUMBERS, from_nondim, to_nondim

#: The parameter each number that may vary sets.
SETS = {
    "k_a": "rock.cutting_inclination",
    "beta": "bit.friction",
    "omega0": "top_drive.target_rpm",
    "v0": "top_drive.feed_rate_m_h",
    "w0": "rock.wob_kn",
}
_SECTIONS = ("base", "grid", "zip")


def resolve(data: Mapping[Any, Any], max_runs: int) -> Mapping[Any, Any]:
    """``data`` (a parsed study document) with its ``nondim.*`` keys turned into parameters.

    A document without them is returned unchanged (the same object). Raises
    :class:`~pipeline.study._problem.SpecProblem` at the offending key.
    """
    found: dict[str, tuple[str, Any]] = {}  # short name → (section, raw)
    for section in _SECTIONS:
        entries = data.get(section)
        if not isinstance(entries, Mapping):
            continue
        for key, raw in entries.items():
            if isinstance(key, str) and key.startswith(PREFIX):
                short = key[len(PREFIX) :]
                if short not in NUMBERS:
                    allowed = ", ".join(PREFIX + n for n in NUMBERS)
                    raise SpecProblem(f"{section}.{key}", f"unknown number; allowed: {allowed}")
                if short in found:
                    raise SpecProblem(f"{section}.{key}", f"`{key}` is already set at "
                                      f"{found[short][0]}.{key}")  # fmt: skip
                found[short] = (section, raw)
    if not found:
        return data
    values: dict[str, float] = {}
    axes: dict[str, list[float]] = {}
    for short, (section, raw) in found.items():
        key = f"{section}.{PREFIX}{short}"
        if section == "base":
            values[short] = float(number(raw, key))
            continue
        if short in SCALE_NUMBERS:
            raise SpecProblem(key, f"{PREFIX}{short} sets the scales of the other numbers: "
                              "give it one value in base")  # fmt: skip
        raws = raw_axis_values(raw, key, max_runs)
        axes[short] = [float(number(v, f"{key}[{i}]")) for i, v in enumerate(raws)]
        if not axes[short]:
            raise SpecProblem(key, "an axis needs at least one value, got none")
        values[short] = axes[short][0]
    sets = {SETS[s] for s in found if s in SETS} | {"string.shear_modulus_pa"}
    dimensional = {k: v for k, v in _entries(data, "base").items() if not str(k).startswith(PREFIX)}
    for section in _SECTIONS:
        for key in _entries(data, section):
            if key in sets or (key in _FIXED and not str(key).startswith(PREFIX)):
                raise SpecProblem(f"{section}.{key}", "is set by the nondim.* numbers of this "
                                  "study; remove one of them")  # fmt: skip
    try:
        base_params = build_params(dimensional)
    except ParameterError:
        return data  # the base's own error is reported where the base is read
    first_key = f"base.{PREFIX}{next(iter(values))}"
    try:
        converted = from_nondim(base_params, values)
    except ParameterError as error:
        raise SpecProblem(_blame(str(error), found) or first_key, str(error)) from None
    out: dict[Any, Any] = dict(data)
    out["base"] = {**dimensional, **{k: v for k, v in converted.items()
                                     if k not in {SETS[s] for s in axes}}}  # fmt: skip
    for section in ("grid", "zip"):
        entries = _entries(data, section)
        if not entries:
            continue
        rewritten: dict[Any, Any] = {}
        for key, raw in entries.items():
            if not str(key).startswith(PREFIX):
                rewritten[key] = raw
                continue
            short = str(key)[len(PREFIX) :]
            column: list[float] = []
            for i, value in enumerate(axes[short]):
                try:
                    column.append(float(from_nondim(base_params, {**values, short: value})
                                        [SETS[short]]))  # fmt: skip
                except ParameterError as error:
                    raise SpecProblem(f"{section}.{key}[{i}]", str(error)) from None
            rewritten[SETS[short]] = column
        out[section] = rewritten
    return out


#: Parameters the front end always sets (the reference model's ends and law).
_FIXED = ("bit.law", "top_drive.controller", "top_drive.axial", "string.viscous_damping_axial",
          "string.viscous_damping_torsional", "bit.wear_flat_m")  # fmt: skip


def with_columns(runs: tuple[Any, ...]) -> tuple[Any, ...]:
    """``runs`` with every run's non-dimensional numbers added to its recorded parameters."""
    out = []
    for run in runs:
        numbers = to_nondim(run.params)
        columns = {PREFIX + k: v for k, v in numbers.items() if not math.isnan(v)}
        out.append(dataclasses.replace(run, overrides={**run.overrides, **columns}))
    return tuple(out)


def _entries(data: Mapping[Any, Any], section: str) -> Mapping[Any, Any]:
    entries = data.get(section)
    return entries if isinstance(entries, Mapping) else {}


def _blame(message: str, found: Mapping[str, tuple[str, Any]]) -> str | None:
    for short, (section, _) in found.items():
        if f"`{PREFIX}{short}`" in message:
            return f"{section}.{PREFIX}{short}"
    return None
