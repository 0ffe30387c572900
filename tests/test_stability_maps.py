"""Linear growth-rate maps and the report's boundary overlay, agreement counts and bands."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.execution.linear_maps import linear_overlay
from pipeline.execution.runner import run_study
from pipeline.model import spectrum as sp
from pipeline.model import stability as st
from pipeline.model.parameters import build_params
from pipeline.model.stability_maps import growth_map
from pipeline.report.data.results import StudyData
from pipeline.report.figures.bifurcation import _edge, hysteresis_band
from pipeline.report.figures.boundaries import agreement_counts, classify
from pipeline.study.spec import parse_study


def _direct(overrides: dict) -> float:
    return st.analyze(build_params(overrides)).spectrum.growth_rate(sp.CONTROLLER_MODE)


@pytest.mark.parametrize(
    ("x", "xs", "y", "ys", "base"),
    [
        ("top_drive.target_rpm", [45.0, 100.0, 190.0], "rock.wob_kn", [70.0, 120.0, 200.0], {}),
        ("rock.eps_rad_s", [0.5, 2.0], "rock.wob_kn", [90.0, 150.0], {"top_drive.target_rpm": 80}),
        ("top_drive.kp", [100.0, 450.0], "top_drive.ki", [20.0, 300.0], {}),
        ("bit.inertia_kg_m2", [200.0, 600.0], "rock.wob_kn", [100.0, 130.0], {}),
    ],
)
def test_growth_map_matches_the_analysis_point_by_point(x, xs, y, ys, base) -> None:
    """Every entry of a map (slope axes interpolated on a dense g(c), gains patched into one
    system, other axes re-assembled) equals the analysis of that point within 1e-4 1/s."""
    grid = growth_map(build_params(base), x, xs, y, ys)
    assert grid.shape == (len(ys), len(xs))
    for i, yv in enumerate(ys):
        for j, xv in enumerate(xs):
            assert grid[i, j] == pytest.approx(_direct({**base, x: xv, y: yv}), abs=1e-4)


def _data(summary: pd.DataFrame) -> StudyData:
    return StudyData(
        name="t", directory=Path("."), description="", summary=summary, manifest={},
        provenance={}, axes={}, fixed={}, maps=(), study_text="", has_timeseries=False,
    )  # fmt: skip


def test_cells_are_classified_by_side_regime_and_settling() -> None:
    """Unstable & oscillating and stable & smooth agree; stable & oscillating is bistable;
    unstable & smooth disagrees; an unsettled run is not judged; failed runs are left out."""
    summary = pd.DataFrame({
        "run_id": list("abcdef"),
        "status": ["ok"] * 5 + ["failed"],
        "regime": ["stick-slip", "smooth", "oscillating", "smooth", "stick-slip", None],
        "settled": [True, True, True, True, False, None],
    })  # fmt: skip
    cells = {"a": 0.1, "b": -0.1, "c": -0.2, "d": 0.05, "e": 0.3, "f": 0.1}
    labels = classify(_data(summary), cells)
    assert labels.to_dict() == {"a": "unstable, oscillates", "b": "stable, smooth",
                                "c": "stable, oscillates", "d": "unstable, smooth",
                                "e": "unsettled"}  # fmt: skip
    assert sum(agreement_counts(_data(summary), cells).values()) == 5


def test_runs_started_at_steady_drilling_are_judged_in_their_maps_classes() -> None:
    """Kicked runs (``simulation.start = steady``) with a UTR: stick-slip (UTR ≥ 0.95, or the
    bit's lowest speed inside the stick band) oscillates, UTR < 0.1 is smooth, in between is
    neither (not counted), and an unsettled run is not judged, whatever its UTR."""
    # target 10 rad/s, stick band 0.5 rad/s: UTR 0.96 stops the bit by either reading
    summary = pd.DataFrame({
        "run_id": list("abcdefg"),
        "status": ["ok"] * 7,
        "regime": ["stick-slip", "smooth", "oscillating", "stick-slip", "smooth", "smooth",
                   "smooth"],
        "settled": [True, True, True, True, True, False, True],
        "utr": [0.96, 0.05, 0.5, 0.955, 0.02, 0.99, 0.3],
        "simulation.start": ["steady"] * 6 + ["default"],
        "top_drive.target_rpm": [10.0 * 30.0 / np.pi] * 7,
        "bit.rgd_angular_speed_rad_s": [0.5] * 7,
    })  # fmt: skip
    cells = {"a": 0.1, "b": -0.1, "c": 0.2, "d": -0.05, "e": 0.05, "f": 0.3, "g": 0.1}
    labels = classify(_data(summary), cells)
    assert labels.to_dict() == {"a": "unstable, oscillates", "b": "stable, smooth",
                                "c": "neither", "d": "stable, oscillates",
                                "e": "unstable, smooth", "f": "unsettled",
                                "g": "unstable, smooth"}  # fmt: skip
    counts = agreement_counts(_data(summary), cells)
    assert (counts["neither"], counts["unsettled"]) == (1, 1)
    # the stick band alone: UTR 0.92 at a target of 1 rad/s leaves 0.08 rad/s < 0.1
    summary.loc[0, ["utr", "top_drive.target_rpm", "bit.rgd_angular_speed_rad_s"]] = [
        0.92, 30.0 / np.pi, 0.1,
    ]  # fmt: skip
    assert classify(_data(summary), cells)["a"] == "unstable, oscillates"


def test_hysteresis_band_from_the_two_branches() -> None:
    """Up: smooth to 90, oscillating from 100; down: oscillating down to 80, smooth at 70:
    the jump is 100, the fold 80, bistable in [80, 100)."""
    up = [(70, "smooth"), (80, "smooth"), (90, "smooth"), (100, "stick-slip"), (110, "stick-slip")]
    down = [(100, "stick-slip"), (90, "oscillating"), (80, "oscillating"), (70, "smooth")]
    rows = pd.DataFrame(
        [{"w": w, "regime": r, "sweep_branch": "up", "sweep_step": i} for i, (w, r) in
         enumerate(up)]
        + [{"w": w, "regime": r, "sweep_branch": "down", "sweep_step": 5 + i} for i, (w, r) in
           enumerate(down)]
    )  # fmt: skip
    band = hysteresis_band(rows, "w")
    assert (band.jump, band.fold, band.bistable) == (100.0, 80.0, True)
    assert (band.jump_doubt, band.fold_doubt, band.width) == ("", "", 20.0)
    # The step that jumped had not settled: the jump says so, the fold (believed) does not.
    rows["valid"], rows["settled"], rows["stalled"] = True, True, False
    jumped = (rows["sweep_branch"] == "up") & (rows["w"] == 100)
    rows.loc[jumped, ["valid", "settled"]] = False
    band = hysteresis_band(rows, "w")
    assert (band.jump, band.fold) == (100.0, 80.0)
    assert (band.jump_doubt, band.fold_doubt) == ("not settled", "")
    assert _edge(band.jump, band.jump_doubt) == "100 (not settled)"
    assert _edge(band.fold, band.fold_doubt) == "80"


@pytest.mark.slow
def test_linear_overlay_of_a_stored_map(tmp_path: Path) -> None:
    """A 3 × 3 WOB × speed study: one boundary over a 300 × 300 grid whose zero contour the
    growth rates straddle, and a growth rate for every run equal to the analysis'."""
    spec = parse_study("""
name: tiny_map
base: {simulation.duration_s: 20, metrics.window_start_s: 10}
grid:
  rock.wob_kn: [80, 120, 160]
  top_drive.target_rpm: [60, 100, 140]
outputs: {timeseries: false}
report:
  maps: [{x: top_drive.target_rpm, y: rock.wob_kn}]
""")
    run_study(spec, results_root=tmp_path, jobs=1, progress=False)
    overlay = linear_overlay(tmp_path / "tiny_map")
    assert overlay is not None and len(overlay["boundaries"]) == 1
    entry = overlay["boundaries"][0]
    growth = np.asarray(entry["growth"])
    assert growth.shape == (300, 300) and growth.min() < 0 < growth.max()
    assert len(overlay["cells"]) == 9
    run = spec.runs[5]
    assert overlay["cells"][run.run_id] == pytest.approx(_direct(run.overrides), abs=1e-12)


def test_stability_study_linearizes_every_point_without_simulating(tmp_path: Path) -> None:
    """``analysis: stability``: every point is a row with the analysis' numbers (no steps),
    the critical WOBs equal the point analysis at each speed, and a rerun computes nothing."""
    spec = parse_study("""
name: tiny_linear
analysis: stability
grid:
  rock.wob_kn: [80, 120]
  top_drive.target_rpm: [60, 100, 140]
""")
    outcome = run_study(spec, results_root=tmp_path, jobs=1, progress=False)
    assert (outcome.ok, outcome.failed) == (6, 0)
    from pipeline.storage import read_summary

    rows = read_summary(tmp_path / "tiny_linear").set_index("run_id")
    assert (rows["n_steps"] == 0).all()
    for run in spec.runs:
        expected = st.analyze(run.params)
        row = rows.loc[run.run_id]
        assert row["growth_rate_1_s"] == pytest.approx(expected.growth_rate_1_s, abs=1e-12)
        assert row["mode"] == expected.mode and bool(row["stable"]) == expected.stable
        assert row["critical_wob_kn"] == pytest.approx(expected.critical_wob_kn, rel=1e-9)
        assert row["critical_wob_any_kn"] == pytest.approx(expected.critical_wob_any_kn, rel=1e-9)
    again = run_study(spec, results_root=tmp_path, jobs=1, progress=False)
    assert again.computed == 0


def test_analysis_key_is_checked() -> None:
    """An unknown analysis names the allowed ones; stability refuses a sweep."""
    with pytest.raises(Exception, match="analysis: must be one of simulation, stability"):
        parse_study("name: x\nanalysis: modal\n")
    with pytest.raises(Exception, match="remove sweep"):
        parse_study("name: x\nanalysis: stability\nsweep: {axis: rock.wob_kn, values: [1, 2]}\n")
