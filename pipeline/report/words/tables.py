"""The report's tables as formatted text, shared by HTML and PDF.

Numbers are shown to four significant figures (integers in full); the column
keys name the summary column each table column comes from.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from pipeline.report.data.choices import axis_values, ranking_frame, valid_mask
from pipeline.report.data.results import StudyData
from pipeline.report.words.labels import (
    axis_label,
    counted,
    format_number,
    lower_first,
    pretty_name,
    unit_of,
)
from pipeline.report.words.objective import objective_words
from pipeline.study.objective import rank

ROUNDING_NOTE = "Numbers are rounded to 4 significant figures."
#: Rows at most in the failed-runs table (the rest are counted).
MAX_FAILED_ROWS = 200
BEST_ROWS = 10
STAT_METRICS = ("rop_mean_m_h", "rop_std_m_h", "stick_slip_severity", "wob_std_kn", "mse_mpa")


@dataclass(frozen=True)
class Table:
    """A titled table: ``keys`` are machine names of the columns, ``header`` their labels."""

    id: str
    title: str
    caption: str
    keys: tuple[str, ...]
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


def cell_text(value: Any) -> str:
    """A table cell: text as it is, a missing value as ``–``, a number to 4 significant figures."""
    if isinstance(value, str):
        return value
    try:
        if pd.isna(value):
            return "–"
    except (TypeError, ValueError):
        pass
    return format_number(value)


def _frame_table(
    id_: str,
    title: str,
    caption: str,
    frame: pd.DataFrame,
    keys: list[str],
    header: list[str] | None = None,
) -> Table:
    rows = tuple(tuple(cell_text(row[k]) for k in keys) for _, row in frame.iterrows())
    labels = header or [axis_label(k) if k not in ("run_id", "error") else k for k in keys]
    return Table(id_, title, caption, tuple(keys), tuple(labels), rows)


def _mm(section: dict[str, object], diameter_mm: str, radius_m: str) -> float:
    """A diameter in mm from a section as stored (``od_mm``) or as built (radius in m)."""
    if diameter_mm in section:
        return float(section[diameter_mm])  # type: ignore[arg-type]
    return float(section[radius_m]) * 2e3  # type: ignore[arg-type]


def sections_text(value: object) -> str:
    """A section list (its canonical JSON) as a driller lists it: name, length, OD × ID,
    top to bottom; the raw text when it is not such a list."""
    import json

    try:
        sections = json.loads(str(value))
        parts = [
            f"{s['name']} {format_number(float(s['length_m']))} m, "
            f"OD {format_number(_mm(s, 'od_mm', 'outer_radius_m'))} × "
            f"ID {format_number(_mm(s, 'id_mm', 'inner_radius_m'))} mm"
            + (" with tool joints" if s.get("tool_joint") else "")
            for s in sections
        ]
    except (ValueError, TypeError, KeyError):
        return cell_text(value)
    return "; ".join(parts) if parts else "uniform pipe"


def grid_table(data: StudyData) -> Table:
    """Each varied axis with its unit and values, then the parameters the study fixes."""
    rows = []
    for name, declared in data.axes.items():
        values = tuple(dict.fromkeys(declared)) or tuple(axis_values(data, name))
        rows.append(
            (
                name,
                pretty_name(name),
                unit_of(name) or "–",
                str(len(values)),
                ", ".join(cell_text(v) for v in values),
            )
        )
    for name, value in data.fixed.items():
        text = sections_text(value) if name == "string.sections" else cell_text(value)
        rows.append((name, pretty_name(name), unit_of(name) or "–", "fixed", text))
    return Table(
        "grid-table",
        "Grid",
        "Varied axes and their values, then fixed parameters.",
        ("parameter", "name", "unit", "count", "values"),
        ("Parameter", "Name", "Unit", "Values", "Values used"),
        tuple(rows),
    )


def best_runs_table(data: StudyData) -> Table:
    """The best runs under the study's objective (valid, not stalled, its constraints)."""
    objective = data.objective
    frame, note = ranking_frame(data)
    ranked = rank(frame, objective)
    best = ranked.head(BEST_ROWS)
    shown = ("rop_mean_m_h", "rop_std_m_h", "stick_slip_severity", "mse_mpa", "regime")
    metrics = [objective.metric, *(m for m in shown if m != objective.metric)]
    metrics = [m for m in metrics if m in best.columns]
    keys = ["run_id", *data.axes, *metrics]
    order = "highest" if objective.sense == "maximize" else "lowest"
    caption = (
        f"Up to {BEST_ROWS} runs that meet the study's objective, {order} "
        f"{lower_first(pretty_name(objective.metric))} first ({objective_words(objective)}); "
        f"{len(ranked)} such runs in all. {note + ' ' if note else ''}{ROUNDING_NOTE}"
    )
    title = f"Best runs by {lower_first(pretty_name(objective.metric))}"
    return _frame_table("best-runs-table", title, caption, best, keys)


