"""What a drilling engineer acts on: which limits bound the recommended run, whether it
sits on the grid's edge, how the other settings of a condition axis compare at its
operating point, and how far each swept axis moves the ROP and the vibration.

Every sentence is computed from the summary under the study's objective; the tests
recompute each number from the rows it names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline.report.data.choices import (
    axis_values,
    ranking_frame,
    reference_distance,
    sweep_axes,
    valid_mask,
)
from pipeline.report.data.results import StudyData
from pipeline.report.words.labels import (
    and_list,
    format_number,
    lower_first,
    point_label,
    pretty_name,
    short_value,
    symbol,
    upper_first,
)
from pipeline.report.words.objective import constraint_words
from pipeline.study.objective import (
    REQUIRED_CONSTRAINTS,
    Constraint,
    metric_column,
    pareto_front,
    rank,
)

#: The metrics whose change against the reference the effects name, in this order.
EFFECT_METRICS = ("rop_mean_m_h", "rop_std_m_h", "stick_slip_severity")
#: A change smaller than this share [%] of the reference's value is no effect; and a run
#: whose mean ROP falls by more than it below the reference's loses ROP.
NO_EFFECT_PERCENT = 1.0
#: How the effects name a metric (its label elsewhere is terser).
EFFECT_NAMES = {"rop_std_m_h": "ROP spread (std. dev.)"}


@dataclass(frozen=True)
class Recommendation:
    """The objective's best run and the rows the advice compares it with."""

    best: pd.Series | None
    reference: pd.Series | None
    ranked: pd.DataFrame  #: the runs that meet every condition, best first
    believable: pd.DataFrame  #: finished, valid, not stalled runs


def recommendation(data: StudyData) -> Recommendation:
    """The best run under the study's objective, the reference run and the pools."""
    frame = ranking_frame(data)[0]
    ranked = rank(frame, data.objective)
    ok = frame[frame["status"] == "ok"]
    believable = ok[valid_mask(ok)] if len(ok) else ok
    reference = None
    if len(ok) and data.axes:
        reference = ok.iloc[int(np.argmin(reference_distance(data, ok)))]
    best = ranked.iloc[0] if len(ranked) else None
    return Recommendation(best, reference, ranked, believable)


def _number(row: pd.Series, metric: str) -> float:
    value = metric_column(row.to_frame().T, metric)
    if value is None:
        return float("nan")
    return float(pd.to_numeric(value, errors="coerce").iloc[0])


def where(data: StudyData, row: pd.Series) -> str:
    """``ω_ex = 0.3 rad/s, A_ex = 25 kN``: the row's value of each varied axis."""
    names = list(data.axes)
    return point_label(names, tuple(row[n] for n in names))


def limit_breaks(data: StudyData, rows: pd.DataFrame) -> dict[Constraint, int]:
    """How many of ``rows`` break each of the objective's own conditions (``subject_to``)."""
    return {c: int((~c.holds(rows)).sum()) for c in data.objective.subject_to}


def binding_sentence(data: StudyData, advice: Recommendation) -> str:
    """Which limits keep the faster believable runs from being recommended ("" when none
    is faster, or the objective has no conditions of its own)."""
    objective, best = data.objective, advice.best
    if not objective.subject_to or advice.believable.empty:
        return ""
    values = pd.to_numeric(advice.believable[objective.metric], errors="coerce")
    if best is None:
        faster = advice.believable[values.notna()]
    else:
        mark = float(best[objective.metric])
        better = values < mark if objective.ascending else values > mark
        faster = advice.believable[better.to_numpy()]
        faster = faster[~faster["run_id"].isin(advice.ranked["run_id"])]
    if faster.empty:
        return ""
    breaks = sorted(
        ((c, n) for c, n in limit_breaks(data, faster).items() if n),
        key=lambda item: -item[1],
    )
    if not breaks:
        return ""
    metric = lower_first(pretty_name(objective.metric))
    clauses = [_broken(c, n) for c, n in breaks]
    lead = _extreme_row(faster, objective.metric, largest=not objective.ascending)
    n = len(faster)
    side = "lower" if objective.ascending else "higher"
    top = f"{short_value(objective.metric, float(lead[objective.metric]))} at {where(data, lead)}"
    if best is None:
        return (
            f"No valid run meets every limit ({n} valid runs, the best {top}): "
            f"{and_list(clauses, 'and')}."
        )
    return (
        f"The limits bound the choice: {n} valid {'run has' if n == 1 else 'runs have'} a "
        f"{side} {metric} than the recommended one (up to {top}) but break a limit: "
        f"{and_list(clauses, 'and')}."
    )


