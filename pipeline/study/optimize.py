"""Optimization studies: the ``optimize:`` section, its objective and constraints.

A study's ``optimize`` section reads::

    optimize:
      variables: {excitation.frequency_rad_s: [0.05, 2.0], excitation.amplitude_kn: [0, 40]}
      objective: {maximize: rop_mean_m_h}          # or {minimize: metric}
      subject_to: {stick_slip_severity: {max: 0.8}, settled: true}
      budget: 400          # evaluations (stored runs count, computed or not)
      seed: 1              # the sampler's seed: the same seed asks the same points
      batch: 8             # evaluations asked at once and run in parallel (default 8)

The objective and constraints are those of :mod:`pipeline.study.objective` (a
constraint is ``{min: a}``, ``{max: b}`` or both on a number, ``true``/``false`` on a
flag, ``{in: [...]}``/``{not_in: [...]}`` on a label); whatever ``subject_to`` says, a
feasible run is also ``valid`` and not ``stalled``. Every variable is real-valued with
``low < high``; the study's ``base`` sets everything else. ``grid``, ``zip`` or
``sample`` beside ``optimize`` may vary only the variables, inside their bounds: their
points are the optimizer's first evaluations (a starting design), counted in the budget.

The *reference point* is the study's base with every variable at its model default;
it is always evaluated (as the first evaluation when it lies inside the bounds, else
beside the budget), so the report can set the optimum against it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from pipeline.errors import ParameterError
from pipeline.model.parameters import build_params
from pipeline.study._problem import SpecProblem, check_keys, mapping
from pipeline.study.expand import Point, Value, count
from pipeline.study.hashing import run_id_for
from pipeline.study.objective import Constraint, Objective, parse_constraint, parse_objective
from pipeline.study.run import Expanded, Expansion, RunSpec
from pipeline.study.sensitivity import parse_ranges

_KEYS = ("variables", "objective", "subject_to", "budget", "seed", "batch")
DEFAULT_BATCH = 8


def objective_value(objective: Objective, row: Mapping[str, object]) -> float:
    """The objective metric of a stored row as a float (NaN when missing or not a number)."""
    return _as_float(row.get(objective.metric))


def better(objective: Objective, a: float, b: float) -> bool:
    """True when ``a`` beats ``b`` for ``objective`` (NaN never does)."""
    if math.isnan(a):
        return False
    if math.isnan(b):
        return True
    return a < b if objective.ascending else a > b


def violation(constraint: Constraint, row: Mapping[str, object]) -> float:
    """How far ``row`` is from meeting ``constraint``: <= 0 met, > 0 not (1 for flags and
    labels, the excess for bounds), :data:`math.inf` when the row has no usable value.

    Meets exactly when :meth:`Constraint.holds` does on a table of that row.
    """
    raw = row.get(constraint.metric)
    if constraint.equals is not None:
        if type(raw).__name__ not in ("bool", "bool_"):
            return math.inf
        return 0.0 if bool(raw) == constraint.equals else 1.0
    if constraint.one_of is not None or constraint.none_of is not None:
        if not isinstance(raw, str):
            return math.inf
        allowed = constraint.one_of is None or raw in constraint.one_of
        return 0.0 if allowed and raw not in (constraint.none_of or ()) else 1.0
    value = _as_float(raw)
    if math.isnan(value):
        return math.inf
    excess = 0.0
    if constraint.min is not None:
        excess = max(excess, constraint.min - value)
    if constraint.max is not None:
        excess = max(excess, value - constraint.max)
    return excess


def _as_float(raw: object) -> float:
    if raw is None or isinstance(raw, str | bool):
        return math.nan
    try:
        return float(raw)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


@dataclass(frozen=True)
class OptimizeSpec:
    """A validated ``optimize`` section, with the runs it starts from."""

    variables: dict[str, tuple[float, float]]  #: name -> (low, high)
    objective: Objective  #: its ``subject_to`` holds the section's ``subject_to``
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

    @property
    def goal(self) -> str:
        """``maximize rop_mean_m_h`` (the constraints are :attr:`constraints`)."""
        return f"{self.objective.sense} {self.objective.metric}"

    @property
    def constraints(self) -> tuple[Constraint, ...]:
        """Every condition of a feasible run: valid and not stalled, then ``subject_to``."""
        return tuple(dict.fromkeys(self.objective.constraints))  # `valid: true` said twice

    def value(self, row: Mapping[str, object]) -> float:
        """The objective of ``row`` (NaN when it has none)."""
        return objective_value(self.objective, row)

    def feasible(self, row: Mapping[str, object]) -> bool:
        """True for an ok row that meets every constraint and has an objective value.

        The same rows as :func:`pipeline.study.objective.feasible` selects from a table.
        """
        if row.get("status") != "ok" or math.isnan(self.value(row)):
            return False
        return all(v <= 0 for v in self.violations(row))

    def violations(self, row: Mapping[str, object]) -> list[float]:
        """Each constraint's violation (<= 0 met), as Optuna's constraints take them."""
        return [violation(c, row) for c in self.constraints]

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


def _objective(raw: object, subject_to: object, key: str) -> Objective:
    """The section's ``objective`` with its ``subject_to``, parsed by the objective module."""
    section = mapping(raw, f"{key}.objective", optional=False)
    if "subject_to" in section:
        raise SpecProblem(
            f"{key}.objective.subject_to", f"write the constraints at {key}.subject_to"
        )
    objective = parse_objective({**section, "subject_to": {}}, f"{key}.objective")
    constraints = tuple(
        parse_constraint(name, value, f"{key}.subject_to.{name}")
        for name, value in mapping(subject_to, f"{key}.subject_to").items()
    )
    return dataclasses.replace(objective, subject_to=constraints)


def parse_optimize(
    raw: object, key: str, base: Mapping[str, Value], initial: Sequence[Point]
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
    for name, bounds in variables.items():  # both ends must be values the model accepts
        for end in bounds:
            try:
                build_params({**base, name: end})
            except ParameterError as error:
                raise SpecProblem(f"{key}.variables.{name}", str(error)) from None
    objective = _objective(section["objective"], section.get("subject_to"), key)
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
        budget=budget,
        seed=seed,
        batch=batch,
        base=dict(base),
        reference=reference,
        initial=tuple(initial),
    )


def expand_optimize(context: Expansion) -> Expanded:
    """The ``optimize`` kind: its variables vary over their bounds; its runs are the
    starting design (grid/zip/sample points), the rest are asked as it runs."""
    points = context.points if context.designed else []
    optimize = parse_optimize(context.data["optimize"], "optimize", context.base, points)
    if optimize.budget > context.max_runs:
        raise SpecProblem(
            "optimize.budget",
            f"{optimize.budget} evaluations are more than the limit of {context.max_runs} "
            "runs (raise it with --max-runs)",
        )
    axes: dict[str, tuple[Value, ...]] = dict(optimize.variables)
    return Expanded(axes, lambda: context.runs(points), lambda _: {"optimize": optimize})
