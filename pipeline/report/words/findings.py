"""The findings that open a report, computed from the summary before any figure is drawn.

What a reader wants first: where the regime changes along each swept axis through the
reference point, where each regime occurs over the whole map (:mod:`.regions`: also
away from that slice), where the reference point sits, the best run under the study's
objective (in words, :mod:`.objective_words`) and how much better it is than the
reference, and how many runs cannot be believed and why.
:class:`Findings` holds the numbers; :meth:`Findings.sentences` words them. Every
number in the words comes from a field here, and the tests check the fields
against the summary.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline.report.data.choices import (
    doubt_words,
    doubtful_lead,
    lift_off_margin,
    ranking_frame,
    reference_distance,
    sweep_axes,
)
from pipeline.report.data.regimes import by_rank, worst_regime
from pipeline.report.data.results import StudyData, reference_point
from pipeline.report.figures.bifurcation import Band, chains, hysteresis_band, is_sweep, swept_axis
from pipeline.report.words import advice as _advice
from pipeline.report.words.boundary_shift import boundary_shift_sentences
from pipeline.report.words.conditions import condition_sentences
from pipeline.report.words.convergence import convergence_sentence
from pipeline.report.words.labels import (
    counted,
    format_number,
    lower_first,
    one_or_many,
    point_label,
    pretty_name,
    short_value,
    unit_of,
    upper_first,
)
from pipeline.report.words.objective import objective_words
from pipeline.report.words.regions import RegimeRegion, regime_regions
from pipeline.study.objective import rank

#: Distinct failure messages quoted at most.
MAX_REASONS = 3
#: A best run closer than this to the reference [%] is said to bring no real gain.
NO_GAIN_PERCENT = 0.1


@dataclass(frozen=True)
class Segment:
    """Consecutive values of one axis whose runs share a regime."""

    regime: str
    low: Any
    high: Any


@dataclass(frozen=True)
class AxisRegimes:
    """Regimes along ``axis`` with the other axes held at ``held`` (the reference's slice)."""

    axis: str
    held: dict[str, Any]
    segments: tuple[Segment, ...]

    def boundaries(self) -> list[tuple[Segment, Segment]]:
        return list(zip(self.segments[:-1], self.segments[1:], strict=True))


@dataclass(frozen=True)
class RunPoint:
    """One run the findings name: its id, where it sits, its regime and objective value."""

    run_id: str
    values: dict[str, Any]  #: its value of each varied axis
    regime: str | None
    metric: float  #: value of the objective's metric (NaN when undefined)
    exact: bool = False  #: for the reference: the run is the reference point itself


@dataclass(frozen=True)
class Findings:
    """Counts and points a report opens with."""

    n_runs: int
    n_ok: int
    n_failed: int
    n_invalid: int  #: finished but ``valid`` is false
    n_stalled: int
    n_unsettled: int  #: finished but ``settled`` is false
    n_bit_bounce: int
    failure_reasons: tuple[tuple[str, int], ...]  #: (first line of the error, runs)
    regime_counts: tuple[tuple[str, int], ...]  #: finished runs per regime, mildest first
    along: tuple[AxisRegimes, ...]
    regions: tuple[RegimeRegion, ...]  #: where each regime occurs over the swept axes
    reference: RunPoint | None
    best: RunPoint | None
    n_feasible: int  #: runs that meet the objective's constraints
    objective_text: str  #: the objective in words (:func:`.objective_words`)
    best_text: str  #: the same, counting the runs that qualify
    metric: str
    sense: str
    #: the run in doubt that the objective's metric puts ahead of every ranked run, if any
    doubtful_lead: RunPoint | None = None
    doubtful_reason: str = ""  #: why its numbers are in doubt (:func:`.doubt_words`)
    swept: str = ""  #: a sequential sweep's swept axis ("" for a grid)
    bands: tuple[tuple[str, Band], ...] = ()  #: (the chain's other axis values, its band)
    #: the regimes on the map under each condition (:mod:`.conditions`), in words
    conditions: tuple[str, ...] = ()
    convergence: str = ""  #: mesh convergence over the element axis (:mod:`.convergence`)
    #: how the real string moves the linear boundary against the reference string
    #: (:mod:`.boundary_shift`)
    boundary_shift: tuple[str, ...] = ()
    best_margin: str = ""  #: the best run near lift-off (:func:`.lift_off_margin`), or ""
    #: the limits, which of them bound the choice, the grid's edge, like with like
    #: (:mod:`.advice`)
    advice: tuple[str, ...] = ()
    #: how far the runs move the mean ROP, the ROP spread, the severity and the share of
    #: stick-slip against the reference run (:mod:`.advice`)
    effects: tuple[str, ...] = ()

    @property
    def improvement(self) -> float | None:
        """Best minus reference in the objective's metric (None without both)."""
        if self.best is None or self.reference is None:
            return None
        if not (np.isfinite(self.best.metric) and np.isfinite(self.reference.metric)):
            return None
        return self.best.metric - self.reference.metric

    @property
    def improvement_percent(self) -> float | None:
        change = self.improvement
        if change is None or self.reference is None or self.reference.metric == 0:
            return None
        return 100.0 * change / abs(self.reference.metric)

    def sentences(self) -> list[str]:
        """The findings in words, most important first."""
        words = [self._runs_sentence()]
        words += [_along_sentence(a) for a in self.along]
        words += [region.sentence() for region in self.regions]
        words += list(self.conditions)
        words += list(self.boundary_shift)
        words.append(self.convergence)
        if self.reference is not None:
            words.append(self._reference_sentence())
        words.append(self._best_sentence())
        words += list(self.advice)
        words += list(self.effects)
        words.append(self._doubtful_lead_sentence())
        words.append(self._bands_sentence())
        return [w for w in words if w]

    def invalid_reasons(self, *, short: bool = False) -> list[str]:
        """Why runs are not valid, counted ("13 with bit bounce, the WOB reaching 0"); the
        headline's ``short`` form leaves out the explanations."""
        why = []
        if self.n_bit_bounce:
            why.append(
                f"{self.n_bit_bounce} with bit bounce" + ("" if short else ", the WOB reaching 0")
            )
        if self.n_unsettled:
            why.append(
                f"{self.n_unsettled} not settled" + ("" if short else " in the analysis window")
            )
        return why

    def _runs_sentence(self) -> str:
        text = f"{self.n_runs} runs: {self.n_ok} finished, {self.n_failed} failed."
        if self.regime_counts:
            shares = ", ".join(f"{n} {regime}" for regime, n in self.regime_counts)
            text += f" Regimes of the finished runs: {shares}."
        doubts = []
        if self.n_invalid:
            why = self.invalid_reasons()
            reason = f" ({'; '.join(why)})" if why else ""
            doubts.append(f"{_finished_runs(self.n_invalid)} not valid{reason}")
        elif self.n_unsettled:
            doubts.append(f"{_finished_runs(self.n_unsettled)} not settled")
        if self.n_stalled:
            doubts.append(f"{self.n_stalled} stalled (the bit averages too little speed)")
        if doubts:
            text += " " + "; ".join(doubts) + ": their numbers are shown but never ranked."
        if self.failure_reasons:
            reasons = "; ".join(f"{n} × “{message}”" for message, n in self.failure_reasons)
            text += f" Failures: {reasons}."
        return text

    def _reference_sentence(self) -> str:
        ref = self.reference
        assert ref is not None
        where = "is run" if ref.exact else "is nearest run"
        values = point_label(list(ref.values), tuple(ref.values.values()))
        metric = short_value(self.metric, ref.metric)
        return (
            f"The reference operating point {where} {ref.run_id} ({values}): "
            f"{ref.regime or 'no regime'}, {lower_first(pretty_name(self.metric))} {metric}."
        )

    def _best_sentence(self) -> str:
        if self.best is None:
            return f"No run qualifies for the objective, {self.objective_text}."
        best = self.best
        values = point_label(list(best.values), tuple(best.values.values()))
        text = (
            f"{upper_first(self.best_text)}: run {best.run_id} ({values}), "
            f"{best.regime}, {lower_first(pretty_name(self.metric))} "
            f"{short_value(self.metric, best.metric)}"
        )
        change, percent = self.improvement, self.improvement_percent
        if change is not None and self.reference is not None:
            if best.run_id == self.reference.run_id:
                text += ": the reference point itself"
            else:
                sign = "+" if change >= 0 else "−"
                step = _last_digit(best.metric, self.reference.metric)
                tiny = step is not None and abs(change) < step / 2
                pct = ""
                if percent is not None:
                    pct = f", {sign}{format_number(abs(percent), 1 if tiny else 3)} %"
                if tiny:  # below the last digit shown of the values: say so, not 8.713e-05
                    text += f", within {short_value(self.metric, step)} of the reference{pct}"
                else:
                    amount = short_value(self.metric, abs(change))
                    text += f", {sign}{amount}{pct} against the reference"
                if percent is not None and abs(percent) < NO_GAIN_PERCENT:
                    text += f" (within {format_number(NO_GAIN_PERCENT)} %: no real gain)"
        return text + "." + self.best_margin

    def _bands_sentence(self) -> str:
        """A sequential sweep's hysteresis: how many chains are bistable, the widest band."""
        if not self.bands:
            return ""
        name, unit = lower_first(pretty_name(self.swept)), unit_of(self.swept)
        bistable = [(where, band) for where, band in self.bands if band.bistable]
        n = len(self.bands)
        text = f"Hysteresis along {name} ({counted(n, 'chain')} swept up and back down): "
        if not bistable:
            text += "no chain is bistable."
        else:
            where, widest = max(bistable, key=lambda item: item[1].width)
            text += (
                f"bistable in {len(bistable)}; the widest band is "
                f"{format_number(widest.fold)}–{format_number(widest.jump)} {unit}"
                f"{f' at {where}' if where else ''}, oscillation-free below "
                f"{format_number(widest.fold)} {unit}."
            )
        edges = [
            doubt
            for _, band in self.bands
            for value, doubt in ((band.jump, band.jump_doubt), (band.fold, band.fold_doubt))
            if np.isfinite(value)
        ]
        doubtful = sum(bool(d) for d in edges)
        if doubtful:
            text += (
                f" {doubtful} of the {len(edges)} band edges come from steps whose numbers are "
                "in doubt (marked in the hysteresis table)."
            )
        return text

    def _doubtful_lead_sentence(self) -> str:
        """A run whose numbers are in doubt beats the best ranked one: say it is no result."""
        lead = self.doubtful_lead
        if lead is None:
            return ""
        values = point_label(list(lead.values), tuple(lead.values.values()))
        text = (
            f"Not a result: run {lead.run_id} ({values}) would rank first with "
            f"{lower_first(pretty_name(self.metric))} {short_value(self.metric, lead.metric)}"
        )
        best = self.best
        if best is not None and np.isfinite(best.metric) and best.metric != 0:
            percent = 100.0 * (lead.metric - best.metric) / abs(best.metric)
            sign = "+" if percent >= 0 else "−"
            text += f" ({sign}{format_number(abs(percent), 3)} % against the best run above)"
        return f"{text}, but its numbers are in doubt ({self.doubtful_reason})."


def _doubtful_lead(data: StudyData, best: RunPoint | None) -> tuple[RunPoint | None, str]:
    """:func:`.doubtful_lead` when it beats ``best`` (or nothing is ranked), and why its
    numbers are in doubt; else ``(None, "")``."""
    row = doubtful_lead(data)
    if row is None:
        return None, ""
    lead = _point(data, row, data.objective.metric)
    if best is not None and np.isfinite(best.metric):
        better = (
            lead.metric < best.metric if data.objective.ascending else lead.metric > best.metric
        )
        if not better:
            return None, ""
    return lead, doubt_words(row)


def _last_digit(*values: object) -> float | None:
    """The place of the last digit the report shows of the larger of ``values`` (4
    significant figures, :func:`format_number`): 0.01 for 17.34."""
    numbers = [abs(float(v)) for v in values if isinstance(v, int | float) and np.isfinite(v)]
    largest = max(numbers, default=0.0)
    if largest == 0.0:
        return None
    return float(10.0 ** (np.floor(np.log10(largest)) - 3))


def _along_sentence(along: AxisRegimes) -> str:
    axis = along.axis
    held = point_label(list(along.held), tuple(along.held.values()))
    at = f" ({held}{_off_reference(along.held)})" if held else ""
    parts = [
        f"{s.regime} at {short_value(axis, s.low)}"
        if s.low == s.high
        else f"{s.regime} at {format_number(s.low)}–{short_value(axis, s.high)}"
        for s in along.segments
    ]
    text = f"Along {lower_first(pretty_name(axis))}{at}: {', '.join(parts)}."
    borders = [
        f"{a.regime} | {b.regime} between {format_number(a.high)} and {short_value(axis, b.low)}"
        for a, b in along.boundaries()
    ]
    if borders:
        text += " Boundary: " + "; ".join(borders) + "."
    else:
        text += " No regime boundary along this axis."
    return text


def _off_reference(held: dict[str, Any]) -> str:
    """Why the slice sits where it does, when the reference's own value was not swept."""
    ref = reference_point()
    missed = [
        f"{short_value(name, ref[name])}"
        for name, value in held.items()
        if name in ref and not isinstance(value, str) and not isinstance(ref[name], str)
        and float(value) != float(ref[name])
    ]  # fmt: skip
    if not missed:
        return ""
    noun = one_or_many(len(missed), "value", "values")
    return f", the swept {noun} nearest the reference's {', '.join(missed)}"


def _locked(ok: pd.DataFrame) -> pd.DataFrame:
    """The runs whose bit is held on the rock: only there does bit bounce void a run."""
    if "bit.contact" not in ok.columns:
        return ok
    return ok[ok["bit.contact"] != "unilateral"]


def _flag_count(ok: pd.DataFrame, column: str, value: bool) -> int:
    if column not in ok.columns:
        return 0
    return int(ok[column].map(lambda v: v is not None and v == value and not pd.isna(v)).sum())


def _reasons(failed: pd.DataFrame) -> tuple[tuple[str, int], ...]:
    if "error" not in failed.columns or failed.empty:
        return ()
    first = failed["error"].fillna("no message").astype(str).map(
        lambda e: (e.strip().splitlines() or ["no message"])[0][:120]
    )  # fmt: skip
    counts = first.value_counts()
    return tuple((str(m), int(n)) for m, n in counts.head(MAX_REASONS).items())


def _point(data: StudyData, row: pd.Series, metric: str, exact: bool = False) -> RunPoint:
    value = pd.to_numeric(pd.Series([row.get(metric)]), errors="coerce").iloc[0]
    regime = row.get("regime")
    return RunPoint(
        run_id=str(row["run_id"]),
        values={a: row[a] for a in data.axes},
        regime=regime if isinstance(regime, str) else None,
        metric=float(value),
        exact=exact,
    )


def regimes_along(data: StudyData, axis: str, anchor: pd.Series) -> AxisRegimes | None:
    """Regimes of the finished runs along ``axis`` through ``anchor``'s values of the others.

    Several runs at one value (extra axes of a non-grid study) count the worst regime.
    None when fewer than 3 values of the axis have a finished run in that slice.
    """
    others = [a for a in data.axes if a != axis]
    ok = data.ok
    mask = np.ones(len(ok), dtype=bool)
    for name in others:
        mask &= (ok[name] == anchor[name]).to_numpy()
    line = ok[mask]
    if "regime" not in line.columns:
        return None
    line = line[line["regime"].map(lambda r: isinstance(r, str))]
    if line[axis].nunique() < 3:
        return None
    worst = line.groupby(axis, sort=True)["regime"].agg(worst_regime)
    segments: list[Segment] = []
    for value, regime in worst.items():
        if segments and segments[-1].regime == regime:
            segments[-1] = Segment(regime, segments[-1].low, value)
        else:
            segments.append(Segment(str(regime), value, value))
    held = {name: anchor[name] for name in others}
    return AxisRegimes(axis, held, tuple(segments))


def study_findings(data: StudyData) -> Findings:
    """The findings of ``data`` under its objective."""
    summary, ok = data.summary, data.ok
    objective = data.objective
    ranked = rank(ranking_frame(data)[0], objective)
    reference: RunPoint | None = None
    anchor: pd.Series | None = None
    if len(ok) and data.axes:
        distance = reference_distance(data, ok)
        position = int(np.argmin(distance))
        anchor = ok.iloc[position]
        reference = _point(data, anchor, objective.metric, exact=bool(distance[position] == 0))
    along = []
    if anchor is not None:
        for axis in sweep_axes(data):
            found = regimes_along(data, axis, anchor)
            if found is not None:
                along.append(found)
    regimes = ok["regime"] if "regime" in ok.columns else pd.Series(dtype=object)
    counts = regimes.value_counts()
    regime_counts = tuple((r, int(counts[r])) for r in by_rank(counts.index) if isinstance(r, str))
    best = _point(data, ranked.iloc[0], objective.metric) if len(ranked) else None
    lead, lead_reason = _doubtful_lead(data, best)
    swept = ""
    bands: tuple[tuple[str, Band], ...] = ()
    if is_sweep(data):
        swept = swept_axis(data)
        bands = tuple(
            (point_label(list(fixed), list(fixed.values())) if fixed else "",
             hysteresis_band(rows, swept))
            for fixed, rows in chains(data)
        )  # fmt: skip
    return Findings(
        n_runs=len(summary),
        n_ok=len(ok),
        n_failed=len(data.failed),
        n_invalid=_flag_count(ok, "valid", False),
        n_stalled=_flag_count(ok, "stalled", True),
        n_unsettled=_flag_count(ok, "settled", False),
        n_bit_bounce=_flag_count(_locked(ok), "bit_bounce", True),
        failure_reasons=_reasons(data.failed),
        regime_counts=regime_counts,
        along=tuple(along),
        regions=regime_regions(data),
        reference=reference,
        best=best,
        n_feasible=len(ranked),
        objective_text=objective_words(objective),
        best_text=objective_words(objective, len(ranked)),
        metric=objective.metric,
        sense=objective.sense,
        doubtful_lead=lead,
        doubtful_reason=lead_reason,
        swept=swept,
        bands=bands,
        conditions=tuple(condition_sentences(data)),
        convergence=convergence_sentence(data),
        boundary_shift=boundary_shift_sentences(data),
        best_margin=lift_off_margin(ranked.iloc[0]) if len(ranked) else "",
        advice=_advice_sentences(data),
        effects=_effect_sentences(data),
    )


def _advice_sentences(data: StudyData) -> tuple[str, ...]:
    advice = _advice.recommendation(data)
    words = (
        _advice.limits_sentence(data),
        _advice.binding_sentence(data, advice),
        _advice.edge_sentence(data, advice.best),
        _advice.front_sentence(data, advice),
        _advice.like_with_like_sentence(data, advice),
    )
    return tuple(w for w in words if w)


def _effect_sentences(data: StudyData) -> tuple[str, ...]:
    advice = _advice.recommendation(data)
    words = _advice.axis_effect_sentences(data, advice)
    words += [_advice.effect_sentence(data, e) for e in _advice.effects(data, advice)]
    return tuple(w for w in words if w)


def _finished_runs(n: int) -> str:
    """ "1 finished run is" / "3 finished runs are": the count's own grammar."""
    return f"{counted(n, 'finished run')} {one_or_many(n, 'is', 'are')}"
