"""What "best" means for a study: one metric to maximize or minimize, subject to constraints.

A study's ``report:`` section may name an objective::

    report:
      objective:
        maximize: rop_mean_m_h              # or minimize: <metric>
        subject_to:                         # optional
          stick_slip_severity: {max: 0.5}   # numbers: min and/or max
          settled: true                     # flags: true or false
          regime: {not_in: [stick-slip]}    # labels: in or not_in a list

Whatever the objective says, only finished runs that are ``valid`` and not
``stalled`` can be best: a run whose numbers cannot be believed never heads a
table. Without ``subject_to`` the constraints are :data:`DEFAULT_CONSTRAINTS`
(regime not stick-slip, and the :data:`VIBRATION_LIMITS`: ROP spread, stick-slip
severity, WOB swing and lift-off margin); an empty ``subject_to: {}`` keeps only the
required ones. The default objective, :data:`DEFAULT_OBJECTIVE`, maximizes the mean
ROP among valid, not stalled, not stick-slip runs within those limits, and among runs
whose mean ROP is within :data:`TIE_PERCENT` of the fastest (no real gain) prefers the
steadiest (the smallest ROP spread).

Besides the stored metrics a constraint may bound the ratios in :data:`DERIVED_METRICS`
(``wob_swing``, ``lift_off_margin``), computed from stored columns when needed.

:func:`feasible`, :func:`rank` and :func:`pareto_front` are pure functions of a
summary table (one row per run, as ``summary.parquet``). A constraint on a
column the table lacks fails for every run; a missing flag or a NaN number fails.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from pipeline.metrics import BOOL_METRICS, NUMERIC_METRICS, REGIMES, TEXT_METRICS
from pipeline.study._problem import SpecProblem, check_keys, mapping

if TYPE_CHECKING:
    import pandas as pd

SENSES = ("maximize", "minimize")
NUMBER_KEYS = ("min", "max")
LABEL_KEYS = ("in", "not_in")
#: Labels a text metric may be compared with (None: any text).
LABEL_VALUES: dict[str, tuple[str, ...] | None] = {"regime": REGIMES, "excitation_locking": None}


@dataclass(frozen=True)
class DerivedMetric:
    """A ratio of stored metrics that an objective may bound (never stored itself)."""

    name: str
    meaning: str  #: one line, as :data:`pipeline.metrics.names.METRIC_MEANINGS` words a metric
    inputs: tuple[str, ...]  #: the stored metrics it is computed from
    compute: Callable[..., Any]  #: ``compute(*columns)``, one array per input

    def column(self, summary: pd.DataFrame) -> pd.Series:
        """Its value per row of ``summary`` (NaN where an input is missing or undefined)."""
        import numpy as np
        import pandas as pd

        if not all(name in summary.columns for name in self.inputs):
            return pd.Series(np.nan, index=summary.index)
        columns = [pd.to_numeric(summary[n], errors="coerce").astype(float) for n in self.inputs]
        with np.errstate(divide="ignore", invalid="ignore"):
            values = self.compute(*columns)
        return pd.Series(values, index=summary.index).where(lambda v: np.isfinite(v))


def _swing(low: Any, high: Any, mean: Any) -> Any:
    return (high - low) / mean.where(mean > 0)


def _margin(low: Any, mean: Any) -> Any:
    return low / mean.where(mean > 0)


#: Ratios of stored metrics a constraint may bound, by name.
DERIVED_METRICS: dict[str, DerivedMetric] = {
    d.name: d
    for d in (
        DerivedMetric(
            "wob_swing",
            "WOB swing relative to its mean: (highest − lowest WOB) / mean WOB in the window",
            ("wob_min_kn", "wob_max_kn", "wob_mean_kn"),
            _swing,
        ),
        DerivedMetric(
            "lift_off_margin",
            "lift-off margin: lowest WOB / mean WOB in the window (0: the bit leaves the rock)",
            ("wob_min_kn", "wob_mean_kn"),
            _margin,
        ),
    )
}


def metric_column(summary: pd.DataFrame, metric: str) -> pd.Series:
    """Column ``metric`` of ``summary``, or its value computed from stored columns when it
    is one of :data:`DERIVED_METRICS` (None: neither)."""
    if metric in summary.columns:
        return summary[metric]
    derived = DERIVED_METRICS.get(metric)
    if derived is None:
        return None  # type: ignore[return-value]
    return derived.column(summary)


@dataclass(frozen=True)
class Constraint:
    """One condition on a metric: bounds on a number, a flag's value, or allowed labels."""

    metric: str
    min: float | None = None
    max: float | None = None
    equals: bool | None = None  #: for a flag
    one_of: tuple[str, ...] | None = None  #: for a label: allowed values
    none_of: tuple[str, ...] | None = None  #: for a label: excluded values

    def holds(self, summary: pd.DataFrame) -> pd.Series:
        """Boolean Series over ``summary``'s rows: True where the condition holds."""
        import pandas as pd

        column = metric_column(summary, self.metric)
        if column is None:
            return pd.Series(False, index=summary.index)
        if self.equals is not None:
            return column.map(lambda v: _is_flag(v) and bool(v) == self.equals).astype(bool)
        if self.one_of is not None or self.none_of is not None:
            allowed, excluded = self.one_of, self.none_of or ()
            return column.map(
                lambda v: (
                    isinstance(v, str) and (allowed is None or v in allowed) and v not in excluded
                )
            ).astype(bool)
        values = pd.to_numeric(column, errors="coerce")
        mask = values.notna()
        if self.min is not None:
            mask &= values >= self.min
        if self.max is not None:
            mask &= values <= self.max
        return mask.astype(bool)

    def describe(self) -> str:
        """The condition in words, with the metric's column name (``stalled is false``)."""
        if self.equals is not None:
            return f"{self.metric} is {'true' if self.equals else 'false'}"
        if self.one_of is not None:
            return f"{self.metric} in {{{', '.join(self.one_of)}}}"
        if self.none_of is not None:
            return f"{self.metric} not in {{{', '.join(self.none_of)}}}"
        parts = []
        if self.min is not None:
            parts.append(f"{self.metric} >= {self.min:g}")
        if self.max is not None:
            parts.append(f"{self.metric} <= {self.max:g}")
        return " and ".join(parts)


