"""Optimization studies: the ask–evaluate–tell loop over stored runs.

The simulation is replaced by a closed-form stand-in of the two variables
``f = excitation.frequency_rad_s`` and ``a = excitation.amplitude_kn``::

    rop_mean_m_h        = 20 - 4 (f - 1.2)^2 - ((a - 12) / 10)^2
    stick_slip_severity = a / 40

and every run valid and not stalled. Maximized subject to severity <= 0.25 (a <= 10)
(and the required valid, not stalled), the optimum is f = 1.2, a = 10,
ROP = 19.96 m/h; without the constraint it is a = 12, ROP = 20.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest

from pipeline.execution.point import PointResult
from pipeline.execution.runner import run_optimization
from pipeline.metrics import failed_metrics
from pipeline.model.parameters import ModelParams
from pipeline.model.result import TIMESERIES_NAMES
from pipeline.storage import read_manifest, read_summary, read_timeseries
from pipeline.study import parse_study
from tests._fakes import _result

OPTIMUM = {"excitation.frequency_rad_s": 1.2, "excitation.amplitude_kn": 10.0}
OPTIMUM_ROP = 19.96


def analytic_simulate(params: ModelParams, *, time_limit_s: float | None = None) -> PointResult:
    f, a = params.excitation.frequency_rad_s, params.excitation.amplitude_kn
    t = np.arange(11) * 0.1
    series = {name: np.full(len(t), f + a) for name in TIMESERIES_NAMES}
    series["t_s"] = t
    metrics = dict(failed_metrics())
    metrics["rop_mean_m_h"] = 20 - 4 * (f - 1.2) ** 2 - ((a - 12) / 10) ** 2
    metrics["stick_slip_severity"] = a / 40
    metrics.update(valid=True, stalled=False)  # every feasible run must be believable
    return _result("ok", "", metrics, series, params, 10, 20)


def killing_simulate(params: ModelParams, *, time_limit_s: float | None = None) -> PointResult:
    """``analytic_simulate``, except that A_ex = 33 kN SIGKILLs its own process (a worker's)."""
    if params.excitation.amplitude_kn == 33:
        os.kill(os.getpid(), signal.SIGKILL)
    return analytic_simulate(params, time_limit_s=time_limit_s)


def never_simulate(params: ModelParams, *, time_limit_s: float | None = None) -> PointResult:
    raise AssertionError("every evaluation should have been found stored")


def _study(budget: int, *, name: str = "opt", seed: int = 1, extra: str = "") -> str:
    return f"""\
name: {name}
base:
  simulation.duration_s: 1
  simulation.output_dt_s: 0.1
optimize:
  variables: {{excitation.frequency_rad_s: [0.05, 2.0], excitation.amplitude_kn: [0, 40]}}
  objective: {{maximize: rop_mean_m_h}}
  subject_to: {{stick_slip_severity: {{max: 0.25}}}}
  budget: {budget}
  seed: {seed}
{extra}"""


def _optimize(text: str, root: Path, simulate=analytic_simulate, **options):  # type: ignore[no-untyped-def]
    spec = parse_study(text)
    options.setdefault("jobs", 1)
    return spec, run_optimization(
        spec, results_root=root, progress=False, simulate=simulate, **options
    )


def _evaluations(directory: Path) -> list[str]:
    summary = read_summary(directory)
    trials = summary[summary["trial"].notna()].sort_values("trial")
    return trials["run_id"].tolist()


@pytest.mark.slow
def test_finds_the_constrained_optimum(tmp_path: Path) -> None:
    """120 evaluations: the best feasible point is within 0.02 m/h of 19.96 at a <= 10.

    The reference point (f = 0, outside the bounds) is stored beside the budget.
    """
    spec, outcome = _optimize(_study(120), tmp_path, jobs=2)
    assert spec.optimize is not None and not spec.optimize.reference_in_bounds
    assert outcome.total == outcome.ok == 121 and outcome.computed == 121
    block = read_manifest(outcome.directory)["optimization"]
    assert block["evaluations"] == 120
    assert OPTIMUM_ROP - block["best_value"] < 0.02, block
    assert block["best_point"]["excitation.amplitude_kn"] <= 10.0
    assert abs(block["best_point"]["excitation.frequency_rad_s"] - 1.2) < 0.1
    summary = read_summary(outcome.directory)
    assert spec.optimize.reference.run_id in set(summary["run_id"])
    assert math.isnan(summary.set_index("run_id").loc[spec.optimize.reference.run_id, "trial"])


@pytest.mark.slow
def test_same_seed_same_points_other_seed_other_points(tmp_path: Path) -> None:
    """Seeded: two runs with seed 1 ask the same 24 points in the same order; seed 2 does not."""
    _, first = _optimize(_study(24), tmp_path / "a")
    _, second = _optimize(_study(24), tmp_path / "b")
    _, other = _optimize(_study(24, seed=2), tmp_path / "c")
    assert _evaluations(first.directory) == _evaluations(second.directory)
    assert _evaluations(first.directory) != _evaluations(other.directory)


@pytest.mark.slow
def test_resumes_by_replay_and_a_rerun_costs_nothing(tmp_path: Path) -> None:
    """A study stopped after 24 of 40 evaluations resumes: the 24 are replayed from storage
    (same run ids, same order), 16 are computed; a third invocation computes none."""
    _, short = _optimize(_study(24), tmp_path)
    assert short.computed == 25
    _, longer = _optimize(_study(40), tmp_path)
    assert longer.computed == 16 and longer.skipped == 25
    _, fresh = _optimize(_study(40), tmp_path / "fresh")
    assert _evaluations(longer.directory) == _evaluations(fresh.directory)
    _, again = _optimize(_study(40), tmp_path, simulate=never_simulate)
    assert again.computed == 0 and again.ok == 41


def test_resumed_optimization_keeps_each_sessions_times(tmp_path: Path) -> None:
    """Budget 6 (7 runs with the reference), then 10, then 10 again: the manifest lists
    three sessions, oldest first, each with its own start and end and the runs it computed
    (7, 4, 0), the study's start stays the first session's and its end is the last one's."""
    _, first = _optimize(_study(6), tmp_path)
    one = read_manifest(first.directory)
    assert len(one["sessions"]) == 1
    _optimize(_study(10), tmp_path)
    _, last = _optimize(_study(10), tmp_path, simulate=never_simulate)
    manifest = read_manifest(last.directory)
    sessions = manifest["sessions"]
    assert sessions[0] == one["sessions"][0]
    assert [s["computed"] for s in sessions] == [7, 4, 0]
    assert [s["state"] for s in sessions] == ["finished"] * 3
    starts = [s["started_utc"] for s in sessions]
    ends = [s["finished_utc"] for s in sessions]
    assert all(a <= b for a, b in zip(starts, ends, strict=True))
    assert all(end <= start for end, start in zip(ends[:-1], starts[1:], strict=True))
    assert manifest["started_utc"] == one["started_utc"] == starts[0]
    assert manifest["finished_utc"] == ends[-1]
    assert manifest["optimization"]["evaluations"] == 10


@pytest.mark.slow
def test_evaluations_stored_by_another_study_are_reused(tmp_path: Path) -> None:
    """A second study with the same problem under another name computes nothing: its 30
    evaluations (and the reference) are copied with their histories from the first."""
    _, first = _optimize(_study(30, name="first"), tmp_path)
    _, second = _optimize(_study(30, name="second"), tmp_path, simulate=never_simulate)
    assert second.computed == 0 and second.ok == 31
    assert read_manifest(second.directory)["optimization"]["reused_from_other_studies"] == 31
    assert _evaluations(second.directory) == _evaluations(first.directory)
    histories = read_timeseries(second.directory)
    assert histories["run_id"].nunique() == 31


def test_force_recomputes_and_reuses_nothing(tmp_path: Path) -> None:
    """--force: every evaluation computed again, none copied from the other study."""
    _optimize(_study(10, name="first"), tmp_path)
    _, second = _optimize(_study(10, name="second"), tmp_path, force=True)
    assert second.computed == 11
    assert read_manifest(second.directory)["optimization"]["reused_from_other_studies"] == 0


def test_reference_inside_the_bounds_is_the_first_evaluation(tmp_path: Path) -> None:
    """With amplitude bounds [0, 40] and frequency [0, 2], the defaults (0, 0) are trial 0."""
    text = _study(8).replace("[0.05, 2.0]", "[0.0, 2.0]")
    spec, outcome = _optimize(text, tmp_path)
    assert spec.optimize is not None and spec.optimize.reference_in_bounds
    assert outcome.total == 8
    assert _evaluations(outcome.directory)[0] == spec.optimize.reference.run_id


def test_a_grid_beside_optimize_is_the_starting_design(tmp_path: Path) -> None:
    """grid over the variables: its 4 points are evaluations 0-3 (after no reference)."""
    grid = "grid:\n  excitation.frequency_rad_s: [0.5, 1.5]\n  excitation.amplitude_kn: [5, 20]\n"
    spec, outcome = _optimize(_study(12, extra=grid), tmp_path)
    summary = read_summary(outcome.directory)
    first = summary[summary["trial"] < 4].sort_values("trial")
    pairs = list(zip(first["excitation.frequency_rad_s"], first["excitation.amplitude_kn"],
                     strict=True))  # fmt: skip
    assert pairs == [(0.5, 5.0), (0.5, 20.0), (1.5, 5.0), (1.5, 20.0)]


@pytest.mark.slow
def test_dask_backend_gives_the_same_evaluations(tmp_path: Path) -> None:
    """The same seeded optimization on a local Dask cluster asks and stores the same points."""
    _, loky = _optimize(_study(16), tmp_path / "loky", jobs=2)
    _, dask = _optimize(_study(16), tmp_path / "dask", jobs=2, backend="dask")
    assert _evaluations(loky.directory) == _evaluations(dask.directory)
    shutil.rmtree(tmp_path)


def test_feasibility_agrees_with_the_objective_module() -> None:
    """Row by row, the optimizer's feasibility (violations <= 0) is exactly
    pipeline.study.objective.feasible on the table: 400 random rows with NaN numbers,
    missing flags, both statuses and every regime label."""
    import pandas as pd

    from pipeline.study.objective import feasible

    text = _study(10).replace(
        "{stick_slip_severity: {max: 0.25}}",
        "{stick_slip_severity: {max: 0.25}, wob_min_kn: {min: 10, max: 90}, settled: true, "
        "regime: {not_in: [stick-slip]}}",
    )
    spec = parse_study(text)
    assert spec.optimize is not None
    rng = np.random.default_rng(5)
    n = 400

    def flags() -> list[object]:
        return [bool(v) if v < 2 else None for v in rng.integers(0, 3, n)]

    frame = pd.DataFrame({
        "status": rng.choice(["ok", "failed"], n, p=[0.9, 0.1]),
        "rop_mean_m_h": np.where(rng.random(n) < 0.1, np.nan, rng.uniform(10, 20, n)),
        "stick_slip_severity": np.where(rng.random(n) < 0.1, np.nan, rng.uniform(0, 0.5, n)),
        "wob_min_kn": rng.uniform(0, 100, n),
        "valid": flags(), "stalled": flags(), "settled": flags(),
        "regime": rng.choice(["smooth", "oscillating", "stick-slip"], n),
    })  # fmt: skip
    mine = [spec.optimize.feasible(r) for r in frame.to_dict("records")]
    theirs = feasible(frame, spec.optimize.objective).tolist()
    assert mine == theirs and 0 < sum(mine) < n


def test_listing_counts_the_budget(tmp_path: Path) -> None:
    """`pipeline list`: an optimization of budget 12 (reference outside the bounds) has
    13 runs; 'not run' before, 'partial 7 of 13' after a budget-6 start, then 'complete'."""
    from pipeline.api import study_states

    studies, results = tmp_path / "studies", tmp_path / "results"
    studies.mkdir()
    (studies / "opt.yaml").write_text(_study(12))

    def state() -> tuple[int | None, str]:
        (entry,) = [s for s in study_states(results, studies) if s.name == "opt"]
        return entry.runs, entry.state

    assert state() == (13, "not run")
    _optimize(_study(6), results)
    assert state() == (13, "partial 7 of 13")
    _optimize(_study(12), results)
    assert state() == (13, "complete")


def test_shipped_optimize_excitation() -> None:
    """studies/optimize_excitation.yaml: frequency, amplitude and k_d; max mean ROP with
    severity <= 0.8 among valid, not stalled runs; budget 400 in batches of 8, seed 1;
    300-s runs; the reference (no excitation) lies outside the frequency bounds."""
    from pipeline.study import load_study

    spec = load_study("optimize_excitation", studies_dir=Path(__file__).parents[1] / "studies")
    opt = spec.optimize
    assert opt is not None
    assert opt.variables == {
        "excitation.frequency_rad_s": (0.05, 2.0),
        "excitation.amplitude_kn": (0.0, 40.0),
        "top_drive.kd": (0.0, 1e5),
    }
    assert opt.goal == "maximize rop_mean_m_h"
    described = [c.describe() for c in opt.constraints]
    assert described == ["valid is true", "stalled is false", "stick_slip_severity <= 0.8"]
    assert (opt.budget, opt.batch, opt.seed) == (400, 8, 1)
    assert opt.reference.params.simulation.duration_s == 300.0
    assert not opt.reference_in_bounds


@pytest.mark.slow  # worker deaths and retries, on both backends
@pytest.mark.parametrize("backend", ["loky", "dask"])
def test_an_evaluation_that_kills_its_worker_is_a_failed_trial(tmp_path: Path, backend) -> None:  # type: ignore[no-untyped-def]
    """The starting design's A_ex = 33 kN point kills its worker every time: it is stored
    as failed, 'worker died', and the optimization spends the rest of its budget."""
    grid = "grid:\n  excitation.frequency_rad_s: [0.5]\n  excitation.amplitude_kn: [33]\n"
    _, outcome = _optimize(
        _study(10, extra=grid), tmp_path, simulate=killing_simulate, jobs=2, backend=backend
    )
    summary = read_summary(outcome.directory).set_index("run_id")
    culprit = summary[summary["excitation.amplitude_kn"] == 33]
    assert len(culprit) == 1 and culprit["trial"].iloc[0] == 0
    assert culprit["status"].iloc[0] == "failed"
    assert culprit["error"].iloc[0].startswith("worker died"), culprit["error"].iloc[0]
    assert outcome.total == 11 and outcome.failed == 1 and outcome.ok == 10
    block = read_manifest(outcome.directory)["optimization"]
    assert block["evaluations"] == 10 and block["best_value"] is not None
