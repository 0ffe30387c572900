"""The findings section: every number in it, recomputed here from the summary."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.metrics import REGIMES
from pipeline.report import load_study_data
from pipeline.report.findings import study_findings
from pipeline.report.labels import format_number, short_value
from tests.test_report import make_study

WOB = "rock.wob_kn"
FREQ = "excitation.frequency_rad_s"


@pytest.fixture
def data(tmp_path: Path) -> object:
    """The report fixture (5 frequencies × 4 WOBs, 2 failed runs) with validity flags:
    runs 5 and 6 not settled, run 7 stalled, run 8 with bit bounce (so not valid)."""
    data = load_study_data(make_study(tmp_path))
    summary = data.summary.copy()
    ok = summary["status"] == "ok"
    summary["valid"] = ok.map(lambda v: True if v else None).astype(object)
    summary["settled"] = summary["valid"].copy()
    summary["stalled"] = ok.map(lambda v: False if v else None).astype(object)
    summary["bit_bounce"] = summary["stalled"].copy()
    summary.loc[[5, 6], ["settled", "valid"]] = False
    summary.loc[7, "stalled"] = True
    summary.loc[8, ["bit_bounce", "valid"]] = [True, False]
    summary.loc[8, "regime"] = "bit-bounce"
    summary.loc[7, "regime"] = "stalled"
    return replace(data, summary=summary)


def _expected_best(summary: pd.DataFrame) -> pd.Series:
    ok = summary[summary["status"] == "ok"]
    pool = ok[
        (ok["valid"] == True)  # noqa: E712  (object column of flags)
        & (ok["stalled"] == False)  # noqa: E712
        & (ok["regime"] != "stick-slip")
        & np.isfinite(ok["rop_mean_m_h"].astype(float))
    ]
    return pool.loc[pool["rop_mean_m_h"].astype(float).idxmax()]


def test_counts_and_reasons_match_the_summary(data: object) -> None:
    """20 runs, 18 finished, 2 failed; 3 not valid (2 unsettled, 1 bounce), 1 stalled."""
    summary = data.summary  # type: ignore[attr-defined]
    found = study_findings(data)  # type: ignore[arg-type]
    ok = summary[summary["status"] == "ok"]
    assert (found.n_runs, found.n_ok, found.n_failed) == (
        len(summary),
        len(ok),
        int((summary["status"] != "ok").sum()),
    )
    assert found.n_invalid == int((ok["valid"] == False).sum()) == 3  # noqa: E712
    assert found.n_unsettled == 2 and found.n_bit_bounce == 1 and found.n_stalled == 1
    counts = ok["regime"].value_counts()
    assert dict(found.regime_counts) == {r: int(n) for r, n in counts.items()}
    assert [r for r, _ in found.regime_counts] == [r for r in REGIMES if r in counts.index]
    text = " ".join(found.sentences())
    assert f"{len(summary)} runs: {len(ok)} finished, {len(summary) - len(ok)} failed." in text
    for regime, n in counts.items():
        assert f"{n} {regime}" in text
    assert "3 finished run(s) are not valid (1 with bit bounce" in text
    assert "2 not settled" in text and "1 stalled" in text
    errors = summary.loc[summary["status"] != "ok", "error"].astype(str).str.split("\n").str[0]
    for message, n in errors.value_counts().items():
        assert f"{n} × “{message}”" in text


def test_reference_best_and_improvement_match_the_summary(data: object) -> None:
    """The reference (0 rad/s, 120 kN) is a run of the grid; the best run is the valid,
    not stalled, not stick-slip run of highest mean ROP; the gain is their difference."""
    summary = data.summary  # type: ignore[attr-defined]
    found = study_findings(data)  # type: ignore[arg-type]
    ref = summary[(summary[FREQ] == 0.0) & (summary[WOB] == 120)].iloc[0]
    assert found.reference is not None and found.reference.exact
    assert found.reference.run_id == ref["run_id"]
    assert found.reference.metric == pytest.approx(ref["rop_mean_m_h"])
    best = _expected_best(summary)
    assert found.best is not None and found.best.run_id == best["run_id"]
    assert found.best.metric == pytest.approx(best["rop_mean_m_h"])
    pool = summary[(summary["status"] == "ok") & (summary["valid"] == True)]  # noqa: E712
    pool = pool[(pool["stalled"] == False) & (pool["regime"] != "stick-slip")]  # noqa: E712
    assert found.n_feasible == len(pool)
    gain = best["rop_mean_m_h"] - ref["rop_mean_m_h"]
    assert found.improvement == pytest.approx(gain)
    assert found.improvement_percent == pytest.approx(100 * gain / abs(ref["rop_mean_m_h"]))
    text = " ".join(found.sentences())
    assert f"is run {ref['run_id']}" in text
    assert f"run {best['run_id']}" in text
    assert short_value("rop_mean_m_h", float(best["rop_mean_m_h"])) in text
    assert f"+{short_value('rop_mean_m_h', abs(gain))}" in text
    assert f"{format_number(abs(100 * gain / ref['rop_mean_m_h']), 3)} %" in text
    assert f"Best of {len(pool)} run(s)" in text


def test_regime_boundaries_along_each_axis_through_the_reference(data: object) -> None:
    """Along WOB at 0 rad/s and along frequency at 120 kN: the regimes of the finished runs
    in that slice, in axis order, and a boundary between each pair of neighbours."""
    summary = data.summary  # type: ignore[attr-defined]
    found = study_findings(data)  # type: ignore[arg-type]
    by_axis = {a.axis: a for a in found.along}
    assert set(by_axis) == {WOB, FREQ}
    for axis, other, at in ((WOB, FREQ, 0.0), (FREQ, WOB, 120)):
        line = summary[(summary["status"] == "ok") & (summary[other] == at)].sort_values(axis)
        expected = []
        for value, regime in zip(line[axis], line["regime"], strict=True):
            if expected and expected[-1][0] == regime:
                expected[-1][2] = value
            else:
                expected.append([regime, value, value])
        got = [[s.regime, s.low, s.high] for s in by_axis[axis].segments]
        assert got == expected
        assert by_axis[axis].held == {other: at}
        text = " ".join(found.sentences())
        for (a, _, high), (b, low, _) in zip(expected[:-1], expected[1:], strict=True):
            assert f"{a} | {b} between {format_number(high)} and" in text
            assert short_value(axis, low) in text


def test_no_feasible_run_is_said_plainly(data: object) -> None:
    """Every run invalid: no best run, and the findings say so."""
    summary = data.summary.assign(valid=False)  # type: ignore[attr-defined]
    found = study_findings(replace(data, summary=summary))  # type: ignore[type-var]
    assert found.best is None and found.n_feasible == 0
    assert any(s.startswith("No run meets the objective") for s in found.sentences())


def test_a_slice_off_the_reference_says_why_it_sits_there(tmp_path: Path) -> None:
    """Without 0 rad/s in the grid, the WOB slice runs at 0.5 rad/s, the frequency nearest
    the reference's 0 rad/s, and says so; the frequency slice at 120 kN (the reference's
    own WOB) needs no such note."""
    data = load_study_data(make_study(tmp_path, frequencies=(0.5, 1.0, 1.5, 2.0)))
    words = study_findings(data).sentences()
    wob = next(w for w in words if w.startswith("Along target WOB"))
    assert f"(ω_ex = {short_value(FREQ, 0.5)}, the swept value nearest the reference's " in wob
    assert short_value(FREQ, 0.0) in wob
    freq = next(w for w in words if w.startswith("Along excitation frequency"))
    assert "nearest the reference" not in freq