def _extreme_row(frame: pd.DataFrame, metric: str, largest: bool) -> pd.Series:
    """The row of ``frame`` with the largest (or smallest) finite ``metric``."""
    values = pd.to_numeric(frame[metric], errors="coerce").to_numpy(dtype=float)
    return frame.iloc[int(np.nanargmax(values) if largest else np.nanargmin(values))]


def _broken(c: Constraint, n: int) -> str:
    """``12 have a ROP spread / mean ROP above 0.25``: ``n`` runs that break ``c``."""
    name = lower_first(pretty_name(c.metric))
    article = "an" if name[:1].lower() in "aeiou" else "a"
    have = "has" if n == 1 else "have"
    if c.none_of is not None and c.metric == "regime":
        return f"{n} {'is' if n == 1 else 'are'} in the {and_list(c.none_of, 'or')} regime"
    if c.max is not None and c.min is None:
        return f"{n} {have} {article} {name} above {short_value(c.metric, c.max)}"
    if c.min is not None and c.max is None:
        return f"{n} {have} {article} {name} below {short_value(c.metric, c.min)}"
    return f"{n} {'does' if n == 1 else 'do'} not meet “{constraint_words(c)}”"


def front_sentence(data: StudyData, advice: Recommendation) -> str:
    """Where the recommended run sits against the ROP–severity Pareto front (the trade-off
    figure's line): on it, or how many believable runs drill faster with less severity."""
    best = advice.best
    if best is None or "stick_slip_severity" not in data.summary.columns:
        return ""
    frame = ranking_frame(data)[0]
    front = pareto_front(frame)
    if front.empty:
        return ""
    if best["run_id"] in set(front["run_id"]):
        return (
            "The recommended run is on the Pareto front of mean ROP against stick-slip severity "
            "(the trade-off figure): no valid run drills faster with less severity."
        )
    pool = advice.believable
    rop = pd.to_numeric(pool["rop_mean_m_h"], errors="coerce")
    severity = pd.to_numeric(pool["stick_slip_severity"], errors="coerce")
    better = pool[
        (rop >= float(best["rop_mean_m_h"])) & (severity <= float(best["stick_slip_severity"]))
    ]
    better = better[better["run_id"] != best["run_id"]]
    n = len(better)
    within = int(better["run_id"].isin(advice.ranked["run_id"]).sum())
    why = []
    if within:
        why.append(f"{within} within the limits but with a larger ROP spread and no real gain")
    if n - within:
        why.append(f"{n - within} breaking a limit")
    return (
        f"The recommended run is off the Pareto front of mean ROP against stick-slip severity "
        f"(the trade-off figure): {n} valid {'run drills' if n == 1 else 'runs drill'} at least "
        f"as fast with no more severity, {and_list(why)}."
    )


def edge_sentence(data: StudyData, best: pd.Series | None) -> str:
    """When the recommended run sits at the first or last value of a swept numeric axis,
    that it does and which way to extend the grid ("" otherwise)."""
    if best is None:
        return ""
    edges = []
    for axis in sweep_axes(data):
        values = axis_values(data, axis)
        value = best[axis]
        if value == values[-1]:
            edges.append((axis, "highest", "above", value))
        elif value == values[0]:
            edges.append((axis, "lowest", "below", value))
    if not edges:
        return ""
    parts = [f"the {side} {lower_first(pretty_name(a))} swept ({short_value(a, v)})"
             for a, side, _, v in edges]  # fmt: skip
    extend = [f"{symbol(a)} {way} {short_value(a, v)}" for a, _, way, v in edges]
    return (
        f"The recommended run lies on the edge of the grid, at {and_list(parts)}: a better "
        f"setting may lie beyond it; extend the grid to {and_list(extend)}."
    )


def condition_axes(data: StudyData) -> list[str]:
    """The varied axes whose values are names (a controller, a law), and the numeric axes
    zipped with them (their pairs with the named axes are not a full grid, as
    ``controllers``' excitation amplitude with its controller): compared like with like."""
    named = [a for a in data.axes if a not in data.numeric_axes()]
    if not named:
        return []
    ok = data.ok
    full = int(np.prod([ok[a].nunique() for a in named]))
    tied = [
        a
        for a in data.numeric_axes()
        if len(ok[[*named, a]].drop_duplicates()) < full * ok[a].nunique()
    ]
    return [a for a in data.axes if a in named or a in tied]


