"""``results/paper/validation.html``: the reference study's published numbers beside the model's.

Plain numbers in (one mapping per run, as :mod:`pipeline.execution.validation` reduces
them), a page out: each published number with the model's and the difference, what
is reproduced and what is not, and the runs that show why.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from pipeline.report.output.html import render_template
from pipeline.report.words.labels import format_number

VALIDATION_NAME = "validation.html"
#: A published number given exactly is reproduced within this relative difference ...
EXACT_TOLERANCE = 0.01
#: ... and one the reference study gives as "about" within this one.
ABOUT_TOLERANCE = 0.10

Run = Mapping[str, Any]


@dataclass(frozen=True)
class Comparison:
    """One published number and the model's."""

    case: str
    quantity: str
    unit: str
    published: float
    model: float
    about: bool  #: the reference study says "about"
    source: str  #: which run and how the model's number is taken

    @property
    def difference(self) -> float:
        return self.model - self.published

    @property
    def relative(self) -> float:
        return self.difference / abs(self.published) if self.published else math.nan

    @property
    def reproduced(self) -> bool:
        tolerance = ABOUT_TOLERANCE if self.about else EXACT_TOLERANCE
        return bool(abs(self.relative) <= tolerance)


def comparisons(runs: Mapping[str, Run], target_rop_m_h: float) -> list[Comparison]:
    """Every published number of the reference study beside the model's."""
    c1, c2, c3 = runs["case 1"], runs["case 2"], runs["case 3"]
    target = float(c1["target_rpm"])
    after = "after the first 20 s"
    full = "penetration over 0–100 s / 100 s"
    rows = [
        Comparison("1", "stick-slip period", "s", 21.9, c1["period_s"], False,
                   "oscillation period of the bit speed in the metrics window"),
        Comparison("1", "largest bit speed / target", "–", 2.0, c1["bit_rpm_max"] / target,
                   True, after),
        Comparison("1", "smallest bit speed / target", "–", 0.20, c1["bit_rpm_min"] / target,
                   True, after),
        Comparison("1", "largest torque on bit", "kN·m", 7.4, c1["tob_max_knm"], False, after),
        Comparison("1", "mean ROP", "m/h", 16.83, c1["rop_full_m_h"], False, full),
        Comparison("1", "penetration after 100 s", "m", 0.468, c1["penetration_full_m"], False,
                   "0–100 s"),
        Comparison("–", "target ROP", "m/h", 17.3, target_rop_m_h, False,
                   "ROP law at the target WOB and speed"),
        Comparison("2", "largest bit speed / target", "–", 2.2, c2["bit_rpm_max"] / target,
                   True, after),
        Comparison("2", "smallest bit speed / target", "–", 0.15, c2["bit_rpm_min"] / target,
                   True, after),
        Comparison("2", "first bit-speed peak", "s", 25.0, c2["first_peak_s"], True,
                   "first local maximum above the target"),
        Comparison("2", "mean ROP", "m/h", 18.24, c2["rop_full_m_h"], False, full),
        Comparison("2", "penetration after 100 s", "m", 0.507, c2["penetration_full_m"], False,
                   "0–100 s"),
        Comparison("3", "mean ROP", "m/h", 18.24, c3["rop_full_m_h"], False, full),
        Comparison("3", "penetration after 100 s", "m", 0.507, c3["penetration_full_m"], False,
                   "0–100 s"),
    ]  # fmt: skip
    return rows


def _n(value: float, digits: int = 4) -> str:
    return format_number(float(value), digits)


