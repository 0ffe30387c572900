"""Axis values and run points: the ``grid``, ``zip`` and ``sample`` sections of a study.

Axis value forms (registry :data:`AXIS_FORMS`, one signature each):

- a list of values, whose entries may themselves be forms (concatenated in order):
  ``[0, {logspace: [3, 5, 9]}]``;
- ``{linspace: [a, b, n]}``: ``n >= 1`` values from ``a`` to ``b`` inclusive (numpy's);
- ``{logspace: [a, b, n]}``: ``n >= 1`` values from ``10**a`` to ``10**b`` (numpy's, decades);
- ``{range: [a, b, step]}``: ``a, a + step, ...`` up to ``b``; ``b`` is included when
  ``(b - a) / step`` is within 1e-9 (relative) of an integer. ``step`` must be non-zero
  and point from ``a`` to ``b``. All-integer arguments give integers.

Generated floats are rounded to 12 significant digits, so that ``{range: [0, 1, 0.1]}``
gives ``0.3`` and not ``0.30000000000000004``: the values a table shows are the values run.

Sampling (registry :data:`SAMPLERS`): ``sobol`` (scrambled, :class:`scipy.stats.qmc.Sobol`)
or ``lhs`` (:class:`scipy.stats.qmc.LatinHypercube`), seeded, scaled to each range.
Sobol's ``n`` need not be a power of 2: the first ``n`` points of the sequence are
taken with ``random(n)`` and scipy's balance warning is silenced (the points are still
low-discrepancy, only not perfectly balanced). Integer parameters are rounded to the
nearest integer (so the two end values get half the weight of the inner ones).
"""

from __future__ import annotations

import difflib
import inspect
import itertools
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.errors import ParameterError
from pipeline.model.parameters import ParameterSpec, coerce_value, parameter_spec
from pipeline.study._problem import SpecProblem, check_keys, mapping

Value = float | int | str
Point = dict[str, Value]

#: ``(args, key, limit) -> values``; ``limit`` bounds how many values a form may make.
AxisForm = Callable[[Sequence[object], str, int], list[float | int]]

_RANGE_TOLERANCE = 1e-9
_SIGNIFICANT_DIGITS = 12


def _limit_text(limit: int) -> str:
    return f"the limit of {limit} runs (raise it with --max-runs)"


def number(raw: object, key: str) -> float | int:
    """A finite int or float; numeric strings are accepted (YAML 1.1 reads ``1e4`` as text)."""
    if isinstance(raw, bool) or not isinstance(raw, int | float | str):
        raise SpecProblem(key, f"expected a number, got {raw!r}")
    value: float | int
    if isinstance(raw, str):
        try:
            value = float(raw)
        except ValueError:
            raise SpecProblem(key, f"expected a number, got {raw!r}") from None
    else:
        value = raw
    if not math.isfinite(value):
        raise SpecProblem(key, f"expected a finite number, got {raw!r}")
    return value


def count(raw: object, key: str, minimum: int = 1) -> int:
    """An integer ``>= minimum`` (an integer-valued float such as ``30.0`` is accepted)."""
    value = raw if isinstance(raw, int) and not isinstance(raw, bool) else None
    if isinstance(raw, float) and raw.is_integer():
        value = int(raw)
    if value is None or value < minimum:
        raise SpecProblem(key, f"expected an integer >= {minimum}, got {raw!r}")
    return value


def _tidy(value: float) -> float:
    return float(f"{value:.{_SIGNIFICANT_DIGITS}g}")


def _three(args: Sequence[object], key: str, form: str, names: str) -> Sequence[object]:
    if isinstance(args, str) or not isinstance(args, Sequence) or len(args) != 3:
        raise SpecProblem(key, f"{form} expects a list [{names}], got {args!r}")
    return args


def _spaced(args: Sequence[object], key: str, limit: int, form: str) -> tuple[float, float, int]:
    a_raw, b_raw, n_raw = _three(args, key, form, "start, stop, n")
    start, stop = number(a_raw, f"{key}.{form}[0]"), number(b_raw, f"{key}.{form}[1]")
    n = count(n_raw, f"{key}.{form}[2]")
    if n > limit:
        raise SpecProblem(key, f"{form} of {n} values is more than {_limit_text(limit)}")
    return float(start), float(stop), n


def _linspace(args: Sequence[object], key: str, limit: int) -> list[float | int]:
    start, stop, n = _spaced(args, key, limit, "linspace")
    return [_tidy(v) for v in np.linspace(start, stop, n).tolist()]


def _logspace(args: Sequence[object], key: str, limit: int) -> list[float | int]:
    start, stop, n = _spaced(args, key, limit, "logspace")
    if max(start, stop) > 300:
        raise SpecProblem(key, f"logspace exponents must be at most 300, got {list(args)!r}")
    return [_tidy(v) for v in np.logspace(start, stop, n).tolist()]