#: Varied parameters that nobody at the rig chooses: the rock's (its law's coefficients and
#: regularization; the WOB is the driller's) and the model's own (mesh, solver, metrics).
_GIVEN_PREFIXES = ("rock.", "simulation.", "metrics.")
_CHOSEN = frozenset({"rock.wob_kn"})
_NUMERICAL = frozenset({"string.n_elements", "string.element_length_m"})


def given_axes(data: StudyData) -> list[str]:
    """The varied axes that are conditions of the hole or of the model, not settings: a
    recommendation over them (``ε = 2 rad/s``) would advise a rock, not a driller."""
    return [
        a
        for a in data.axes
        if (a.startswith(_GIVEN_PREFIXES) and a not in _CHOSEN) or a in _NUMERICAL
    ]


def given_sentence(data: StudyData, advice: Recommendation) -> str:
    """When the study sweeps a given condition (the rock's ε), that the recommendation holds
    at the recommended run's value of it, and the best run under each other value
    ("" without such an axis)."""
    given, best = given_axes(data), advice.best
    if not given or best is None:
        return ""
    names = and_list([symbol(a) for a in given], "and")
    held = ", ".join(f"{symbol(a)} = {short_value(a, best[a])}" for a in given)
    others = []
    combos = advice.ranked[given].drop_duplicates()
    for _, combo in combos.iterrows():
        if all(combo[a] == best[a] for a in given):
            continue
        mask = np.ones(len(advice.ranked), dtype=bool)
        for a in given:
            mask &= (advice.ranked[a] == combo[a]).to_numpy()
        top = advice.ranked[mask].iloc[0]
        label = ", ".join(f"{symbol(a)} = {short_value(a, combo[a])}" for a in given)
        rest = [a for a in data.axes if a not in given]
        at = point_label(rest, tuple(top[a] for a in rest)) if rest else ""
        metric = data.objective.metric
        others.append(
            f"at {label}: {at} (run {top['run_id']}), "
            f"{lower_first(pretty_name(metric))} {short_value(metric, float(top[metric]))}"
        )
    text = (
        f"{names} {'is a condition' if len(given) == 1 else 'are conditions'} "
        f"of the rock or the model, not {'a setting' if len(given) == 1 else 'settings'}: "
        f"the recommendation holds at {held}"
    )
    if others:
        text += "; the best within the limits " + "; ".join(others)
    else:
        text += "; no run under another value is within the limits"
    return text + "."


def same_point_reference(data: StudyData, advice: Recommendation) -> pd.Series | None:
    """The finished run at the recommended run's operating point (every other axis) under
    the reference's conditions (its controller, …): what the recommendation is compared
    with when the study has condition axes (None without them, or when it is the
    recommended run itself or was not run)."""
    conditions, best, ref = condition_axes(data), advice.best, advice.reference
    if not conditions or best is None or ref is None:
        return None
    ok = data.ok
    mask = np.ones(len(ok), dtype=bool)
    for axis in data.axes:
        wanted = ref[axis] if axis in conditions else best[axis]
        mask &= (ok[axis] == wanted).to_numpy()
    rows = ok[mask]
    if rows.empty or rows["run_id"].iloc[0] == best["run_id"]:
        return None
    return rows.iloc[0]


def conditions_label(data: StudyData, row: pd.Series) -> str:
    """``pi, A_ex = 0 kN``: the row's values of the condition axes."""
    return ", ".join(
        f"{symbol(a)} = {short_value(a, row[a])}" if a in data.numeric_axes() else str(row[a])
        for a in condition_axes(data)
    )


