"""The glossary every report ends with: each metric and flag it shows, defined.

The definitions are not written here: a metric's is its line in
:data:`pipeline.metrics.names.METRIC_MEANINGS` (what ``pipeline params --metrics``
prints), a ratio's its :class:`~pipeline.study.objective.DerivedMetric` meaning; a
threshold that is a parameter is given with the value the study ran at, and a limit of
the study's objective with its bound.
"""

from __future__ import annotations

from collections.abc import Iterable

from pipeline.metrics import METRIC_MEANINGS, METRIC_THRESHOLDS  # names the metrics own
from pipeline.model.parameters import PARAMETERS  # the parameters' defaults
from pipeline.report.data.results import StudyData
from pipeline.report.words.labels import axis_label, short_value
from pipeline.report.words.objective import constraint_words
from pipeline.report.words.tables import Table
from pipeline.study.objective import DERIVED_METRICS

#: The metrics and flags every report's findings, maps, sweeps and histories speak of.
CORE_TERMS = (
    "rop_mean_m_h",
    "rop_std_m_h",
    "rop_cv",
    "stick_slip_severity",
    "stick_time_fraction",
    "utr",
    "wob_min_kn",
    "wob_max_kn",
    "wob_std_kn",
    "oscillation_period_s",
    "regime",
    "valid",
    "settled",
    "stalled",
    "bit_bounce",
)


#: Quantities only the report computes (its tables' own columns), defined where shown.
REPORT_TERMS = {
    "stick_slip_share": "share of the valid runs at that value of the axis that are in the "
    "stick-slip regime",
}


def meaning(name: str) -> str:
    """The declared one-line definition of metric or ratio ``name`` ("" when it has none)."""
    if name in METRIC_MEANINGS:
        return METRIC_MEANINGS[name]
    derived = DERIVED_METRICS.get(name)
    if derived is not None:
        return derived.meaning
    return REPORT_TERMS.get(name, "")


def definitions() -> dict[str, str]:
    """Every metric's and ratio's definition by name: what ``pipeline params --metrics``
    prints and the glossary shows."""
    return {
        **METRIC_MEANINGS,
        **{name: derived.meaning for name, derived in DERIVED_METRICS.items()},
    }


def shown_terms(data: StudyData, tables: Iterable[Table]) -> list[str]:
    """The metrics a report shows: the core terms, every metric column of its tables and
    every metric its objective ranks by or bounds, in that order, each once."""
    names: list[str] = [t for t in CORE_TERMS if t in data.summary.columns or t == "rop_cv"]
    for table in tables:
        names += [k for k in table.keys if meaning(k)]
    objective = data.objective
    names += [objective.metric, *(c.metric for c in objective.constraints)]
    return [n for n in dict.fromkeys(names) if meaning(n)]


def _threshold_words(data: StudyData, name: str) -> str:
    parts = []
    for key in METRIC_THRESHOLDS.get(name, ()):
        value = data.fixed.get(key, PARAMETERS[key].default if key in PARAMETERS else None)
        if value is not None:
            parts.append(f"{key} = {short_value(key, value)}")
    return "; ".join(parts)


def glossary_table(data: StudyData, tables: Iterable[Table]) -> Table:
    """Term, definition, and the thresholds and limits that apply in this study."""
    limits = {c.metric: constraint_words(c) for c in data.objective.subject_to}
    rows = []
    for name in shown_terms(data, tables):
        notes = [_threshold_words(data, name)]
        if name in limits:
            notes.append(f"recommended runs {limits[name]}")
        rows.append((axis_label(name), meaning(name), "; ".join(n for n in notes if n) or "–"))
    caption = (
        "Every metric and flag this report shows, as the metrics define them (pipeline params "
        "--metrics prints the same lines); thresholds at the values this study ran at."
    )
    return Table(
        "glossary-table",
        "Glossary",
        caption,
        ("term", "definition", "thresholds"),
        ("Term", "Definition", "Thresholds and limits here"),
        tuple(rows),
    )