def _range(args: Sequence[object], key: str, limit: int) -> list[float | int]:
    raws = _three(args, key, "range", "start, stop, step")
    start, stop, step = (number(r, f"{key}.range[{i}]") for i, r in enumerate(raws))
    if step == 0 or (stop - start) * step < 0:
        direction = "> 0" if stop >= start else "< 0"
        raise SpecProblem(
            key,
            f"range step must be non-zero and {direction} to go from {start} to {stop}, got {step}",
        )
    steps = (stop - start) / step
    nearest = round(steps)
    lands = abs(steps - nearest) <= _RANGE_TOLERANCE * max(1.0, abs(steps))
    last = int(nearest if lands else math.floor(steps))
    if last + 1 > limit:
        raise SpecProblem(key, f"range of {last + 1} values is more than {_limit_text(limit)}")
    if all(isinstance(v, int) for v in (start, stop, step)):
        return [int(start + i * step) for i in range(last + 1)]
    values: list[float | int] = [_tidy(start + i * step) for i in range(last + 1)]
    if lands:
        values[-1] = float(stop)  # exactly the stop the user wrote, not start + k * step
    return values


#: Named axis forms, ``{name: [args]}`` in YAML.
AXIS_FORMS: dict[str, AxisForm] = {"linspace": _linspace, "logspace": _logspace, "range": _range}


def _form_values(raw: Mapping[object, object], key: str, limit: int) -> list[float | int]:
    if len(raw) != 1:
        raise SpecProblem(
            key,
            f"an axis form has exactly one key out of {', '.join(AXIS_FORMS)}, "
            f"got {', '.join(map(str, raw)) or 'none'}",
        )
    ((name, args),) = raw.items()
    if name not in AXIS_FORMS:
        close = difflib.get_close_matches(str(name), AXIS_FORMS, n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise SpecProblem(
            key,
            f"unknown axis form {name!r}{hint}; allowed: a list, "
            + ", ".join(f"{{{f}: [...]}}" for f in AXIS_FORMS),
        )
    return AXIS_FORMS[name](args, key, limit)  # type: ignore[arg-type]


def raw_axis_values(raw: object, key: str, limit: int) -> list[object]:
    """The values an axis entry stands for, before coercion to the parameter's type."""
    if isinstance(raw, Mapping):
        return list(_form_values(raw, key, limit))
    if isinstance(raw, list):
        values: list[object] = []
        for i, item in enumerate(raw):
            if isinstance(item, Mapping):
                values.extend(_form_values(item, f"{key}[{i}]", limit))
            elif isinstance(item, list):
                raise SpecProblem(f"{key}[{i}]", "nested lists are not allowed in an axis")
            else:
                values.append(item)
        return values
    raise SpecProblem(
        key,
        f"a single value {raw!r} is not an axis (use base: for fixed values); "
        "allowed: a list, " + ", ".join(f"{{{f}: [...]}}" for f in AXIS_FORMS),
    )


def spec_for(name: object, key: str) -> ParameterSpec:
    """The parameter spec of a dotted name, or a problem naming the close matches."""
    try:
        return parameter_spec(str(name))
    except ParameterError as error:
        raise SpecProblem(key, str(error)) from None


def coerce(spec: ParameterSpec, raw: object, key: str) -> Value:
    """``raw`` as the parameter's type (via :func:`coerce_value`), or a problem at ``key``.

    A number with a unit is converted first, and a section list is kept as its canonical
    JSON text (:func:`pipeline.study.strings.value_of`).
    """
    from pipeline.study.strings import SECTIONS, value_of

    try:
        raw = value_of(spec.name, raw, key)
        if spec.name == SECTIONS:
            coerce_value(spec, raw)  # checked; the run records the text
            return str(raw)
        return coerce_value(spec, raw)
    except ParameterError as error:
        raise SpecProblem(key, str(error)) from None


def parse_axis(name: object, raw: object, key: str, limit: int) -> tuple[Value, ...]:
    """The coerced values of one axis (non-empty)."""
    spec = spec_for(name, key)
    if spec.type is tuple:  # string.sections: a list of section lists or {ref: NAME}
        from pipeline.study.strings import axis_sections

        try:
            return axis_sections(raw)
        except ParameterError as error:
            raise SpecProblem(key, str(error)) from None
    raws = raw_axis_values(raw, key, limit)
    if not raws:
        raise SpecProblem(key, "an axis needs at least one value, got none")
    if len(raws) > limit:
        raise SpecProblem(key, f"{len(raws)} values are more than {_limit_text(limit)}")
    return tuple(coerce(spec, v, f"{key}[{i}]") for i, v in enumerate(raws))


def grid_points(axes: Mapping[str, tuple[Value, ...]]) -> list[Point]:
    """Cartesian product of the axes, in their order, the last axis varying fastest."""
    names = list(axes)
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*axes.values())]


