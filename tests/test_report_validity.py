"""Invalid runs in the report: never a "best" history, never averaged into the axis tables.

Issue 8: the best history is the objective's best; severity extremes are taken among
valid runs; an invalid run is shown once, labelled as such; the per-axis means leave
invalid runs out and count them. Every expectation is recomputed here from the summary.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pipeline.report import load_study_data
from pipeline.report.data.choices import representative_runs
from pipeline.report.data.map_grid import MapAxis
from pipeline.report.data.results import StudyData, reference_point
from pipeline.report.words.map_captions import unexcited_reference
from pipeline.report.words.tables import axis_stats_tables
from tests.test_report import assert_cell_matches, make_study

#: Position of the bit-bounce run: given the highest ROP and severity of the study.
BOUNCE = 8


@pytest.fixture
def data(tmp_path: Path) -> StudyData:
    """The report fixture with flags: run 7 stalled, run 8 bit bounce with ROP 99 m/h and
    severity 9, so raw column extremes would pick it as "best" and "highest severity"."""
    data = load_study_data(make_study(tmp_path))
    summary = data.summary.copy()
    ok = summary["status"] == "ok"
    summary["valid"] = ok.map(lambda v: True if v else None).astype(object)
    summary["stalled"] = ok.map(lambda v: False if v else None).astype(object)
    summary["bit_bounce"] = summary["stalled"].copy()
    summary.loc[7, "stalled"] = True
    summary.loc[BOUNCE, ["bit_bounce", "valid"]] = [True, False]
    summary.loc[BOUNCE, ["rop_mean_m_h", "stick_slip_severity"]] = [99.0, 9.0]
    return replace(data, summary=summary)


def _valid(summary: pd.DataFrame) -> pd.DataFrame:
    ok = summary[summary["status"] == "ok"]
    return ok[(ok["valid"] == True) & (ok["stalled"] == False)]  # noqa: E712


def _roles(data: StudyData) -> dict[str, tuple[str, ...]]:
    return {p.run_id: p.roles for p in representative_runs(data)}


def test_best_history_is_the_objectives_best_and_extremes_are_valid_runs(data: StudyData) -> None:
    summary = data.summary
    valid = _valid(summary)
    pool = valid[valid["regime"] != "stick-slip"]
    best = pool.loc[pool["rop_mean_m_h"].astype(float).idxmax(), "run_id"]
    severity = valid["stick_slip_severity"].astype(float)
    lowest = valid.loc[severity.idxmin(), "run_id"]
    highest = valid.loc[severity.idxmax(), "run_id"]
    roles = _roles(data)
    assert any(r == "best under the study's objective" for r in roles[best])
    assert "lowest stick-slip severity among valid runs" in roles[lowest]
    assert "highest stick-slip severity among valid runs" in roles[highest]
    bounce = summary.loc[BOUNCE, "run_id"]
    assert roles[bounce] == ("not valid: bit bounce (WOB reaches 0) — not ranked",)
    assert not any("best" in r for r in roles[bounce])


def test_no_invalid_history_when_every_run_is_valid(data: StudyData) -> None:
    summary = data.summary.copy()
    summary.loc[BOUNCE, ["bit_bounce", "valid"]] = [False, True]
    summary.loc[7, "stalled"] = False
    roles = _roles(replace(data, summary=summary))
    assert not any(r.startswith("not valid") for rs in roles.values() for r in rs)


def test_axis_means_are_over_valid_runs_and_count_the_invalid(data: StudyData) -> None:
    summary = data.summary
    ok = summary[summary["status"] == "ok"]
    valid = _valid(summary)
    metrics = ["rop_mean_m_h", "rop_std_m_h", "stick_slip_severity", "wob_std_kn", "mse_mpa"]
    for table, axis in zip(axis_stats_tables(data), data.axes, strict=True):
        assert "valid runs there" in table.caption
        means = valid.groupby(axis)[metrics].mean()
        for row in table.rows:
            cells = dict(zip(table.keys, row, strict=True))
            value = float(cells[axis])
            n_ok = int((ok[axis] == value).sum())
            n_valid = int((valid[axis] == value).sum())
            assert (int(cells["valid_runs"]), int(cells["invalid_runs"])) == (
                n_valid,
                n_ok - n_valid,
            )
            for metric in metrics:
                assert_cell_matches(cells[metric], means.loc[value, metric], f"{axis} {metric}")
    # The bounce run's 99 m/h is in no mean: each is below the valid runs' maximum.
    rop_max = float(valid["rop_mean_m_h"].max())
    for table in axis_stats_tables(data):
        column = table.keys.index("rop_mean_m_h")
        assert all(float(r[column]) <= rop_max for r in table.rows)


@pytest.mark.parametrize(
    ("amplitudes", "expected"),
    [
        ((0.0, 10.0, 25.0), "A_ex = 0 kN row is the reference operating point"),
        ((10.0, 25.0, 40.0), None),
    ],
)
def test_zero_amplitude_row_is_named_the_reference(
    amplitudes: tuple[float, ...], expected: Any
) -> None:
    """The unexcited reference lies on every zero-amplitude cell of a frequency map."""
    ref = reference_point()
    assert ref["excitation.amplitude_kn"] == 0
    x = MapAxis("excitation.frequency_rad_s", list(np.linspace(0.05, 1.5, 4)))
    y = MapAxis("excitation.amplitude_kn", list(amplitudes))
    words = unexcited_reference(x, y, ref)
    if expected is None:
        assert words is None
    else:
        assert words is not None and expected in words
