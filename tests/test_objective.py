"""Objectives: parsing with located errors, feasibility, ranking and the Pareto front."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from pipeline.errors import StudySpecError
from pipeline.study.objective import (
    DEFAULT_OBJECTIVE,
    DERIVED_METRICS,
    Constraint,
    Objective,
    feasible,
    pareto_front,
    parse_objective,
    rank,
)
from pipeline.study.spec import parse_study


def summary() -> pd.DataFrame:
    """Seven runs: the best ROPs belong to runs that must never be 'best'.

    bounce: highest ROP, invalid; stall: stalled; stick: stick-slip; nan: ROP NaN;
    failed: status failed; good_a (ROP 18, severity 0.9) and good_b (ROP 17, severity 0.1).
    """
    rows = [
        ("bounce", "ok", 40.0, 1.5, False, False, "bit-bounce"),
        ("stall", "ok", 30.0, 0.4, True, True, "stalled"),
        ("stick", "ok", 25.0, 1.2, True, False, "stick-slip"),
        ("good_a", "ok", 18.0, 0.9, True, False, "oscillating"),
        ("nan", "ok", math.nan, 0.1, True, False, "smooth"),
        ("good_b", "ok", 17.0, 0.1, True, False, "smooth"),
        ("failed", "failed", math.nan, math.nan, None, None, None),
    ]
    columns = ["run_id", "status", "rop_mean_m_h", "stick_slip_severity", "valid", "stalled"]
    frame = pd.DataFrame(rows, columns=[*columns, "regime"])
    # every run within the default vibration limits: ROP spread 10 % of the mean, WOB
    # 80–120 kN about 100 kN (swing 0.4, lift-off margin 0.8)
    return frame.assign(rop_cv=0.1, rop_std_m_h=1.0, wob_min_kn=80.0, wob_max_kn=120.0,
                        wob_mean_kn=100.0)  # fmt: skip


def ids(frame: pd.DataFrame) -> list[str]:
    return list(frame["run_id"])


def test_default_objective_ranks_only_believable_runs():
    """Default: maximize ROP among valid, not stalled, not stick-slip runs → good_a, good_b."""
    frame = summary()
    assert ids(rank(frame)) == ["good_a", "good_b"]
    assert list(feasible(frame)) == [False, False, False, True, False, True, False]
    assert feasible(frame).dtype == bool


def test_constraints_from_a_study_file():
    """{maximize: rop, subject_to: {severity max 0.5}}: good_a (0.9) drops out; the stick-slip
    run (1.2) too; required flags still hold."""
    objective = parse_objective(
        {"maximize": "rop_mean_m_h", "subject_to": {"stick_slip_severity": {"max": 0.5}}}
    )
    assert ids(rank(summary(), objective)) == ["good_b"]


def test_minimize_and_flags_and_labels():
    objective = parse_objective(
        {
            "minimize": "stick_slip_severity",
            "subject_to": {"regime": {"in": ["smooth", "oscillating"]}, "valid": True},
        }
    )
    assert objective.sense == "minimize"
    assert ids(rank(summary(), objective)) == ["nan", "good_b", "good_a"]


def test_empty_subject_to_keeps_only_the_required_constraints():
    """subject_to: {} lets the stick-slip run in, never the invalid or stalled ones."""
    objective = parse_objective({"maximize": "rop_mean_m_h", "subject_to": {}})
    assert ids(rank(summary(), objective)) == ["stick", "good_a", "good_b"]


def test_missing_column_fails_every_run():
    frame = summary().drop(columns="valid")
    assert not feasible(frame).any()


def test_flags_read_from_parquet_with_nulls(tmp_path):
    """Flags stored as Parquet booleans with nulls come back as objects; they still work."""
    path = tmp_path / "s.parquet"
    summary().to_parquet(path)
    assert ids(rank(pd.read_parquet(path))) == ["good_a", "good_b"]


def test_default_vibration_limits_keep_a_shaky_fast_run_out():
    """good_a (18 m/h) breaks one limit at a time: ROP spread 30 % of its mean (> 25 %),
    severity 1.3 (> 1.2), WOB 10–200 kN about 100 kN (swing 1.9 > 1, margin 0.1 < 0.25);
    each time good_b (17 m/h) is the best run, and back within the limits good_a is."""
    for change in (
        {"rop_cv": 0.3},
        {"stick_slip_severity": 1.3},
        {"wob_min_kn": 10.0, "wob_max_kn": 200.0},
        {"wob_min_kn": 20.0},  # swing 1.0 (at the limit), margin 0.2 (below 0.25)
    ):
        frame = summary()
        for column, value in change.items():
            frame.loc[frame["run_id"] == "good_a", column] = value
        assert ids(rank(frame)) == ["good_b"], change
    assert ids(rank(summary()))[0] == "good_a"


def test_derived_metrics_from_the_stored_wob():
    """wob_swing = (max − min) / mean = 0.4 and lift_off_margin = min / mean = 0.8 for
    80–120 kN about 100 kN; NaN where the mean WOB is 0 or a column is missing."""
    frame = summary()
    frame.loc[0, "wob_mean_kn"] = 0.0
    swing = DERIVED_METRICS["wob_swing"].column(frame)
    margin = DERIVED_METRICS["lift_off_margin"].column(frame)
    assert swing.iloc[1:].tolist() == pytest.approx([0.4] * 6)
    assert margin.iloc[1:].tolist() == pytest.approx([0.8] * 6)
    assert math.isnan(swing.iloc[0]) and math.isnan(margin.iloc[0])
    assert DERIVED_METRICS["wob_swing"].column(frame.drop(columns="wob_max_kn")).isna().all()
    objective = parse_objective(
        {"maximize": "rop_mean_m_h", "subject_to": {"wob_swing": {"max": 0.3}}}
    )
    assert ids(rank(frame, objective)) == []


def test_no_real_gain_goes_to_the_steadiest_run():
    """Three runs within 0.1 % of the fastest (17.340, 17.335, 17.330 m/h) rank by ROP
    spread (3, 1.5, 2 m/h → the 17.335 first); a run 1 % slower stays behind them all,
    however steady; an objective without a tie-break keeps the plain order."""
    rows = [("a", 17.340, 3.0), ("b", 17.335, 1.5), ("c", 17.330, 2.0), ("d", 17.16, 0.1)]
    frame = pd.DataFrame(rows, columns=["run_id", "rop_mean_m_h", "rop_std_m_h"]).assign(
        status="ok", valid=True, stalled=False, regime="oscillating", stick_slip_severity=0.5,
        rop_cv=0.1, wob_min_kn=80.0, wob_max_kn=120.0, wob_mean_kn=100.0,
    )  # fmt: skip
    assert ids(rank(frame)) == ["b", "c", "a", "d"]
    assert ids(rank(frame, Objective())) == ["a", "b", "c", "d"]


def test_pareto_front_of_believable_runs():
    """ROP vs severity over valid, not stalled runs (stick, good_a, good_b; nan lacks ROP):
    stick (25, 1.2), good_a (18, 0.9), good_b (17, 0.1) are all non-dominated; adding a
    dominated run (16, 0.5) leaves the front unchanged; bounce and stall never appear."""
    frame = summary()
    extra = pd.DataFrame(
        [("dominated", "ok", 16.0, 0.5, True, False, "oscillating")], columns=frame.columns[:7]
    )
    front = pareto_front(pd.concat([frame, extra], ignore_index=True))
    assert ids(front) == ["good_b", "good_a", "stick"]


def test_describe():
    assert DEFAULT_OBJECTIVE.describe() == (
        "maximize rop_mean_m_h among finished runs with valid is true, stalled is false, "
        "regime not in {stick-slip}, rop_cv <= 0.25, stick_slip_severity <= 1.2, "
        "wob_swing <= 1, lift_off_margin >= 0.25; within 0.1 % of the best, the smallest "
        "rop_std_m_h"
    )
    assert Constraint("x", min=1, max=2).describe() == "x >= 1 and x <= 2"


@pytest.mark.parametrize(
    "raw, words",
    [
        ({"maximize": "rop"}, ["report.objective.maximize", "'rop'", "rop_mean_m_h"]),
        ({"maximize": "rop_mean_m_h", "minimize": "mse_mpa"}, ["exactly one"]),
        ({}, ["exactly one of maximize or minimize"]),
        ({"maximise": "rop_mean_m_h"}, ["maximise", "did you mean maximize"]),
        ({"maximize": "regime"}, ["not a numeric metric"]),
        (
            {"maximize": "rop_mean_m_h", "subject_to": {"severity": {"max": 1}}},
            ["report.objective.subject_to.severity", "unknown metric", "stick_slip_severity"],
        ),
        (
            {"maximize": "rop_mean_m_h", "subject_to": {"valid": "yes"}},
            ["subject_to.valid", "true or false"],
        ),
        (
            {"maximize": "rop_mean_m_h", "subject_to": {"mse_mpa": {"max": "low"}}},
            ["subject_to.mse_mpa.max", "a number"],
        ),
        (
            {"maximize": "rop_mean_m_h", "subject_to": {"mse_mpa": {"min": 5, "max": 1}}},
            ["min 5 is larger than max 1"],
        ),
        (
            {"maximize": "rop_mean_m_h", "subject_to": {"mse_mpa": {"below": 1}}},
            ["unknown key 'below'", "min, max"],
        ),
        (
            {"maximize": "rop_mean_m_h", "subject_to": {"regime": {"not_in": ["sticky"]}}},
            ["subject_to.regime.not_in", "'sticky'", "smooth, oscillating, stick-slip"],
        ),
        ("rop", ["expected a mapping"]),
    ],
)
def test_parse_errors_name_the_key_and_the_allowed_values(raw, words):
    with pytest.raises(StudySpecError) as info:
        parse_objective(raw)
    for word in words:
        assert word in str(info.value)


STUDY = """
name: obj
grid:
  rock.wob_kn: [100, 120]
report:
  objective: {maximize: rop_mean_m_h, subject_to: {stick_slip_severity: {max: 0.5}}}
"""


def test_study_yaml_carries_the_objective():
    spec = parse_study(STUDY)
    assert spec.objective == Objective(
        "rop_mean_m_h", "maximize", (Constraint("stick_slip_severity", max=0.5),)
    )
    assert parse_study("name: plain\n").objective == DEFAULT_OBJECTIVE


def test_study_yaml_error_names_the_file(tmp_path):
    bad = STUDY.replace("stick_slip_severity", "sev")
    with pytest.raises(StudySpecError, match=r"obj\.yaml: report\.objective\.subject_to\.sev"):
        parse_study(bad, path=tmp_path / "obj.yaml")
