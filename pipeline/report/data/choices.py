"""Choices the report makes from the data: map pairs, panels, scales, representative runs."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline.report.data.results import StudyData, reference_point, shown_value
from pipeline.report.figures.scales import AxisScale
from pipeline.report.words.labels import (
    format_number,
    one_or_many,
    point_label,
    pretty_name,
    short_value,
    upper_first,
)
from pipeline.study.objective import rank

#: At most this many panels in one small-multiples map figure (two rows of four: the four
#: controller variants of a study at two values of ε).
MAX_PANELS = 8
#: At most this many lines in one sweep panel.
MAX_LINES = 8
#: Fewest distinct values an axis needs to be a map axis or a sweep's x axis.
MIN_MAP_VALUES = 3


def mappable(data: StudyData, name: str) -> bool:
    """Whether axis ``name`` has enough values (:data:`MIN_MAP_VALUES`) to span a map."""
    return len(axis_values(data, name)) >= MIN_MAP_VALUES


def map_pairs(data: StudyData) -> list[tuple[str, str]]:
    """The study's named maps, else every pair of varied numeric axes (study order).

    Pairs with an axis of fewer than :data:`MIN_MAP_VALUES` values are left out: two
    values per axis make a 2 × 2 "map" that a sweep plot shows better.
    """
    pairs = list(data.maps) or list(itertools.combinations(data.numeric_axes(), 2))
    return [(x, y) for x, y in pairs if mappable(data, x) and mappable(data, y)]


def sweep_axes(data: StudyData) -> list[str]:
    """Numeric axes with at least :data:`MIN_MAP_VALUES` values: each gets a sweep figure."""
    return [a for a in data.numeric_axes() if mappable(data, a)]


#: At most this many sweep figures per axis when its lines are split (one per value of ε…).
MAX_SWEEP_SPLITS = 4


def sweep_slices(data: StudyData, axis: str) -> list[dict[str, Any]]:
    """The other axes' values each sweep figure over ``axis`` holds ({} for one figure).

    While the combinations of the other axes fit :data:`MAX_LINES` lines, or the other
    axes are one factor, one figure draws them all. Otherwise each figure answers one
    question: its lines are one factor's levels (the last that is not numeric, such as
    the controller variants; else the one with fewest levels), a figure per level of the
    factors with few levels (while at most :data:`MAX_SWEEP_SPLITS` figures), and the
    rest held at the value nearest the reference point (their own maps show them all).
    """
    others = factors(data, [a for a in data.axes if a != axis])
    counts = {f: len(levels(data, f)) for f in others}
    combos = len(data.summary[[n for f in others for n in f]].drop_duplicates()) if others else 0
    if len(others) <= 1 or combos <= MAX_LINES:
        return [{}]
    numeric = pd.api.types.is_numeric_dtype
    words = [f for f in others if not all(numeric(data.summary[n]) for n in f)]
    lines = words[-1] if words else min(others, key=lambda f: (counts[f], others.index(f)))
    ref = reference_point()
    split: list[tuple[str, ...]] = []
    held: dict[str, Any] = {}
    n_figures = 1
    for factor in others:
        if factor == lines:
            continue
        if counts[factor] * n_figures <= MAX_SWEEP_SPLITS and counts[factor] <= MAX_LINES:
            split.append(factor)
            n_figures *= counts[factor]
            continue
        for name in factor:
            values = axis_values(data, name)
            held[name] = nearest_value(values, ref.get(name, values[0]))
    slices: list[dict[str, Any]] = [{}]
    for factor in split:
        slices = [{**s, **dict(zip(factor, level, strict=True))}
                  for s in slices for level in levels(data, factor)]  # fmt: skip
    return [{**s, **held} for s in slices]  # the split axes first: the titles name them first


def nearest_value(values: Sequence[Any], target: Any) -> Any:
    """The element of ``values`` closest to ``target`` (exact match for strings, else the first)."""
    if not values:
        raise ValueError("no values")
    if isinstance(target, str) or any(isinstance(v, str) for v in values):
        return target if target in values else values[0]
    return min(values, key=lambda v: (abs(float(v) - float(target)), float(v)))


def axis_values(data: StudyData, name: str) -> list[Any]:
    """Distinct values of axis ``name`` present in the results, sorted."""
    return sorted(data.summary[name].dropna().unique().tolist())


def study_order(data: StudyData, name: str) -> list[Any]:
    """Distinct values of axis ``name`` present in the results, in the study file's order
    (then any others, sorted): the reference PI first, as the study lists it."""
    present = axis_values(data, name)
    declared = [v for v in dict.fromkeys(data.axes.get(name, ())) if v in present]
    return declared + [v for v in present if v not in declared]


def factors(data: StudyData, names: Sequence[str]) -> list[tuple[str, ...]]:
    """``names`` grouped into the study's factors: axes zipped together (their runs hold
    fewer combinations of their values than the product, as a ``zip:`` block's do) form
    one factor; the others are a factor each. In study order."""
    groups: list[list[str]] = []
    for name in names:
        linked = [g for g in groups if any(_zipped(data, name, other) for other in g)]
        merged = [n for g in linked for n in g] + [name]
        groups = [g for g in groups if g not in linked] + [merged]
    order = {n: i for i, n in enumerate(names)}
    return sorted((tuple(sorted(g, key=order.__getitem__)) for g in groups),
                  key=lambda g: order[g[0]])  # fmt: skip


def _zipped(data: StudyData, a: str, b: str) -> bool:
    pairs = data.summary[[a, b]].dropna().drop_duplicates()
    return len(pairs) < len(axis_values(data, a)) * len(axis_values(data, b))


def levels(data: StudyData, factor: Sequence[str]) -> list[tuple[Any, ...]]:
    """The combinations of a factor's axes the runs hold, in the study file's order (a zip's
    rows in its order, as the study's runs expand; without the study file, as the summary
    first holds them; one axis: :func:`study_order`)."""
    if len(factor) == 1:
        return [(v,) for v in study_order(data, factor[0])]
    rows = data.summary[list(factor)].dropna().drop_duplicates()
    present = set(map(tuple, rows.to_numpy()))
    # The study's runs in expansion order: a zip's rows come in the order it lists them.
    runs = data.spec.runs if data.spec is not None else ()
    expanded = (tuple(shown_value(n, run.overrides.get(n)) for n in factor) for run in runs)
    found = [c for c in dict.fromkeys(expanded) if c in present]
    return found + [c for c in dict.fromkeys(map(tuple, rows.to_numpy())) if c not in found]


@dataclass(frozen=True)
class PanelPlan:
    """How a map over (x, y) splits: one panel per ``combos`` entry, other axes fixed."""

    x: str
    y: str
    multiples: tuple[str, ...]  #: axes that make the small multiples
    combos: tuple[tuple[Any, ...], ...]  #: values of ``multiples`` per panel ((),) for one panel
    fixed: dict[str, Any]  #: further varied axes held at one value
    #: panels per row: the levels of the last factor when the panels are two factors' grid
    columns: int = 0

    def describe(self) -> str:
        """One sentence on how extra axes were handled (empty for a plain two-axis map)."""
        parts = []
        if self.multiples:
            names = ", ".join(pretty_name(m) for m in self.multiples)
            if len(self.multiples) == 1:
                parts.append(f"one panel per value of {names}")
            else:  # a zip's rows, not every product of its axes
                parts.append(f"one panel per combination of {names} that the runs hold")
        if self.fixed:
            held = ", ".join(
                f"{pretty_name(k)} = {short_value(k, v)}" for k, v in self.fixed.items()
            )
            parts.append(f"other varied axes fixed at {held} (nearest the reference point)")
        if not parts:
            return ""
        text = "; ".join(parts)
        return upper_first(text) + "."

    def subset(self, frame: pd.DataFrame, combo: tuple[Any, ...]) -> pd.DataFrame:
        """The rows of ``frame`` in the panel of ``combo``."""
        mask = np.ones(len(frame), dtype=bool)
        for name, value in [*zip(self.multiples, combo, strict=True), *self.fixed.items()]:
            mask &= (frame[name] == value).to_numpy()
        return frame[mask]

    def panel_title(self, combo: tuple[Any, ...]) -> str:
        return point_label(self.multiples, combo)


def plan_panels(data: StudyData, x: str, y: str) -> PanelPlan:
    """Extra axes become small multiples while there are at most :data:`MAX_PANELS` panels.

    The other axes are taken greedily by :func:`factors` in study order (zipped axes
    together, so a zip's every row has its panel), each factor's levels in the study
    file's order; the rest are fixed at the value nearest the reference point. Panels of
    two or more factors are laid out a row per level of the first ones.
    """
    ref = reference_point()
    multiples: list[str] = []
    fixed: dict[str, Any] = {}
    combos: list[tuple[Any, ...]] = [()]
    last = 0
    for factor in factors(data, [a for a in data.axes if a not in (x, y)]):
        found = levels(data, factor)
        if len(combos) * len(found) <= MAX_PANELS:
            multiples.extend(factor)
            combos = [c + f for c in combos for f in found]
            last = len(found)
        else:
            for name in factor:
                values = axis_values(data, name)
                fixed[name] = nearest_value(values, ref.get(name, values[0]))
    if multiples:  # only the combinations some run has (fixed axes held)
        held = data.summary
        for name, value in fixed.items():
            held = held[held[name] == value]
        present = set(map(tuple, held[multiples].dropna().drop_duplicates().to_numpy()))
        combos = [c for c in combos if c in present] or combos
    rows = len(combos) // last if last else 1
    columns = last if 1 < rows and rows * last == len(combos) and last <= 4 else 0
    return PanelPlan(x, y, tuple(multiples), tuple(combos), fixed, columns)


def reference_distance(data: StudyData, frame: pd.DataFrame) -> np.ndarray:
    """Distance of each row from the reference point in the varied axes, each scaled to [0, 1].

    Numeric axes count their difference over the axis range, measured in the axis'
    scale (linear, log or symmetric-log); string axes count 1 when they differ from
    the default.
    """
    ref = reference_point()
    total = np.zeros(len(frame))
    for name in data.axes:
        values = axis_values(data, name)
        if name not in ref or not values:
            continue
        column = frame[name]
        if isinstance(ref[name], str) or not pd.api.types.is_numeric_dtype(column):
            total += (column.astype(str) != str(ref[name])).to_numpy(dtype=float)
            continue
        scale = AxisScale.of(values)
        vals = scale.forward(values)
        col = scale.forward(column.to_numpy(dtype=float))
        with np.errstate(divide="ignore", invalid="ignore"):
            target = float(scale.forward(float(ref[name])))
        if not np.isfinite(target):  # a log axis and a reference at or below 0
            target = float(vals.min())
        span = float(vals.max() - vals.min()) or 1.0
        total += ((col - target) / span) ** 2
    return np.sqrt(total)


def ranking_frame(data: StudyData) -> tuple[pd.DataFrame, str]:
    """The summary as the objective ranks it, and a note when it had to fill in flags.

    Results stored before runs carried ``valid`` and ``stalled`` count every finished
    run as valid and not stalled (the note says so) rather than ranking none.
    """
    summary = data.summary
    missing = [c for c in ("valid", "stalled") if c not in summary.columns]
    if not missing:
        return summary, ""
    ok = summary["status"] == "ok"
    filled = summary.assign(**{c: ok.map(lambda v, c=c: (c == "valid") if v else None)
                               for c in missing})  # fmt: skip
    note = (
        f"These results predate the {' and '.join(missing)} "
        f"{one_or_many(len(missing), 'flag', 'flags')}: every finished run "
        "counts as valid and not stalled."
    )
    return filled, note


def _is_true(value: Any) -> bool:
    return value is not None and not pd.isna(value) and bool(value)


def valid_mask(frame: pd.DataFrame) -> pd.Series:
    """Finished runs whose numbers can be believed: ``valid`` and not ``stalled``.

    The objective's own first two constraints; results stored before the flags
    existed count every finished run as valid (as :func:`ranking_frame` does).
    """
    mask = frame["status"] == "ok"
    if "valid" in frame.columns:
        mask &= frame["valid"].map(_is_true)
    if "stalled" in frame.columns:
        mask &= ~frame["stalled"].map(_is_true)
    return mask.astype(bool)


#: A best run whose lowest WOB is below this share of its mean WOB is said to be close to
#: lift-off: the setting an engineer would pick sits at the edge of bit bounce.
NEAR_LIFT_OFF_SHARE = 0.1


def lift_off_margin(row: pd.Series) -> str:
    """A sentence (with a leading space) when a run's bit left the rock at times or its
    lowest WOB is below :data:`NEAR_LIFT_OFF_SHARE` of its mean; "" otherwise."""
    lowest, mean, off = (
        float(pd.to_numeric(pd.Series([row.get(name)]), errors="coerce").iloc[0])
        for name in ("wob_min_kn", "wob_mean_kn", "off_bottom_fraction")
    )
    if np.isfinite(off) and off > 0:
        return (
            f" Its bit is off bottom for {format_number(100 * off, 2)} % of the window: "
            "at the edge of bit bounce."
        )
    if not (np.isfinite(lowest) and np.isfinite(mean) and mean > 0):
        return ""
    share = lowest / mean
    if not share < NEAR_LIFT_OFF_SHARE:
        return ""
    return (
        f" Its WOB falls to {format_number(lowest, 3)} kN, "
        f"{format_number(100 * share, 2)} % of its mean ({format_number(mean, 4)} kN): "
        "close to the bit leaving the rock."
    )


def doubt_sentence(runs: pd.DataFrame, drawn_as: str) -> str:
    """``Hollow markers: 13 runs whose numbers are in doubt (13 with bit bounce, …), …``:
    the finished ``runs`` of a figure that :func:`valid_mask` rejects ("" for none)."""
    doubtful = runs[~valid_mask(runs)]
    if doubtful.empty:
        return ""
    reasons = doubtful.apply(doubt_words, axis=1).value_counts(sort=True)
    why = "; ".join(f"{n} {reason}" for reason, n in reasons.items())
    n = len(doubtful)
    runs_are = one_or_many(n, "run whose numbers are", "runs whose numbers are")
    return f"{upper_first(drawn_as)}: {n} {runs_are} in doubt ({why}), drawn but never ranked best."


def doubt_words(row: pd.Series) -> str:
    """Why a finished run's numbers are in doubt, as a clause: ``with bit bounce, the WOB
    reaching 0``, ``stalled``, ``not settled`` (``not valid`` for another reason)."""
    if _is_true(row.get("stalled")):
        return "stalled"
    if _is_true(row.get("bit_bounce")):
        return "with bit bounce, the WOB reaching 0"
    settled = row.get("settled")
    if settled is not None and not pd.isna(settled) and not bool(settled):
        return "not settled"
    return "not valid"


def invalid_reason(row: pd.Series) -> str:
    """Why a finished run is not valid, in the words its history's title uses."""
    if _is_true(row.get("stalled")):
        return "stalled (the bit stopped drilling)"
    if _is_true(row.get("bit_bounce")):
        return "bit bounce (WOB reaches 0)"
    return "numbers in doubt"


#: Role of the run the objective ranks first (its caption says what the objective is).
BEST_ROLE = "best under the study's objective"


@dataclass(frozen=True)
class Representative:
    """A run whose time history the report shows, and why."""

    run_id: str
    roles: tuple[str, ...]


def representative_runs(data: StudyData) -> list[Representative]:
    """Baseline, the objective's best, lowest and highest severity, and one invalid run.

    The baseline is the finished run nearest the reference; "best" is the first
    run :func:`~pipeline.study.objective.rank` gives under the study's objective
    (as in the best-runs table and the findings); lowest and highest severity are
    taken among valid runs only. When some finished runs are not valid, the one of
    them that the objective's metric would have put first is shown too, labelled
    as not valid, so it never poses as a best. A run chosen for several roles
    appears once.
    """
    ok = data.ok
    if ok.empty:
        return []
    picks: list[tuple[str, str]] = []
    distance = reference_distance(data, ok)
    nearest = ok["run_id"].iloc[int(np.argmin(distance))]
    picks.append(("baseline (nearest the reference point)", nearest))
    objective = data.objective
    ranked = rank(ranking_frame(data)[0], objective)
    if len(ranked):
        picks.append((BEST_ROLE, str(ranked["run_id"].iloc[0])))
    valid = ok[valid_mask(ok)]
    for role, column, largest in (
        ("lowest stick-slip severity among valid runs", "stick_slip_severity", False),
        ("highest stick-slip severity among valid runs", "stick_slip_severity", True),
    ):
        position = _extreme(valid, column, largest)
        if position is not None:
            picks.append((role, str(valid["run_id"].iloc[position])))
    invalid = ok[~valid_mask(ok)]
    if len(invalid):
        row = doubtful_lead(data)
        if row is None:
            position = _extreme(invalid, objective.metric, not objective.ascending)
            row = invalid.iloc[0 if position is None else position]
        picks.append((f"not valid: {invalid_reason(row)} — not ranked", str(row["run_id"])))
    roles: dict[str, list[str]] = {}
    for role, run_id in picks:
        roles.setdefault(str(run_id), []).append(role)
    return [Representative(run_id, tuple(r)) for run_id, r in roles.items()]


def doubtful_lead(data: StudyData) -> pd.Series | None:
    """The finished run the objective would rank first if its numbers were believed.

    Among the runs :func:`valid_mask` rejects that meet the objective's own conditions
    (``subject_to``: not in stick-slip, by default), the one with the best value of its
    metric; None when there is none.
    """
    frame = ranking_frame(data)[0]
    ok = frame[frame["status"] == "ok"]
    if ok.empty or data.objective.metric not in ok.columns:
        return None
    pool = ~valid_mask(ok)
    for constraint in data.objective.subject_to:
        pool &= constraint.holds(ok)
    position = _extreme(ok[pool], data.objective.metric, not data.objective.ascending)
    return None if position is None else ok[pool].iloc[position]


def _extreme(frame: pd.DataFrame, column: str, largest: bool) -> int | None:
    """Position of the largest (or smallest) finite ``column`` in ``frame``, or None."""
    if column not in frame.columns or frame.empty:
        return None
    values = pd.to_numeric(frame[column], errors="coerce")
    if not values.notna().any():
        return None
    array = values.to_numpy(dtype=float)
    return int(np.nanargmax(array) if largest else np.nanargmin(array))
