"""End to end: a study in which a known bit-bounce run and a known stalled run appear.

Four real 300-s runs: the reference point (oscillating, settled), WOB 60 kN (smooth),
the reference point excited with 60 kN at 1.7 rad/s next to the first axial mode
(1.71 rad/s: the WOB swings to about −9 000 kN, bit bounce), and ε = 0.5 rad/s at
40 RPM and 190 kN (the bit averages a few RPM: stalled). The last two have the
highest mean ROP and the first an ordinary one; they are flagged, and neither reaches
the best-runs table nor the Pareto front.
"""

from __future__ import annotations

import pytest

from pipeline.execution.runner import run_study
from pipeline.report.data.results import load_study_data
from pipeline.report.figures.tradeoff import tradeoff_figure
from pipeline.report.words.tables import best_runs_table
from pipeline.storage import read_summary
from pipeline.study.objective import feasible, pareto_front, rank
from pipeline.study.spec import parse_study

STUDY = """
name: trust
base:
  simulation.duration_s: 300
zip:
  excitation.amplitude_kn: [0, 0, 60, 0]
  excitation.frequency_rad_s: [0, 0, 1.7, 0]
  rock.eps_rad_s: [2, 2, 2, 0.5]
  top_drive.target_rpm: [100, 100, 100, 40]
  rock.wob_kn: [120, 60, 120, 190]
"""

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("results")
    spec = parse_study(STUDY)
    outcome = run_study(spec, results_root=root, jobs=1, progress=False)
    assert outcome.ok == 4
    summary = read_summary(root / "trust")
    roles = ("reference", "smooth", "bounce", "stalled")
    by_role = dict(zip(roles, summary["run_id"], strict=True))
    return root / "trust", summary.set_index("run_id", drop=False), by_role


def test_runs_are_flagged(study):
    _, summary, run = study
    reference, smooth = summary.loc[run["reference"]], summary.loc[run["smooth"]]
    bounce, stalled = summary.loc[run["bounce"]], summary.loc[run["stalled"]]
    assert reference["valid"] and reference["settled"] and reference["regime"] == "oscillating"
    assert reference["rop_mean_m_h"] == pytest.approx(17.34, rel=5e-3)
    assert smooth["valid"] and smooth["regime"] == "smooth"
    assert bounce["bit_bounce"] and not bounce["valid"] and bounce["regime"] == "bit-bounce"
    assert bounce["wob_min_kn"] < 0 and bounce["wob_negative_fraction"] > 0
    assert bounce["rock_drives_bit"]
    assert stalled["stalled"] and stalled["regime"] == "stalled"
    assert stalled["bit_speed_ratio"] < 0.5
    # The traps: both have a higher mean ROP than the believable runs.
    assert min(bounce["rop_mean_m_h"], stalled["rop_mean_m_h"]) > reference["rop_mean_m_h"]


def test_flags_are_parquet_booleans(study):
    import pyarrow.parquet as pq

    directory, _, _ = study
    schema = pq.read_schema(directory / "summary.parquet")
    for name in ("bit_bounce", "stalled", "settled", "valid", "rock_drives_bit"):
        assert str(schema.field(name).type) == "bool", name


def test_bounce_and_stalled_stay_out_of_best_and_front(study):
    directory, summary, run = study
    believable = {run["reference"], run["smooth"]}
    assert set(rank(summary)["run_id"]) <= believable
    assert list(rank(summary)["run_id"]) == [run["reference"], run["smooth"]]
    assert set(pareto_front(summary)["run_id"]) <= believable
    assert not feasible(summary)[run["bounce"]] and not feasible(summary)[run["stalled"]]
    data = load_study_data(directory)
    table = best_runs_table(data)
    shown = {row[0] for row in table.rows}
    assert shown == believable
    assert "2 such runs in all" in table.caption
    figure = tradeoff_figure(data)
    assert "4 finished runs; 2 valid and not stalled" in figure.caption
    assert "2 in doubt" in figure.caption


def test_maps_grey_the_runs_that_cannot_be_believed(study):
    """A map of the study's runs hatches the bit-bounce cell, with a legend entry."""
    from pipeline.report.figures.maps import map_figure

    directory, _, _ = study
    data = load_study_data(directory)
    figure = map_figure(data, "rock.wob_kn", "top_drive.target_rpm", 0, "regime")
    labels = [t.get_text() for legend in figure.body.legends for t in legend.get_texts()]
    labels += [
        t.get_text()
        for ax in figure.figure.get_axes()
        if ax.get_legend() is not None
        for t in ax.get_legend().get_texts()
    ]
    # The stalled run (ε = 0.5 rad/s) lies off the panel, which holds ε at its reference value.
    assert "bit bounce (not valid)" in labels
