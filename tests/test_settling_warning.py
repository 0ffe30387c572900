"""The end-of-study warning when more than 10 % of the finished runs did not settle."""

from __future__ import annotations

import json

import pytest

from pipeline.execution.point import PointResult
from pipeline.execution.runner import run_study
from pipeline.model.parameters import ModelParams
from tests._fakes import _result, fake_simulate, make_spec


def settling_simulate(params: ModelParams, *, time_limit_s: float | None = None) -> PointResult:
    """fake_simulate, with runs at WOB >= 150 kN unsettled."""
    result = fake_simulate(params, time_limit_s=time_limit_s)
    metrics = {**result.metrics, "settled": params.rock.wob_kn < 150}
    return _result("ok", "", metrics, result.timeseries, params, result.n_steps, result.n_rhs)


@pytest.mark.parametrize(
    "wobs, unsettled, warns",
    [
        ([100, 110, 120, 130, 140, 150, 160, 170, 180, 190], 5, True),  # 50 %
        ([100, 101, 102, 103, 104, 105, 106, 107, 108, 150], 1, False),  # 10 %: not more
        ([100, 101, 102, 103, 104, 105, 106, 107, 150, 151], 2, True),  # 20 %
    ],
)
def test_study_warns_when_more_than_a_tenth_is_unsettled(tmp_path, capsys, wobs, unsettled, warns):
    """The outcome and the manifest count the unsettled runs; above 10 % a warning on stderr
    names the count, the share and the fix (a longer simulation.duration_s, or an auto
    window)."""
    outcome = run_study(
        make_spec(wobs), results_root=tmp_path, jobs=1, progress=False, simulate=settling_simulate
    )
    assert outcome.unsettled == unsettled
    manifest = json.loads((tmp_path / "fake" / "manifest.json").read_text())
    assert manifest["counts"]["unsettled"] == unsettled
    err = capsys.readouterr().err
    if warns:
        assert f"{unsettled} of {len(wobs)} finished runs" in err
        assert "simulation.duration_s: 4" in err  # twice the 2-s runs
        assert "metrics.window: auto" in err
    else:
        assert "did not settle" not in err