def zip_points(axes: Mapping[str, tuple[Value, ...]]) -> list[Point]:
    """The i-th point takes the i-th value of every axis (equal lengths checked by the caller)."""
    names = list(axes)
    return [dict(zip(names, combo, strict=True)) for combo in zip(*axes.values(), strict=True)]


def _rng_keyword(cls: type) -> str:
    # scipy >= 1.15 spells the seed `rng`; older versions only know `seed`.
    return "rng" if "rng" in inspect.signature(cls).parameters else "seed"


def _sobol(d: int, n: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc  # lazy: scipy.stats costs seconds at every CLI start

    engine = qmc.Sobol(d, scramble=True, **{_rng_keyword(qmc.Sobol): np.random.default_rng(seed)})
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*balance properties of Sobol")
        return engine.random(n)


def _lhs(d: int, n: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc

    kw = {_rng_keyword(qmc.LatinHypercube): np.random.default_rng(seed)}
    return qmc.LatinHypercube(d, **kw).random(n)


#: Quasi-random designs ``(dimensions, n, seed) -> array (n, dimensions) in [0, 1)``.
SAMPLERS: dict[str, Callable[[int, int, int], np.ndarray]] = {"sobol": _sobol, "lhs": _lhs}


@dataclass(frozen=True)
class SampleDesign:
    """A validated ``sample`` section."""

    method: str
    n: int
    seed: int
    ranges: dict[str, tuple[float | int, float | int]]  #: parameter -> (low, high)
    kinds: dict[str, type]  #: parameter -> float or int


def sample_points(design: SampleDesign) -> list[Point]:
    """``design.n`` points scaled to the ranges; integer parameters rounded."""
    names = list(design.ranges)
    unit = SAMPLERS[design.method](len(names), design.n, design.seed)
    points: list[Point] = [{} for _ in range(design.n)]
    for j, name in enumerate(names):
        low, high = design.ranges[name]
        column = low + unit[:, j] * (high - low)
        for point, value in zip(points, column.tolist(), strict=True):
            point[name] = int(round(value)) if design.kinds[name] is int else float(value)
    return points


def product_points(*parts: list[Point] | None) -> list[Point]:
    """Product of point lists (``None`` = section absent), the last part varying fastest."""
    present = [p for p in parts if p is not None]
    return [
        {k: v for point in combo for k, v in point.items()} for combo in itertools.product(*present)
    ]


_SAMPLE_KEYS = ("method", "n", "seed", "ranges")


def _bound(spec: ParameterSpec, raw: object, key: str) -> float | int:
    value = coerce(spec, number(raw, key), key)
    return float(value) if spec.type is float else int(value)


def parse_sample(raw: object, key: str, limit: int) -> SampleDesign:
    """Validate a ``sample`` section: ``method``, ``n``, ``seed`` (default 0) and ``ranges``."""
    section = mapping(raw, key, optional=False)
    check_keys(section, _SAMPLE_KEYS, key)
    for required in ("method", "n", "ranges"):
        if required not in section:
            raise SpecProblem(
                f"{key}.{required}", "missing; sample needs method, n and ranges (seed is optional)"
            )
    method = section["method"]
    if method not in SAMPLERS:
        raise SpecProblem(f"{key}.method", f"must be one of {', '.join(SAMPLERS)}, got {method!r}")
    n = count(section["n"], f"{key}.n")
    if n > limit:
        raise SpecProblem(f"{key}.n", f"{n} samples are more than {_limit_text(limit)}")
    seed = count(section.get("seed", 0), f"{key}.seed", minimum=0)
    ranges_raw = mapping(section["ranges"], f"{key}.ranges", optional=False)
    if not ranges_raw:
        raise SpecProblem(f"{key}.ranges", "needs at least one parameter: [low, high]")
    ranges: dict[str, tuple[float | int, float | int]] = {}
    kinds: dict[str, type] = {}
    for name, bounds in ranges_raw.items():
        where = f"{key}.ranges.{name}"
        spec = spec_for(name, where)
        if spec.type is str:
            raise SpecProblem(
                where,
                f"`{spec.name}` takes one of {', '.join(spec.choices or ())}; "
                "sample only numeric parameters and put choices in grid:",
            )
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise SpecProblem(where, f"expected [low, high], got {bounds!r}")
        low, high = (_bound(spec, b, f"{where}[{i}]") for i, b in enumerate(bounds))
        if not low < high:
            raise SpecProblem(where, f"expected [low, high] with low < high, got {bounds!r}")
        ranges[spec.name] = (low, high)
        kinds[spec.name] = spec.type
    return SampleDesign(str(method), n, seed, ranges, kinds)
