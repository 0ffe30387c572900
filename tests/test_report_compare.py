"""``pipeline compare A B``: studies matched on shared axes, differences B − A."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.report import load_study_data
from pipeline.report.documents.compare import compare_studies
from tests.test_report import make_study


@pytest.mark.slow
def test_matched_points_and_differences(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """B is A with every mean ROP 1 m/h higher: 18 matched points (both finished), each
    difference exactly 1, severity unchanged; `pipeline compare` writes a page with 4
    difference maps and the regime-change count."""
    a_dir = make_study(tmp_path, "a")
    b_dir = make_study(tmp_path, "b")
    b = load_study_data(b_dir)
    b = replace(b, summary=b.summary.assign(rop_mean_m_h=b.summary["rop_mean_m_h"] + 1.0))
    c = compare_studies(load_study_data(a_dir), b)
    assert c.shared == ("excitation.frequency_rad_s", "rock.wob_kn")
    assert len(c.matched) == 18
    assert c.matched["rop_mean_m_h_diff"].tolist() == pytest.approx([1.0] * 18)
    assert c.matched["stick_slip_severity_diff"].abs().max() == 0.0
    assert main(["compare", "a", "b", "--results", str(tmp_path)]) == 0
    html = (tmp_path / "compare" / "b-vs-a.html").read_text(encoding="utf-8")
    assert html.count("<img") == 4 and "18 points both studies ran" in html
    assert "0 of 18 points" in html