def like_with_like_sentence(data: StudyData, advice: Recommendation) -> str:
    """At the recommended run's operating point (its values of every numeric axis), each
    value of the condition axes, side by side ("" without such an axis)."""
    conditions, best = condition_axes(data), advice.best
    if not conditions or best is None:
        return ""
    numeric = [a for a in data.numeric_axes() if a not in conditions]
    ok = data.ok
    same = np.ones(len(ok), dtype=bool)
    for axis in numeric:
        same &= (ok[axis] == best[axis]).to_numpy()
    rows = ok[same]
    if len(rows) < 2:
        return ""
    point = point_label(numeric, tuple(best[a] for a in numeric))
    parts = []
    for _, row in rows.iterrows():
        label = ", ".join(
            str(row[a])
            if a not in data.numeric_axes()
            else f"{symbol(a)} = {short_value(a, row[a])}"
            for a in conditions
        )
        regime = row.get("regime")
        parts.append(
            f"{label}: "
            f"{short_value('rop_mean_m_h', _number(row, 'rop_mean_m_h'))}, "
            f"ROP spread {short_value('rop_std_m_h', _number(row, 'rop_std_m_h'))}, "
            f"{regime if isinstance(regime, str) else 'no regime'}"
        )
    names = and_list([lower_first(pretty_name(a)) for a in conditions])
    return f"At the recommended operating point ({point}), by {names}: " + "; ".join(parts) + "."


@dataclass(frozen=True)
class Effect:
    """The largest fall and rise of one metric against the reference run over the valid runs."""

    metric: str
    reference: float
    #: the valid run with the smallest value (for the vibration metrics: among the runs
    #: that do not lose mean ROP against the reference), None when there is none
    low: pd.Series | None
    high: pd.Series  #: the valid run with the largest value

    def change(self, row: pd.Series | None) -> float:
        """``row``'s value against the reference's [%] (NaN when the reference is 0 or
        there is no row)."""
        if row is None:
            return float("nan")
        value = _number(row, self.metric)
        if self.reference == 0 or not np.isfinite(self.reference):
            return float("nan")
        return 100.0 * (value - self.reference) / abs(self.reference)


def effects(data: StudyData, advice: Recommendation) -> list[Effect]:
    """Each of :data:`EFFECT_METRICS` over the valid runs, against the reference run."""
    pool, ref = advice.believable, advice.reference
    if ref is None or pool.empty:
        return []
    found = []
    if "rop_mean_m_h" in pool.columns:
        rop = pd.to_numeric(pool["rop_mean_m_h"], errors="coerce")
        keeps = (rop >= _number(ref, "rop_mean_m_h") * (1 - NO_EFFECT_PERCENT / 100.0)).to_numpy()
    else:
        keeps = np.zeros(len(pool), dtype=bool)
    for metric in EFFECT_METRICS:
        if metric not in pool.columns:
            continue
        values = pd.to_numeric(pool[metric], errors="coerce")
        if not values.notna().any():
            continue
        lows = pool if metric == "rop_mean_m_h" else pool[keeps]
        low = None
        if pd.to_numeric(lows[metric], errors="coerce").notna().any():
            low = _extreme_row(lows, metric, largest=False)
        high = _extreme_row(pool, metric, largest=True)
        found.append(Effect(metric, _number(ref, metric), low, high))
    return found


def percent_words(change: float) -> str:
    """``+1.2 %``, ``−52 %``, ``+241 %``: a change with its sign, to the whole per cent
    from 10 % on."""
    sign = "+" if change >= 0 else "−"
    size = abs(change)
    if size < 0.001:
        return "±0 %"
    return f"{sign}{size:.0f} %" if size >= 10 else f"{sign}{format_number(size, 2)} %"


def effect_sentence(data: StudyData, effect: Effect) -> str:
    """``ROP std. dev. against the reference run (3.274 m/h): lowest 1.566 m/h (−52 %) at
    …, where mean ROP is …; highest …`` ("" when nothing moves it by 1 %)."""
    metric = effect.metric
    name = EFFECT_NAMES.get(metric, lower_first(pretty_name(metric)))
    low, high = effect.change(effect.low), effect.change(effect.high)
    if not (abs(low) >= NO_EFFECT_PERCENT or abs(high) >= NO_EFFECT_PERCENT):
        value = short_value(metric, effect.reference)
        return (
            f"{upper_first(name)} stays within {format_number(NO_EFFECT_PERCENT)} % of the "
            f"reference's {value} over every valid run."
        )
    parts = []
    lowest = "lowest" if metric == "rop_mean_m_h" else "lowest without losing mean ROP"
    for label, row, change in ((lowest, effect.low, low), ("highest", effect.high, high)):
        if row is None or not abs(change) >= NO_EFFECT_PERCENT:
            continue
        text = (
            f"{label} {short_value(metric, _number(row, metric))} ({percent_words(change)}) at "
            f"{where(data, row)}"
        )
        if metric != "rop_mean_m_h" and "rop_mean_m_h" in row.index:
            rop = _number(row, "rop_mean_m_h")
            text += f", with mean ROP {short_value('rop_mean_m_h', rop)}"
        parts.append(text)
    reference = short_value(metric, effect.reference)
    return f"{upper_first(name)} against the reference run ({reference}): {'; '.join(parts)}."