def _is_flag(value: object) -> bool:
    return type(value).__name__ in ("bool", "bool_")


#: Every "best" run is one whose numbers can be believed.
REQUIRED_CONSTRAINTS: tuple[Constraint, ...] = (
    Constraint("valid", equals=True),
    Constraint("stalled", equals=False),
)
#: The vibration limits of an objective that gives no ``subject_to``: a recommended run
#: drills without a large ROP swing, without the bit nearly stopping, and with the WOB
#: neither swinging by more than its mean nor falling near lift-off. A study changes them
#: under ``report.objective.subject_to`` (which then replaces all of them).
VIBRATION_LIMITS: tuple[Constraint, ...] = (
    Constraint("rop_cv", max=0.25),
    Constraint("stick_slip_severity", max=1.2),
    Constraint("wob_swing", max=1.0),
    Constraint("lift_off_margin", min=0.25),
)
#: The constraints of an objective that gives no ``subject_to``.
DEFAULT_CONSTRAINTS: tuple[Constraint, ...] = (
    Constraint("regime", none_of=("stick-slip",)),
    *VIBRATION_LIMITS,
)
#: Runs whose metric is within this share [%] of the best one's bring no real gain over
#: it: the default objective ranks them by :data:`TIE_BREAK` instead.
TIE_PERCENT = 0.1
#: What decides among runs of no real difference in the objective's metric (smaller first).
TIE_BREAK = "rop_std_m_h"


