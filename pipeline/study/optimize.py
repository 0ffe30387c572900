"""Optimization studies: the ``optimize:`` section, its objective and constraints.

A study's ``optimize`` section reads::

    optimize:
      variables: {excitation.frequency_rad_s: [0.05, 2.0], excitation.amplitude_kn: [0, 40]}
      objective: {maximize: rop_mean_m_h}          # or {minimize: metric}
      subject_to: {stick_slip_severity: {max: 0.8}, wob_min_kn: {min: 0}}
      budget: 400          # evaluations (stored runs count, computed or not)
      seed: 1              # the sampler's seed: the same seed asks the same points
      batch: 8             # evaluations asked at once and run in parallel (default 8)

A constraint is ``{min: a}``, ``{max: b}``, both, or ``true``/``false`` for a flag
column (such as ``valid``). Every variable is real-valued with ``low < high``; the
study's ``base`` sets everything else. ``grid``, ``zip`` or ``sample`` beside
``optimize`` may vary only the variables, inside their bounds: their points are the
optimizer's first evaluations (a starting design), counted in the budget.

The *reference point* is the study's base with every variable at its model default;
it is always evaluated (as the first evaluation when it lies inside the bounds, else
beside the budget), so the report can set the optimum against it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from pipeline.errors import ParameterError
from pipeline.model.parameters import build_params
from pipeline.study._problem import SpecProblem, check_keys, mapping
from pipeline.study.expand import Point, Value, count
from pipeline.study.hashing import run_id_for
from pipeline.study.sensitivity import check_metric, parse_ranges
from pipeline.study.types import RunSpec

_KEYS = ("variables", "objective", "subject_to", "budget", "seed", "batch")
DIRECTIONS = ("maximize", "minimize")
_BOUND_KEYS = ("min", "max")
DEFAULT_BATCH = 8


@dataclass(frozen=True)
class Objective:
    """What the optimizer seeks: a metric and a direction."""

    metric: str
    direction: str  #: "maximize" | "minimize"

    def value(self, row: Mapping[str, object]) -> float:
        """The objective of a stored row as a float (NaN when missing or not a number)."""
        return _as_float(row.get(self.metric))

    def better(self, a: float, b: float) -> bool:
        """True when ``a`` beats ``b`` (NaN never does)."""
        if math.isnan(a):
            return False
        if math.isnan(b):
            return True
        return a > b if self.direction == "maximize" else a < b

    def describe(self) -> str:
        return f"{self.direction} {self.metric}"


@dataclass(frozen=True)
class Constraint:
    """One ``subject_to`` entry: bounds on a metric, or the required value of a flag."""

    metric: str
    minimum: float | None = None
    maximum: float | None = None
    flag: bool | None = None  #: required value of a boolean column

    def violation(self, row: Mapping[str, object]) -> float:
        """How far ``row`` is from satisfying this (<= 0: satisfied; inf: no value)."""
        raw = row.get(self.metric)
        if self.flag is not None:
            if raw is None or (isinstance(raw, float) and math.isnan(raw)):
                return math.inf
            return 0.0 if bool(raw) == self.flag else 1.0
        value = _as_float(raw)
        if math.isnan(value):
            return math.inf
        excess = -math.inf
        if self.minimum is not None:
            excess = max(excess, self.minimum - value)
        if self.maximum is not None:
            excess = max(excess, value - self.maximum)
        return excess

    def describe(self) -> str:
        if self.flag is not None:
            return f"{self.metric} is {str(self.flag).lower()}"
        if self.minimum is not None and self.maximum is not None:
            return f"{self.minimum:g} <= {self.metric} <= {self.maximum:g}"
        if self.minimum is not None:
            return f"{self.metric} >= {self.minimum:g}"
        return f"{self.metric} <= {self.maximum:g}"


def _as_float(raw: object) -> float:
    if raw is None or isinstance(raw, str):
        return math.nan
    try:
        return float(raw)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


@dataclass(frozen=True)
class OptimizeSpec:
    """A validated ``optimize`` section, with the runs it starts from."""

    variables: dict[str, tuple[float, float]]  #: name -> (low, high)
    objective: Objective
    constraints: tuple[Constraint, ...]
    budget: int
    seed: int
    batch: int
    base: dict[str, Value]  #: the study's base (every evaluation starts from it)
    reference: RunSpec  #: the base with every variable at its model default
    initial: tuple[Point, ...] = ()  #: starting design (grid/zip/sample points)

    @property
    def reference_in_bounds(self) -> bool:
        return all(
            low <= float(self.reference.overrides[name]) <= high
            for name, (low, high) in self.variables.items()
        )

    def feasible(self, row: Mapping[str, object]) -> bool:
        """True for an ok row that satisfies every constraint and has an objective value."""
        if row.get("status") != "ok" or math.isnan(self.objective.value(row)):
            return False
        return all(c.violation(row) <= 0 for c in self.constraints)

    def violations(self, row: Mapping[str, object]) -> list[float]:
        """Each constraint's violation (<= 0 satisfied), as Optuna's constraints take them."""
        return [c.violation(row) for c in self.constraints]

    def run_for(self, values: Mapping[str, float]) -> RunSpec:
        """The run of the base with the variables at ``values``.

        Raises
        ------
        ParameterError
            If the point is not a valid model (a bound the model refuses).
        """
        overrides: dict[str, Value] = {**self.base, **values}
        params = build_params(overrides)
        return RunSpec(run_id=run_id_for(params), overrides=overrides, params=params)


def parse_objective(raw: object, key: str, metric_names: Sequence[str]) -> Objective:
    """``{maximize: metric}`` or ``{minimize: metric}``."""
    section = mapping(raw, key, optional=False)
    if len(section) != 1 or next(iter(section)) not in DIRECTIONS:
        raise SpecProblem(
            key, f"expected {{maximize: metric}} or {{minimize: metric}}, got {dict(section)!r}"
        )
    ((direction, metric),) = section.items()
    check_metric(metric, f"{key}.{direction}", metric_names)
    return Objective(str(metric), str(direction))


def parse_subject_to(
    raw: object, key: str, metric_names: Sequence[str], flag_names: Sequence[str] = ()
) -> tuple[Constraint, ...]:
    """``{metric: {min: a, max: b}, flag: true, ...}`` (an empty section is no constraint)."""
    constraints: list[Constraint] = []
    for metric, bound in mapping(raw, key).items():
        where = f"{key}.{metric}"
        check_metric(metric, where, [*metric_names, *flag_names])
        if isinstance(bound, bool):
            constraints.append(Constraint(str(metric), flag=bound))
            continue
        if metric in flag_names:
            raise SpecProblem(where, f"`{metric}` is a flag: write true or false, got {bound!r}")
        limits = mapping(bound, where, optional=False)
        check_keys(limits, _BOUND_KEYS, where)
        if not limits:
            raise SpecProblem(where, "expected {min: a}, {max: b} or both")
        values: dict[str, float] = {}
        for name, value in limits.items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise SpecProblem(f"{where}.{name}", f"expected a number, got {value!r}")
            if not math.isfinite(value):
                raise SpecProblem(f"{where}.{name}", f"expected a finite number, got {value!r}")
            values[str(name)] = float(value)
        if "min" in values and "max" in values and not values["min"] <= values["max"]:
            raise SpecProblem(where, f"empty range: min {values['min']:g} > max {values['max']:g}")
        constraints.append(Constraint(str(metric), values.get("min"), values.get("max")))
    return tuple(constraints)


def parse_optimize(
    raw: object,
    key: str,
    base: Mapping[str, Value],
    initial: Sequence[Point],
    metric_names: Sequence[str],
    flag_names: Sequence[str] = (),
) -> OptimizeSpec:
    """Validate an ``optimize`` section against the study's ``base`` and starting points."""
    section = mapping(raw, key, optional=False)
    check_keys(section, _KEYS, key)
    for required in ("variables", "objective", "budget"):
        if required not in section:
            raise SpecProblem(
                f"{key}.{required}",
                "missing; optimize needs variables, objective and budget "
                "(subject_to, seed and batch are optional)",
            )
    variables = parse_ranges(section["variables"], f"{key}.variables")
    for name in variables:
        if name in base:
            raise SpecProblem(
                f"{key}.variables.{name}",
                f"`{name}` is also set in base; a variable takes its values from the optimizer",
            )
    objective = parse_objective(section["objective"], f"{key}.objective", metric_names)
    constraints = parse_subject_to(
        section.get("subject_to"), f"{key}.subject_to", metric_names, flag_names
    )
    budget = count(section["budget"], f"{key}.budget", minimum=1)
    seed = count(section.get("seed", 0), f"{key}.seed", minimum=0)
    batch = count(section.get("batch", DEFAULT_BATCH), f"{key}.batch", minimum=1)
    for i, point in enumerate(initial):
        for name, value in point.items():
            if name not in variables:
                raise SpecProblem(
                    key,
                    f"grid, zip and sample beside optimize may vary only its variables "
                    f"({', '.join(variables)}); `{name}` is not one (put it in base)",
                )
            low, high = variables[name]
            if not low <= float(value) <= high:
                raise SpecProblem(
                    key,
                    f"starting point {i + 1} has {name} = {value!r}, outside the variable's "
                    f"bounds [{low:g}, {high:g}]",
                )
    if len(initial) > budget:
        raise SpecProblem(
            f"{key}.budget",
            f"{budget} evaluations cannot hold the {len(initial)} starting points of "
            "grid/zip/sample; raise the budget",
        )
    from pipeline.model.parameters import PARAMETERS

    defaults = {name: PARAMETERS[name].default for name in variables}
    try:
        reference_overrides: dict[str, Value] = {**base, **defaults}
        params = build_params(reference_overrides)
    except ParameterError as error:  # pragma: no cover - base was validated already
        raise SpecProblem("base", str(error)) from None
    reference = RunSpec(run_id_for(params), reference_overrides, params)
    return OptimizeSpec(
        variables=variables,
        objective=objective,
        constraints=constraints,
        budget=budget,
        seed=seed,
        batch=batch,
        base=dict(base),
        reference=reference,
        initial=tuple(initial),
    )
