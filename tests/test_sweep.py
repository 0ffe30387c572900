"""Sequential sweeps: the ``sweep:`` section, chains run in order with the state carried, resume."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import StudySpecError
from pipeline.execution.point import simulate_params
from pipeline.execution.runner import run_study
from pipeline.storage import read_summary, read_timeseries, retract
from pipeline.study.spec import parse_study
from pipeline.study.sweep import sweep_sequence

STUDY = """
name: hysteresis
description: a small up-down sweep
base:
  simulation.duration_s: 100
  simulation.output_dt_s: 0.05
  metrics.window_start_s: 50
  rock.eps_rad_s: 0.5
grid:
  top_drive.target_rpm: [100, 120]
sweep:
  axis: rock.wob_kn
  values: [70, 80, 110]
outputs:
  timeseries_dt_s: 0.05
"""


def test_up_down_sequence_visits_the_top_once() -> None:
    """``up-down`` over [a, b, c] is a, b, c, b, a with branches up, up, up, down, down."""
    assert sweep_sequence([1, 2, 3], "up-down") == [
        (1, "up"), (2, "up"), (3, "up"), (2, "down"), (1, "down")
    ]  # fmt: skip
    assert sweep_sequence([1, 2], "down") == [(2, "down"), (1, "down")]


def test_chains_and_run_ids() -> None:
    """Two chains (one per target speed) of five runs each, in sweep order; the same parameters
    going up and coming down have different run ids; the swept axis is one of the axes."""
    spec = parse_study(STUDY)
    assert spec.sweep is not None and len(spec.sweep.chains) == 2
    assert len(spec.runs) == 10 and len({r.run_id for r in spec.runs}) == 10
    chain = [next(r for r in spec.runs if r.run_id == rid) for rid in spec.sweep.chains[1]]
    assert [r.overrides["rock.wob_kn"] for r in chain] == [70.0, 80.0, 110.0, 80.0, 70.0]
    assert {r.overrides["top_drive.target_rpm"] for r in chain} == {120.0}
    assert chain[1].params == chain[3].params
    assert spec.axes["rock.wob_kn"] == (70.0, 80.0, 110.0)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("  direction: sideways\n", "sweep.direction: must be one of up-down, up, down"),
        ("  stride: 2\n", "sweep.stride: unknown key 'stride'"),
        ("  start: hot\n", "sweep.start: must be one of steady, default"),
    ],
)
def test_bad_sweep_sections(edit: str, message: str) -> None:
    """A bad key or value of ``sweep:`` names the key and the allowed values."""
    with pytest.raises(StudySpecError, match=message):
        parse_study(STUDY.replace("outputs:", edit + "outputs:"))


def test_swept_axis_set_twice_or_not_numeric() -> None:
    """The swept axis may not also be in base or grid, and must be a number."""
    with pytest.raises(StudySpecError, match="already set at base.rock.wob_kn"):
        parse_study(STUDY.replace("  rock.eps_rad_s: 0.5\n", "  rock.wob_kn: 80\n"))
    with pytest.raises(StudySpecError, match="is not numeric"):
        parse_study(
            STUDY.replace("axis: rock.wob_kn", "axis: rock.rop_law").replace(
                "[70, 90, 110]", "[linear, regularized]"
            )
        )


@pytest.mark.slow
def test_state_is_carried_and_chains_resume(tmp_path: Path) -> None:
    """Each run starts where the previous one of its chain ended (its first bit-speed sample
    is the previous run's last); going up from steady rotation the bit stays smooth at 70 and
    80 kN, sticks at 110 kN, and coming down keeps the cycle at 80 kN (hysteresis). After the
    last two runs of one chain are forgotten, a rerun computes exactly those two, from the
    stored state, with the same numbers."""
    spec = parse_study(STUDY)
    outcome = run_study(spec, results_root=tmp_path, jobs=2, progress=False)
    assert (outcome.ok, outcome.failed) == (10, 0)
    directory = tmp_path / "hysteresis"
    summary = read_summary(directory).set_index("run_id")
    series = read_timeseries(directory)
    chain = spec.sweep.chains[0]
    for before, after in zip(chain, chain[1:], strict=False):
        last = series[series["run_id"] == before]["bit_rpm"].to_numpy()[-1]
        first = series[series["run_id"] == after]["bit_rpm"].to_numpy()[0]
        assert first == pytest.approx(last, abs=1e-9)
    rows = summary.loc[list(chain)]
    assert rows["sweep_step"].tolist() == [0, 1, 2, 3, 4]
    assert rows["sweep_branch"].tolist() == ["up", "up", "up", "down", "down"]
    assert rows["regime"].tolist()[:3] == ["smooth", "smooth", "stick-slip"]
    assert rows["regime"].iloc[3] != "smooth"  # same parameters as step 1, other branch

    retract(directory, chain[3:])
    again = run_study(spec, results_root=tmp_path, jobs=1, progress=False)
    assert (again.computed, again.skipped, again.ok) == (2, 8, 10)
    redone = read_summary(directory).set_index("run_id").loc[list(chain)]
    np.testing.assert_allclose(redone["bit_rpm_max"], rows["bit_rpm_max"], rtol=1e-9)


def killing_continuation(params, *, time_limit_s=None, initial_state=None):  # type: ignore[no-untyped-def]
    """``simulate_params``, except that 80 kN at 120 RPM SIGKILLs its own process (a worker's)."""
    if params.rock.wob_kn == 80 and params.top_drive.target_rpm == 120:
        os.kill(os.getpid(), signal.SIGKILL)
    return simulate_params(params, time_limit_s=time_limit_s, initial_state=initial_state)


@pytest.mark.slow  # worker deaths and retries, on both backends
@pytest.mark.parametrize("backend", ["loky", "dask"])
def test_a_step_that_kills_its_worker_fails_and_stops_only_its_chain(
    tmp_path: Path, backend
) -> None:  # type: ignore[no-untyped-def]
    """The 120-RPM chain's 80-kN step (step 1) kills its worker every time: it is stored as
    failed, 'worker died', that chain's later steps stay pending, and the 100-RPM chain runs
    to its end with the numbers of an undisturbed sweep."""
    spec = parse_study(STUDY)
    outcome = run_study(
        spec, results_root=tmp_path, jobs=2, progress=False, backend=backend,
        simulate=killing_continuation,
    )  # fmt: skip
    assert (outcome.ok, outcome.failed) == (6, 1)
    summary = read_summary(tmp_path / "hysteresis").set_index("run_id")
    calm, killed = spec.sweep.chains
    assert (summary.loc[list(calm), "status"] == "ok").all()
    assert summary.loc[killed[0], "status"] == "ok"
    assert summary.loc[killed[1], "status"] == "failed"
    assert summary.loc[killed[1], "error"].startswith("worker died"), summary.loc[killed[1]]
    assert not set(killed[2:]) & set(summary.index)  # pending: a rerun retries from step 1
    undisturbed = run_study(spec, results_root=tmp_path / "calm", jobs=2, progress=False)
    reference = read_summary(undisturbed.directory).set_index("run_id").loc[list(calm)]
    np.testing.assert_array_equal(summary.loc[list(calm), "bit_rpm_max"], reference["bit_rpm_max"])


def test_sweep_runs_pass_the_checks_of_every_run() -> None:
    """The memory budget and the histories' step are checked on every sweep run, as on a
    grid's: 100 s at 1e-5 s is 10^7 + 1 samples × 500 B ≈ 4.7 GiB, over the 2 GiB budget
    (blamed on where the duration is set); stored histories every 0.01 s are finer than
    the 0.05-s output step; the same study at 0.05 s and within budget expands."""
    with pytest.raises(StudySpecError, match=r"base\.simulation\.duration_s: .*4\.7 GiB.*chain 1"):
        parse_study(STUDY.replace("output_dt_s: 0.05", "output_dt_s: 0.00001"))
    with pytest.raises(StudySpecError, match=r"outputs\.timeseries_dt_s: 0\.01 is finer"):
        parse_study(STUDY.replace("  timeseries_dt_s: 0.05", "  timeseries_dt_s: 0.01"))
    assert len(parse_study(STUDY).runs) == 10