def limits_sentence(data: StudyData) -> str:
    """The objective's conditions in words, and where to change them."""
    own = [c for c in data.objective.subject_to if c not in REQUIRED_CONSTRAINTS]
    if not own:
        return ""
    clauses = and_list([constraint_words(c) for c in own])
    source = "the study's own" if _has_own_objective(data) else "the defaults"
    return (
        f"Limits ({source}; report.objective.subject_to in the study file sets them): only "
        f"valid runs that {clauses} are recommended."
    )


def _has_own_objective(data: StudyData) -> bool:
    return "objective:" in data.study_text


def values_of(data: StudyData, row: pd.Series | None) -> dict[str, Any]:
    """The row's value of each varied axis (empty for None)."""
    return {} if row is None else {a: row[a] for a in data.axes}


#: What the per-axis effects call each metric.
AXIS_EFFECT_NAMES = {
    "rop_mean_m_h": "mean ROP",
    "rop_std_m_h": "ROP spread",
    "stick_slip_severity": "severity",
}


def axis_medians(data: StudyData, axis: str, metric: str) -> pd.Series:
    """The median of ``metric`` over the valid runs at each value of ``axis`` (the other
    axes free), by value."""
    ok = data.ok
    pool = ok[valid_mask(ok)] if len(ok) else ok
    if metric not in pool.columns or pool.empty:
        return pd.Series(dtype=float)
    values = pd.to_numeric(pool[metric], errors="coerce")
    return values.groupby(pool[axis]).median().dropna().sort_index()


def axis_effect_sentence(data: StudyData, axis: str, reference: pd.Series) -> str:
    """How the median mean ROP, ROP spread and severity of the valid runs change along
    ``axis`` against the reference run's, and where most; then the share in stick-slip."""
    parts = []
    for metric, name in AXIS_EFFECT_NAMES.items():
        medians = axis_medians(data, axis, metric)
        ref = _number(reference, metric)
        if medians.empty or not np.isfinite(ref) or ref == 0:
            continue
        change = 100.0 * (medians - ref) / abs(ref)
        if float(change.abs().max()) < NO_EFFECT_PERCENT:
            parts.append(f"{name} within {format_number(NO_EFFECT_PERCENT)} % of the reference's "
                         f"{short_value(metric, ref)} throughout")  # fmt: skip
            continue
        array = medians.to_numpy(dtype=float)
        words = []
        for label, i in (("lowest", int(np.argmin(array))), ("highest", int(np.argmax(array)))):
            if abs(float(change.iloc[i])) >= NO_EFFECT_PERCENT:
                words.append(
                    f"{label} {short_value(metric, float(array[i]))} "
                    f"({percent_words(float(change.iloc[i]))}) at "
                    f"{short_value(axis, medians.index[i])}"
                )
        parts.append(f"{name} {' and '.join(words)} (reference {short_value(metric, ref)})")
    ok = data.ok
    if "regime" in ok.columns and len(ok):
        share = ok.groupby(axis)["regime"].agg(lambda r: float((r == "stick-slip").mean()))
        if share.max() == share.min():
            parts.append(f"{format_number(100 * float(share.max()), 2)} % in stick-slip throughout")
        else:
            most = share.index[int(np.argmax(share.to_numpy()))]
            least = share.index[int(np.argmin(share.to_numpy()))]
            parts.append(
                f"stick-slip in {format_number(100 * float(share[least]), 2)} % of the runs at "
                f"{short_value(axis, least)} to {format_number(100 * float(share[most]), 2)} % "
                f"at {short_value(axis, most)}"
            )
    if not parts:
        return ""
    return (
        f"Along {lower_first(pretty_name(axis))} (medians of the valid runs at each value): "
        + "; ".join(parts)
        + "."
    )


def axis_effect_sentences(data: StudyData, advice: Recommendation) -> list[str]:
    """:func:`axis_effect_sentence` for each swept numeric axis."""
    if advice.reference is None:
        return []
    words = [axis_effect_sentence(data, axis, advice.reference) for axis in sweep_axes(data)]
    return [w for w in words if w]
