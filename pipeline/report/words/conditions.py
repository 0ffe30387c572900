"""Regimes under each condition: how a study's few-valued axes change its maps.

A study that maps WOB × speed under several controllers (or regularizations, or
excitation amplitudes) asks which condition keeps the map out of stick-slip. The
axes no map spans are its conditions; for each combination of their values this
gives the share of the map's finished runs in each regime, for the findings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pipeline.report.data.choices import map_pairs
from pipeline.report.data.regimes import by_rank, regime_order
from pipeline.report.data.results import StudyData
from pipeline.report.words.labels import format_number, lower_first, point_label, pretty_name

#: More combinations than this get no sentence each: only the two extremes are named.
MAX_LISTED = 8
#: Regimes from the most to the least harmful, as the sentences name them: the palette's
#: order (mildest first) backwards.


@dataclass(frozen=True)
class Condition:
    """One combination of the condition axes and the regimes of its runs on the map."""

    values: dict[str, Any]  #: its value of each condition axis
    n_runs: int  #: finished runs under it
    shares: tuple[tuple[str, float], ...]  #: (regime, share of its runs), most harmful first

    def share(self, regime: str) -> float:
        return dict(self.shares).get(regime, 0.0)

    def sentence(self) -> str:
        where = point_label(list(self.values), list(self.values.values()))
        parts = ", ".join(f"{_percent(share)} {regime}" for regime, share in self.shares)
        return f"With {where} ({self.n_runs} runs): {parts}."


def _percent(share: float) -> str:
    return f"{format_number(100.0 * share, 2)} %"


def condition_regimes(data: StudyData) -> tuple[tuple[str, str], list[Condition]]:
    """The map ``(x, y)`` and every condition's regime shares on it, in the order the
    study's runs first meet them (the summary's rows are in study order: a zip's pairs
    as the study file lists them).

    Empty when the study has no map, no axis beside the map's, or a single condition.
    """
    pairs = map_pairs(data)
    ok = data.ok
    if not pairs or ok.empty or "regime" not in ok.columns:
        return ("", ""), []
    x, y = pairs[0]
    names = [a for a in data.axes if a not in (x, y) and a in ok.columns]
    if not names:
        return (x, y), []
    found = []
    for key, runs in ok.groupby(names, sort=False, dropna=False):
        values = dict(zip(names, key if isinstance(key, tuple) else (key,), strict=True))
        counts = runs["regime"].value_counts()
        known = by_rank(r for r in counts.index if isinstance(r, str))[::-1]  # worst first
        shares = tuple((str(r), float(counts[r]) / len(runs)) for r in known)
        found.append(Condition(values, len(runs), shares))
    return (x, y), (found if len(found) > 1 else [])


def condition_sentences(data: StudyData) -> list[str]:
    """The findings' lines on the conditions: one per condition, or the two extremes."""
    (x, y), conditions = condition_regimes(data)
    if not conditions:
        return []
    worst_three = regime_order()[:-4:-1]  # bit bounce, stalled, stick-slip
    worst = next((r for r in worst_three if any(c.share(r) > 0 for c in conditions)), None)
    lead = (
        f"Regimes over the {lower_first(pretty_name(x))} × {lower_first(pretty_name(y))} map "
        f"under each of its {len(conditions)} conditions"
    )
    if len(conditions) <= MAX_LISTED:
        return [f"{lead}:", *(c.sentence() for c in conditions)]
    if worst is None:
        return []
    least = min(conditions, key=lambda c: c.share(worst))
    most = max(conditions, key=lambda c: c.share(worst))
    return [
        f"{lead}: {worst} ranges from {_percent(least.share(worst))} of the runs to "
        f"{_percent(most.share(worst))}.",
        least.sentence(),
        most.sentence(),
    ]