def failed_runs_table(data: StudyData) -> Table:
    """Every failed run (up to :data:`MAX_FAILED_ROWS`) with its error."""
    failed = data.failed
    shown = failed.head(MAX_FAILED_ROWS)
    more = len(failed) - len(shown)
    caption = f"{counted(len(failed), 'failed run')}." + (
        f" The first {len(shown)} are listed." if more else ""
    )
    keys = ["run_id", *data.axes, "error"]
    return _frame_table("failed-runs-table", "Failed runs", caption, shown, keys)


def axis_stats_tables(data: StudyData) -> list[Table]:
    """Per axis: counts and the mean of key metrics over the valid runs at each value.

    Finished runs that are not valid (bit bounce, stalled) are counted in their own
    column and left out of the means, never averaged in with the valid ones.
    """
    tables = []
    metrics = [m for m in STAT_METRICS if m in data.summary.columns]
    for index, axis in enumerate(data.axes):
        records = []
        for value in axis_values(data, axis):
            at = data.summary[data.summary[axis] == value]
            ok = at[at["status"] == "ok"]
            valid = ok[valid_mask(ok)]
            record: dict[str, Any] = {
                axis: value, "runs": len(at), "ok": len(ok),
                "valid_runs": len(valid), "invalid_runs": len(ok) - len(valid),
            }  # fmt: skip
            if "regime" in valid.columns:
                record["stick_slip_share"] = (
                    float((valid["regime"] == "stick-slip").mean()) if len(valid) else float("nan")
                )
            for m in metrics:
                col = pd.to_numeric(valid[m], errors="coerce")
                record[m] = float(col.mean()) if col.notna().any() else float("nan")
            records.append(record)
        frame = pd.DataFrame.from_records(records)
        keys = list(frame.columns)
        header = [
            axis_label(axis),
            "Runs",
            "Finished",
            "Valid",
            "Not valid",
            *(["Stick-slip share"] if "stick_slip_share" in keys else []),
            *(f"Mean of {lower_first(pretty_name(m))} [{unit_of(m)}]" for m in metrics),
        ]
        words = lower_first(pretty_name(axis))
        caption = (
            f"Runs at each value of {words}. The stick-slip share and the means are over the "
            "valid runs there; finished runs that are not valid (bit bounce, stalled) are "
            'counted under "Not valid" and left out of them. '
        )
        caption += ROUNDING_NOTE
        tables.append(
            _frame_table(f"axis-stats-{index}", f"By {words}", caption, frame, keys, header)
        )
    return tables


def session_line(session: dict[str, Any]) -> str:
    """One invocation of a study in words: when, how many runs it computed, how it ended."""
    line = f"{session.get('started_utc', '?')} to {session.get('finished_utc', '?')}"
    line += f", {session.get('computed', '?')} runs computed, {session.get('state', '?')}"
    return line + (", forced" if session.get("force") else "")


def _flatten(prefix: str, value: Any, rows: list[tuple[str, str]]) -> None:
    if prefix == "sessions" and isinstance(value, list):
        for number, session in enumerate(value, start=1):
            if isinstance(session, dict):
                rows.append((f"sessions.{number}", session_line(session)))
        return
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, rows)
    elif isinstance(value, list | tuple):
        rows.append((prefix, ", ".join(str(v) for v in value)))
    else:
        rows.append((prefix, value if isinstance(value, str) else cell_text(value)))


def provenance_rows(data: StudyData) -> list[tuple[str, str]]:
    """Key / value pairs of the manifest (nested keys dotted), then those of the summary's
    provenance that the manifest does not already state."""
    rows: list[tuple[str, str]] = []
    _flatten("", data.manifest, rows)
    stated = set(rows)
    extra: list[tuple[str, str]] = []
    _flatten("", data.provenance, extra)
    rows += [(f"summary provenance.{k}", v) for k, v in extra if (k, v) not in stated]
    return rows