@dataclass(frozen=True)
class Objective:
    """Maximize or minimize ``metric`` among the runs that meet every constraint."""

    metric: str = "rop_mean_m_h"
    sense: str = "maximize"  #: maximize | minimize
    subject_to: tuple[Constraint, ...] = DEFAULT_CONSTRAINTS
    #: among runs within :data:`TIE_PERCENT` of the best value, the smallest of this
    #: metric ranks first (None: the metric alone decides)
    tie_break: str | None = None

    @property
    def constraints(self) -> tuple[Constraint, ...]:
        """:data:`REQUIRED_CONSTRAINTS` followed by ``subject_to``."""
        return (*REQUIRED_CONSTRAINTS, *self.subject_to)

    @property
    def ascending(self) -> bool:
        """True when smaller values of ``metric`` are better."""
        return self.sense == "minimize"

    def describe(self) -> str:
        """One line: ``maximize rop_mean_m_h among finished runs with valid is true, …``.

        Column names, as queries and the optimizer's manifest need them; the report's
        prose words it for an engineer (``pipeline.report.words.objective``).
        """
        conditions = ", ".join(c.describe() for c in self.constraints)
        text = f"{self.sense} {self.metric} among finished runs with {conditions}"
        if self.tie_break:
            text += f"; within {TIE_PERCENT:g} % of the best, the smallest {self.tie_break}"
        return text


DEFAULT_OBJECTIVE = Objective(tie_break=TIE_BREAK)


def feasible(summary: pd.DataFrame, objective: Objective = DEFAULT_OBJECTIVE) -> pd.Series:
    """Boolean Series over ``summary``'s rows: finished, every constraint met, metric finite."""
    import pandas as pd

    mask = pd.Series(True, index=summary.index)
    if "status" in summary.columns:
        mask &= summary["status"] == "ok"
    for constraint in objective.constraints:
        mask &= constraint.holds(summary)
    mask &= Constraint(objective.metric).holds(summary)  # a number, not NaN
    return mask.astype(bool)


def rank(summary: pd.DataFrame, objective: Objective = DEFAULT_OBJECTIVE) -> pd.DataFrame:
    """The feasible rows of ``summary``, best first (ties keep the table's order)."""
    import pandas as pd

    rows = summary[feasible(summary, objective)]
    key = pd.to_numeric(rows[objective.metric], errors="coerce") if len(rows) else None
    if key is None:
        return rows
    order = key.sort_values(ascending=objective.ascending, kind="stable").index
    ranked = rows.loc[order]
    tie = objective.tie_break
    if tie is None or tie not in ranked.columns:
        return ranked
    best = float(key[order[0]])
    close = (key[order] - best).abs() <= abs(best) * TIE_PERCENT / 100.0
    ties = ranked[close.to_numpy()]
    steadiest = pd.to_numeric(ties[tie], errors="coerce").sort_values(kind="stable").index
    return pd.concat([ties.loc[steadiest], ranked[~close.to_numpy()]])


def pareto_front(
    summary: pd.DataFrame,
    maximize: str = "rop_mean_m_h",
    minimize: str = "stick_slip_severity",
) -> pd.DataFrame:
    """Runs of ``summary`` that no other believable run beats on both metrics.

    Only finished, valid, not stalled runs with both values finite take part. A
    run is on the front when no other has ``maximize`` at least as large and
    ``minimize`` at least as small, one of them strictly. Rows come ordered by
    ``minimize`` (ascending).
    """
    import pandas as pd

    pool_objective = Objective(metric=maximize, subject_to=(Constraint(minimize),))
    pool = summary[feasible(summary, pool_objective)]
    if pool.empty:
        return pool
    low = pd.to_numeric(pool[minimize], errors="coerce")
    high = pd.to_numeric(pool[maximize], errors="coerce")
    order = sorted(pool.index, key=lambda i: (low[i], -high[i]))
    front, best = [], -math.inf
    for i in order:
        if high[i] > best:
            front.append(i)
            best = high[i]
    return pool.loc[front]


# --------------------------------------------------------------------------- parsing


