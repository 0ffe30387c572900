"""The study's answer in three to five sentences: the one function every reader of it calls.

The HTML report opens with them, the PDF's first page states them, ``pipeline study``
prints them and ``results/index.html`` shows them per study (from the ``headline.json``
the report writes). :func:`headline_sentences` words them from the same numbers as the
findings (:mod:`.findings`, :mod:`.advice`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.report.data.results import StudyData
from pipeline.report.words.advice import (
    Recommendation,
    binding_sentence,
    conditions_label,
    edge_sentence,
    effect_sentence,
    effects,
    given_sentence,
    like_with_like_sentence,
    percent_words,
    recommendation,
    same_point_reference,
    where,
)
from pipeline.report.words.findings import NO_GAIN_PERCENT, Findings, study_findings
from pipeline.report.words.labels import lower_first, pretty_name, short_value
from pipeline.report.words.objective import objective_words

_UNSET: Any = object()
#: Most sentences a headline has.
MAX_SENTENCES = 5
#: A fall of the ROP spread by at least this share [%] against the reference is headline news.
SPREAD_NEWS_PERCENT = 20.0


def report_headline(
    data: StudyData, pages: Any = _UNSET, findings: Findings | None = None
) -> list[str]:
    """What a report opens with, ``pipeline study`` prints and the index shows:
    :func:`headline_sentences` for a grid, the first findings of a kind with pages of its
    own (optimization, sensitivity, stability). ``pages`` (the kind's
    :func:`~pipeline.report.pages.kinds.study_pages`, None for a grid) and ``findings``
    when the caller has them already."""
    if pages is _UNSET:
        from pipeline.report.pages.kinds import study_pages

        pages = study_pages(data)
    if pages is not None:
        return list(pages.findings[:MAX_SENTENCES])
    return headline_sentences(data, findings)


def headline_sentences(data: StudyData, findings: Findings | None = None) -> list[str]:
    """Three to five sentences: the recommendation, what bounds it, the largest effect on
    the vibration, and how many runs cannot be believed."""
    found = findings if findings is not None else study_findings(data)
    advice = recommendation(data)
    middle = [
        given_sentence(data, advice),
        edge_sentence(data, advice.best),
        like_with_like_sentence(data, advice),
        binding_sentence(data, advice),
        _spread_news(data, advice),
    ]
    middle = [m for m in middle if m]
    return [_answer(data, advice), *middle[: MAX_SENTENCES - 2], _trust(found)]


def _answer(data: StudyData, advice: Recommendation) -> str:
    objective, best, ref = data.objective, advice.best, advice.reference
    metric = objective.metric
    name = lower_first(pretty_name(metric))
    if best is None:
        return f"No run is recommended: none qualifies as {objective_words(objective)}."
    value = float(best[metric])
    text = (
        f"Recommended: {where(data, best)} (run {best['run_id']}), "
        f"{name} {short_value(metric, value)}"
    )
    # With condition axes (a controller) the comparison is at the same operating point.
    same = same_point_reference(data, advice)
    against, label, short = ref, "the reference run", "reference"
    if same is not None:
        against = same
        label = f"{conditions_label(data, same)} at the same point"
        short = f"{label}:"
    if ref is not None and best["run_id"] == ref["run_id"]:
        text += ", the reference point itself"
    elif (
        against is not None and np.isfinite(float(against[metric])) and float(against[metric]) != 0
    ):
        change = 100.0 * (value - float(against[metric])) / abs(float(against[metric]))
        text += f" ({percent_words(change)} against {label}"
        if abs(change) < NO_GAIN_PERCENT:
            text += ": no real gain"
        text += ")"
    spread = _value(best, "rop_std_m_h")
    if np.isfinite(spread):
        text += f", ROP spread {short_value('rop_std_m_h', spread)}"
        ref_spread = _value(against, "rop_std_m_h") if against is not None else float("nan")
        if np.isfinite(ref_spread) and best["run_id"] != against["run_id"]:  # type: ignore[index]
            text += f" ({short} {short_value('rop_std_m_h', ref_spread)})"
    regime = best.get("regime")
    if isinstance(regime, str):
        text += f", {regime}"
    text += ", within every limit." if objective.subject_to else "."
    if ref is not None and objective.subject_to and ref["run_id"] != best["run_id"]:
        if not advice.ranked["run_id"].eq(ref["run_id"]).any():
            regime = ref.get("regime")
            state = f", {regime}" if isinstance(regime, str) else ""
            text += f" The reference run itself{state}, is outside the limits."
    return text


def _value(row: object, metric: str) -> float:
    try:
        return float(row[metric])  # type: ignore[index]
    except (KeyError, TypeError, ValueError):
        return float("nan")


def _spread_news(data: StudyData, advice: Recommendation) -> str:
    """The ROP spread's effect when some valid run cuts it by :data:`SPREAD_NEWS_PERCENT`."""
    for effect in effects(data, advice):
        fall = effect.change(effect.low)
        if effect.metric == "rop_std_m_h" and fall <= -SPREAD_NEWS_PERCENT:
            return effect_sentence(data, effect)
    return ""


def _trust(found: Findings) -> str:
    """``120 runs: 107 valid, 13 not valid (13 with bit bounce), 0 failed; only …``."""
    valid = found.n_ok - found.n_invalid
    text = f"{found.n_runs} runs: {valid} valid"
    if found.n_invalid:
        why = found.invalid_reasons(short=True)
        text += f", {found.n_invalid} not valid" + (f" ({', '.join(why)})" if why else "")
    if found.n_stalled:
        text += f", {found.n_stalled} stalled"
    text += f", {found.n_failed} failed; only valid runs are ever recommended."
    return text
