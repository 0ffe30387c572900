"""The validation page: published numbers beside the model's, verdicts and reasons."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pipeline.execution.validation import RUNS, first_peak_s
from pipeline.report.documents.validation import comparisons, write_validation_page


def _runs(case2_rop: float = 16.83, long_gain: float = -0.01) -> dict[str, dict[str, object]]:
    """Stand-in runs: case 1 as published, case 2 short of it, long runs at the target."""
    base: dict[str, object] = {
        "ok": True, "message": "", "target_rpm": 100.0, "rop_full_m_h": 16.83,
        "penetration_full_m": 0.4675, "analysis_start_s": 30.0, "rop_window_m_h": 17.12,
        "rop_cycles_m_h": 17.34, "period_s": 21.97, "bit_rpm_max": 201.6, "bit_rpm_min": 20.6,
        "tob_max_knm": 7.41, "first_peak_s": 16.95, "regime": "oscillating",
    }  # fmt: skip
    runs = {name: {**base, "name": name, "overrides": dict(o)} for name, o in RUNS.items()}
    runs["case 2"].update(rop_full_m_h=case2_rop, penetration_full_m=case2_rop / 36.0,
                          bit_rpm_max=253.0, bit_rpm_min=13.8, first_peak_s=24.9)  # fmt: skip
    runs["case 2, 400 s"]["rop_cycles_m_h"] = 17.34 + long_gain
    return runs


def test_every_published_number_has_the_models_and_a_verdict() -> None:
    """14 published numbers; case 1's mean ROP 16.83 = 16.83 is reproduced, case 2's 18.24
    against 16.83 is not (−7.7 %), "about 2.2" against 2.53 is not (+15 % > 10 %)."""
    rows = {(r.case, r.quantity): r for r in comparisons(_runs(), 17.34)}
    assert len(rows) == 14
    assert rows[("1", "mean ROP")].reproduced
    case2 = rows[("2", "mean ROP")]
    assert case2.published == 18.24 and case2.model == 16.83 and not case2.reproduced
    assert case2.relative == pytest.approx((16.83 - 18.24) / 18.24)
    assert not rows[("2", "largest bit speed / target")].reproduced
    assert rows[("2", "first bit-speed peak")].reproduced


def test_page_states_what_is_and_is_not_reproduced(tmp_path: Path) -> None:
    """The page lists both, the difference of each row, and says whether excitation raises
    the long-run ROP from the long runs' numbers (both outcomes)."""
    path = write_validation_page(tmp_path, _runs(), 17.34)
    html = path.read_text(encoding="utf-8")
    assert "<b>Not reproduced:</b> case 2 largest bit speed / target, case 2 mean ROP" in html
    assert re.search(r"<td>2</td><td>mean ROP</td><td>m/h</td><td class=\"num\">18.24</td>"
                     r"<td class=\"num\">16.83</td><td class=\"num\">-1.41</td>", html)  # fmt: skip
    assert "does not raise ROP in this model" in html
    raised = write_validation_page(tmp_path, _runs(long_gain=1.0), 17.34).read_text("utf-8")
    assert "axial excitation raises ROP by +5.8 %" in raised


def test_first_peak_is_the_first_local_maximum_above_the_target() -> None:
    """A speed that dips, peaks at 150 RPM (t = 3 s), then at 200 RPM: the first peak is 3 s;
    a speed that never passes the target has none."""
    t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    w = [70.0, 60.0, 120.0, 150.0, 90.0, 150.0, 200.0, 100.0]
    assert first_peak_s(t, w, 100.0) == 3.0
    assert first_peak_s(t, [50.0] * 8, 100.0) != first_peak_s(t, [50.0] * 8, 100.0)  # NaN
