"""The reference experiments' metrics table: ``metrics.md`` and ``metrics.json``.

Plain data in, text out: :class:`PaperTable` holds what the table shows (built by
:func:`pipeline.api.paper_table` from the runs of ``studies/paper.yaml``), the
functions below format it, and :func:`write_tables` stores both files atomically.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from pipeline.storage import atomic_write_text

#: The metrics of ``metrics.md`` / ``metrics.json``, in column order.
TABLE_METRICS = (
    "rop_mean_m_h",
    "rop_std_m_h",
    "penetration_m",
    "bit_rpm_min",
    "bit_rpm_max",
    "bit_rpm_mean",
    "stick_slip_severity",
    "stick_time_fraction",
    "oscillation_period_s",
    "tob_max_knm",
    "torque_top_max_knm",
    "wob_min_kn",
    "wob_max_kn",
    "mse_mpa",
    "regime",
)

#: Significant figures of the Markdown table (the JSON keeps full precision).
TABLE_DIGITS = 4


@dataclass(frozen=True)
class PaperRow:
    """One experiment under one ROP law."""

    experiment: int  #: 1, 2 or 3
    name: str  #: "Exp 1 (constant WOB)", ...
    rop_law: str
    run_id: str
    status: str  #: "ok" | "failed"
    message: str  #: why it failed ("" when ok)
    overrides: Mapping[str, float | int | str]  #: what the study sets for this run
    metrics: Mapping[str, float | str | None]


@dataclass(frozen=True)
class PaperTable:
    """The rows in table order (experiments 1–3 under each law) and the caption's facts."""

    study: str
    excitation_rad_s: float  #: ω_ex of experiments 2 and 3 [rad/s]
    window_start_s: float  #: start of the metrics window [s]
    duration_s: float  #: end of each run [s]
    rows: tuple[PaperRow, ...]

    @property
    def exp1_period_s(self) -> float | str | None:
        """The bit-speed period of the first row of experiment 1 [s] (NaN if none)."""
        first = next(row for row in self.rows if row.experiment == 1)
        return first.metrics["oscillation_period_s"]


def _json_value(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def caption(table: PaperTable) -> str:
    """How ω_ex was chosen, and the period this code measures for experiment 1 now."""
    omega, start, end = table.excitation_rad_s, table.window_start_s, table.duration_s
    period = table.exp1_period_s
    if not (isinstance(period, float) and math.isfinite(period) and period > 0):
        measured = "this run measures no bit-speed period for experiment 1"
    else:
        measured = (
            f"this run measures T₁ = {period:.2f} s, so 2π/T₁ = {2 * math.pi / period:.3f} rad/s"
        )
    return (
        f"Metrics over t = {start:g}–{end:g} s of each run. Experiments 2 and 3 excite the hook "
        f"load at ω_ex = {omega:g} rad/s, chosen as 2π/T₁ with T₁ the period of experiment 1's "
        f"bit-speed oscillation (the limit cycle) over {start:g}–{end:g} s; {measured}."
    )


def metrics_document(table: PaperTable) -> dict[str, object]:
    """What ``metrics.json`` holds: the caption facts and, per run, status and metrics.

    NaN becomes ``None`` (JSON ``null``); numbers keep full precision.
    """
    return {
        "study": table.study,
        "excitation_rad_s": table.excitation_rad_s,
        "window_start_s": table.window_start_s,
        "exp1_bit_period_s": _json_value(table.exp1_period_s),
        "caption": caption(table),
        "metrics": list(TABLE_METRICS),
        "runs": [
            {
                "experiment": row.experiment,
                "name": row.name,
                "rop_law": row.rop_law,
                "run_id": row.run_id,
                "status": row.status,
                "message": row.message,
                "overrides": dict(row.overrides),
                "metrics": {m: _json_value(row.metrics[m]) for m in TABLE_METRICS},
            }
            for row in table.rows
        ],
    }


def format_cell(value: object, digits: int = TABLE_DIGITS) -> str:
    """A table cell: numbers to ``digits`` significant figures, NaN/None as ``–``."""
    if value is None:
        return "–"
    if isinstance(value, float):
        return "–" if not math.isfinite(value) else f"{value:.{digits}g}"
    return str(value)


def metrics_markdown(table: PaperTable) -> str:
    """``metrics.md``: a title, the caption and one table row per run."""
    header = ["Run", "rop_law", *TABLE_METRICS]
    lines = [
        f"# {table.study}: experiments 1–3 under both ROP laws",
        "",
        caption(table),
        "",
        "| " + " | ".join(header) + " |",
        "|" + "|".join(["---", "---"] + ["---:"] * len(TABLE_METRICS)) + "|",
    ]
    for row in table.rows:
        cells = [row.name, row.rop_law, *(format_cell(row.metrics[m]) for m in TABLE_METRICS)]
        lines.append("| " + " | ".join(cells) + " |")
    failed = [row for row in table.rows if row.status != "ok"]
    if failed:
        lines.append("")
        lines += [f"- {row.name}, {row.rop_law}: failed: {row.message}" for row in failed]
    lines += [
        "",
        "Column units follow the names: `_m_h` m/h, `_m` m, `_rpm` RPM, `_s` s, "
        "`_knm` kN·m, `_kn` kN, `_mpa` MPa; severity and fractions are dimensionless.",
        "",
    ]
    return "\n".join(lines)


def write_tables(table: PaperTable, out_dir: Path | str) -> list[Path]:
    """Write ``metrics.md`` and ``metrics.json`` into ``out_dir`` atomically; return their paths."""
    out = Path(out_dir)
    markdown, document = out / "metrics.md", out / "metrics.json"
    atomic_write_text(markdown, metrics_markdown(table))
    text = json.dumps(metrics_document(table), indent=2, ensure_ascii=False, allow_nan=False)
    atomic_write_text(document, text + "\n")
    return [markdown, document]