def _pct(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{100 * value:+.1f} %"


def explanations(runs: Mapping[str, Run], target_rop_m_h: float) -> list[str]:
    """What the reason runs show, in words (every number from ``runs``)."""
    c1, c2 = runs["case 1"], runs["case 2"]
    rev, reg1, reg2 = (
        runs["case 2, excitation sign reversed"],
        runs["case 1, regularized ROP law"],
        runs["case 2, regularized ROP law"],
    )
    l1, l2, l2r = runs["case 1, 400 s"], runs["case 2, 400 s"], runs["case 2, sign reversed, 400 s"]
    gain = l2["rop_cycles_m_h"] - l1["rop_cycles_m_h"]
    long_means = [run["rop_cycles_m_h"] for run in (l1, l2, l2r)]
    spread = max(abs(v - target_rop_m_h) / target_rop_m_h for v in long_means)
    raises = gain > EXACT_TOLERANCE * l1["rop_cycles_m_h"]
    verdict = (
        f"so in the long run axial excitation raises ROP by {_pct(gain / l1['rop_cycles_m_h'])}"
        if raises
        else "so in the long run axial excitation does not raise ROP in this model"
    )
    return [
        (
            "Window. The published means are over the whole 100 s: the model's case 1 drills "
            f"{_n(c1['penetration_full_m'])} m in 100 s, {_n(c1['rop_full_m_h'])} m/h, as "
            "published. Over 0–100 s its case 2 drills "
            f"{_n(c2['penetration_full_m'])} m ({_n(c2['rop_full_m_h'])} m/h), not 0.507 m: the "
            "window does not explain the difference. Over the metrics window (from "
            f"{_n(c2['analysis_start_s'])} s) case 2 averages {_n(c2['rop_window_m_h'])} m/h "
            f"against {_n(c1['rop_window_m_h'])} m/h for case 1."
        ),
        (
            "Sign of the excitation. Here a positive amplitude first raises the hook load, so the "
            "WOB first drops. Reversed (WOB first rising), case 2 drills "
            f"{_n(rev['penetration_full_m'])} m in 100 s ({_n(rev['rop_full_m_h'])} m/h): more, "
            "but still short of 0.507 m (18.24 m/h)."
        ),
        (
            "ROP law. With the regularized law, which stops drilling while the bit stops, the "
            f"means over 0–100 s are {_n(reg1['rop_full_m_h'])} m/h (case 1) and "
            f"{_n(reg2['rop_full_m_h'])} m/h (case 2): the excitation lowers ROP, and both are "
            "further from the published numbers."
        ),
        (
            "Long runs. Over 400-s runs, averaged over whole stick-slip cycles from "
            f"{_n(l1['analysis_start_s'])} s, case 1 gives {_n(l1['rop_cycles_m_h'])} m/h, case 2 "
            f"{_n(l2['rop_cycles_m_h'])} m/h ({'+' if gain >= 0 else '−'}"
            f"{_n(abs(gain), 3)} m/h) and case 2 reversed {_n(l2r['rop_cycles_m_h'])} m/h, all "
            f"within {100 * spread:.2g} % of the target ROP {_n(target_rop_m_h)} m/h. With the "
            "linear law and a bit that never stops, the mean ROP is set by the mean WOB and the "
            "mean bit speed; the excitation changes neither (the PI controller holds the mean "
            f"speed at the target), {verdict}. The published 18.24 m/h is not reached by any of "
            "the windows, signs or laws tried."
        ),
    ]


def write_validation_page(
    out_dir: Path | str, runs: Mapping[str, Run], target_rop_m_h: float
) -> Path:
    """Write ``out_dir/validation.html`` (atomically) and return its path."""
    rows = comparisons(runs, target_rop_m_h)
    reproduced = [r for r in rows if r.reproduced]
    missed = [r for r in rows if not r.reproduced]

    def describe(r: Comparison) -> str:
        case = f"case {r.case} " if r.case != "–" else ""
        return f"{case}{r.quantity}"

    path = Path(out_dir) / VALIDATION_NAME
    render_template(
        "validation.html.j2",
        path,
        rows=[
            {
                "case": r.case,
                "quantity": r.quantity,
                "unit": r.unit,
                "published": ("about " if r.about else "") + _n(r.published),
                "model": _n(r.model),
                "difference": _n(r.difference, 3),
                "relative": _pct(r.relative),
                "verdict": "reproduced" if r.reproduced else "not reproduced",
                "source": r.source,
            }
            for r in rows
        ],
        reproduced=", ".join(describe(r) for r in reproduced),
        missed=", ".join(describe(r) for r in missed),
        explanations=explanations(runs, target_rop_m_h),
        runs=[
            {
                "name": name,
                "overrides": ", ".join(f"{k} = {v}" for k, v in run["overrides"].items())
                or "reference point",
                "rop_full": _n(run["rop_full_m_h"]),
                "pen_full": _n(run["penetration_full_m"]),
                "start": _n(run["analysis_start_s"]),
                "rop_window": _n(run["rop_window_m_h"]),
                "rop_cycles": _n(run["rop_cycles_m_h"]),
                "bit_max": _n(run["bit_rpm_max"]),
                "bit_min": _n(run["bit_rpm_min"]),
                "period": _n(run["period_s"]),
                "status": "ok" if run["ok"] else f"failed: {run['message']}",
            }
            for name, run in runs.items()
        ],
        tolerances=(f"{100 * EXACT_TOLERANCE:g} %", f"{100 * ABOUT_TOLERANCE:g} %"),
        target_rop=_n(target_rop_m_h),
        built=datetime.now().astimezone().isoformat(timespec="seconds"),
    )
    return path