def parse_objective(raw: object, key: str = "report.objective") -> Objective:
    """An :class:`Objective` from its YAML mapping (``None`` gives :data:`DEFAULT_OBJECTIVE`).

    Raises
    ------
    SpecProblem
        Naming the key path and what is allowed (the study loader adds the file).
    """
    if raw is None:
        return DEFAULT_OBJECTIVE
    section = mapping(raw, key, optional=False)
    check_keys(section, (*SENSES, "subject_to"), key)
    senses = [s for s in SENSES if s in section]
    if len(senses) != 1:
        raise SpecProblem(
            key, f"give exactly one of maximize or minimize (a metric: {_numeric_list()})"
        )
    sense = senses[0]
    metric = section[sense]
    if metric not in NUMERIC_METRICS:
        raise SpecProblem(
            f"{key}.{sense}", f"{metric!r} is not a numeric metric; allowed: {_numeric_list()}"
        )
    if "subject_to" not in section:
        tie = TIE_BREAK if (metric, sense) == ("rop_mean_m_h", "maximize") else None
        return Objective(metric=str(metric), sense=sense, tie_break=tie)
    constraints = mapping(section["subject_to"], f"{key}.subject_to")
    return Objective(
        metric=str(metric),
        sense=sense,
        subject_to=tuple(
            _constraint(name, value, f"{key}.subject_to.{name}")
            for name, value in constraints.items()
        ),
    )


def _numeric_list() -> str:
    return ", ".join(NUMERIC_METRICS)


def parse_constraint(name: object, raw: object, key: str) -> Constraint:
    """One ``subject_to`` entry, ``name: raw`` at key path ``key`` (optimize: uses it too)."""
    return _constraint(name, raw, key)


def _constraint(name: object, raw: object, key: str) -> Constraint:
    metric = str(name)
    if metric in BOOL_METRICS:
        if not isinstance(raw, bool):
            raise SpecProblem(key, f"{metric} is a flag: give true or false, got {raw!r}")
        return Constraint(metric, equals=raw)
    if metric in TEXT_METRICS:
        return _label_constraint(metric, raw, key)
    if metric in NUMERIC_METRICS or metric in DERIVED_METRICS:
        bounds = mapping(raw, key, optional=False)
        check_keys(bounds, NUMBER_KEYS, key)
        if not bounds:
            raise SpecProblem(key, "give min, max or both")
        values: dict[str, float] = {}
        for bound in NUMBER_KEYS:
            if bound in bounds:
                value = bounds[bound]
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise SpecProblem(f"{key}.{bound}", f"expected a number, got {value!r}")
                if not math.isfinite(value):
                    raise SpecProblem(f"{key}.{bound}", f"expected a finite number, got {value!r}")
                values[bound] = float(value)
        if "min" in values and "max" in values and values["min"] > values["max"]:
            raise SpecProblem(key, f"min {values['min']:g} is larger than max {values['max']:g}")
        return Constraint(metric, min=values.get("min"), max=values.get("max"))
    allowed = ", ".join((*NUMERIC_METRICS, *DERIVED_METRICS, *BOOL_METRICS, *TEXT_METRICS))
    raise SpecProblem(key, f"unknown metric {metric!r}; allowed: {allowed}")


def _label_constraint(metric: str, raw: object, key: str) -> Constraint:
    choices = mapping(raw, key, optional=False)
    check_keys(choices, LABEL_KEYS, key)
    if len(choices) != 1:
        raise SpecProblem(key, f"{metric} is a label: give one of in or not_in, with a list")
    which, values = next(iter(choices.items()))
    where = f"{key}.{which}"
    if isinstance(values, str):
        values = [values]
    if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
        raise SpecProblem(where, f"expected a list of labels, got {values!r}")
    known = LABEL_VALUES.get(metric)
    for value in values:
        if known is not None and value not in known:
            raise SpecProblem(where, f"{value!r} is not a {metric}; allowed: {', '.join(known)}")
    labels = tuple(values)
    if which == "in":
        return Constraint(metric, one_of=labels)
    return Constraint(metric, none_of=labels)
