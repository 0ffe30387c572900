"""One run of a study (its id, the parameters the study set, the resolved model), and a
study's points made runs with the checks every run passes.

Its own module so that the section modules (optimize, sweep, sensitivity), the kinds
and the study types can all use it without importing one another.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from pipeline.errors import ParameterError
from pipeline.model.parameters import ModelParams, build_params
from pipeline.study._problem import SpecProblem
from pipeline.study.budget import DEFAULT_RUN_MEMORY_GIB, check_run, memory_key
from pipeline.study.expand import Point, Value
from pipeline.study.hashing import RunIds

_DOTTED = re.compile(r"[a-z_]+\.[a-z0-9_]+")


@dataclass(frozen=True)
class RunSpec:
    """One run of a study.

    ``overrides`` holds, under dotted names, every parameter the study sets in
    ``base`` or varies, with the value of this run (already coerced to the
    parameter's type); ``params`` is the fully resolved, validated model.
    ``run_id`` is the hash of ``params`` (all parameters) and the model version.
    """

    run_id: str
    overrides: dict[str, float | int | str]
    params: ModelParams


def point_runs(
    base: dict[str, Value],
    points: list[Point],
    key_of: Mapping[str, str],
    timeseries_dt_s: float | None,
    max_run_memory_gib: float = DEFAULT_RUN_MEMORY_GIB,
) -> tuple[RunSpec, ...]:
    """The runs of ``{**base, **point}`` for every point, their parameters built and
    checked (:func:`~pipeline.study.budget.check_run`), their ids distinct; ``key_of``
    says where the study sets each parameter (for the messages)."""
    runs: list[RunSpec] = []
    index_of: dict[str, int] = {}
    base_params = _valid_base(base)
    ids = RunIds(base_params)
    for i, point in enumerate(points):
        overrides = {**base, **point}
        try:
            params = _point_params(base_params, base, point)
        except ParameterError as error:
            raise SpecProblem(
                _blamed_key(str(error), key_of), f"{error} ({_describe(i, len(points), point)})"
            ) from None
        check_run(
            params,
            max_run_memory_gib=max_run_memory_gib,
            timeseries_dt_s=timeseries_dt_s,
            memory_key=memory_key(key_of),
            where=_describe(i, len(points), point),
        )
        run_id = ids.run_id(params, overrides if base_params is _DEFAULTS else point)
        if run_id in index_of:
            first = index_of[run_id]
            axis_keys = [k for k in key_of.values() if not k.startswith("base.")]
            raise SpecProblem(
                axis_keys[0].split(".")[0] if axis_keys else "base",
                f"runs {first + 1} and {i + 1} have identical parameters "
                f"({_describe(i, len(points), point)}); remove the repeated point",
            )
        index_of[run_id] = i
        runs.append(RunSpec(run_id=run_id, overrides=overrides, params=params))
    return tuple(runs)


#: The reference operating point: the base of a study whose base is not valid alone.
_DEFAULTS = build_params()


def _valid_base(base: Mapping[str, Value]) -> ModelParams:
    """The study's base parameters, or the defaults if the base alone is not valid (its
    points then override what is wrong, or their runs give the error)."""
    try:
        return build_params(base)
    except ParameterError:
        return _DEFAULTS


def _point_params(base_params: ModelParams, base: Mapping[str, Value], point: Point) -> ModelParams:
    """The parameters of ``{**base, **point}``: the point's groups replaced in the base's
    parameters (the same values and checks as building them all again, a quarter of the
    time on a 1 000-run grid), or all built again when that fails, so that the error is
    the one the whole run's parameters give."""
    if base_params is not _DEFAULTS:
        try:
            return base_params.with_overrides(point)
        except ParameterError:
            pass
    return build_params({**base, **point})


def _blamed_key(message: str, key_of: Mapping[str, str]) -> str:
    """The key path of the first parameter a ParameterError names that the study sets."""
    for name in _DOTTED.findall(message):
        if name in key_of:
            return key_of[name]
    return next(iter(key_of.values()), "base")


def _describe(i: int, n: int, point: Point) -> str:
    values = ", ".join(f"{name}={value!r}" for name, value in point.items())
    return f"run {i + 1} of {n}" + (f": {values}" if values else "")


@dataclass
class Expansion:
    """What the sections every study shares (base, grid, zip, sample, outputs) hand the
    study's kind, to expand its own section into runs (see :mod:`pipeline.study.kinds`)."""

    data: Mapping[object, object]  #: the study file's mapping
    base: dict[str, Value]
    points: list[Point]  #: grid × zip × sample (one empty point when none is given)
    designed: bool  #: grid, zip or sample given
    key_of: dict[str, str]  #: where the study sets each parameter (claimed so far)
    claim: Callable[[str, str], None]  #: claim a parameter for a key (set once only)
    max_runs: int
    max_run_memory_gib: float
    timeseries_dt_s: float | None  #: the histories' step, None when none are kept

    def varied(self, points: list[Point]) -> dict[str, tuple[Value, ...]]:
        """Every claimed parameter ``points`` vary, with its distinct values in order."""
        return {
            name: tuple(dict.fromkeys(point[name] for point in points))
            for name in self.key_of
            if name not in self.base and (not points or name in points[0])
        }

    def runs(self, points: list[Point]) -> tuple[RunSpec, ...]:
        """The runs of ``points`` over the base, checked (:func:`point_runs`)."""
        return point_runs(
            self.base, points, self.key_of, self.timeseries_dt_s, self.max_run_memory_gib
        )


def _no_fields(runs: tuple[RunSpec, ...]) -> dict[str, object]:
    return {}


@dataclass(frozen=True)
class Expanded:
    """A kind's expansion: the varied axes, its runs (built once the report's maps are
    checked against the axes), and the fields of the StudySpec it sets from them."""

    axes: dict[str, tuple[Value, ...]]
    runs: Callable[[], tuple[RunSpec, ...]]
    fields: Callable[[tuple[RunSpec, ...]], dict[str, object]] = _no_fields
