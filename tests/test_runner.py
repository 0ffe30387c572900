"""Runner with the fake simulation: failure rows, exit status, fail-fast, resume, force, dry run."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import PipelineError
from pipeline.execution.backends import chunk_size, chunks
from pipeline.execution.chunks import tapered_chunks
from pipeline.execution.progress import Progress
from pipeline.execution.runner import run_one, run_study
from pipeline.storage import (
    CorruptPartWarning,
    completed_run_ids,
    part_files,
    read_manifest,
    read_summary,
    read_timeseries,
)
from tests._fakes import fake_simulate, make_spec, no_simulate

WOBS = [100.0, 110.0, 120.0, 130.0, 140.0, 150.0]


def _run(spec, tmp_path: Path, **options):
    options.setdefault("jobs", 1)
    options.setdefault("simulate", fake_simulate)
    options.setdefault("progress", False)
    return run_study(spec, results_root=tmp_path, **options)


def test_ok_study_stores_rows_timeseries_manifest(tmp_path: Path) -> None:
    """6 ok runs: 6 rows with rop_mean_m_h = wob/10, 21 samples each (2 s at 0.1 s), exit 0."""
    spec = make_spec(WOBS)
    outcome = _run(spec, tmp_path)
    assert (outcome.total, outcome.ok, outcome.failed, outcome.exit_status) == (6, 6, 0, 0)
    directory = tmp_path / "fake"
    summary = read_summary(directory)
    assert summary["run_id"].tolist() == [run.run_id for run in spec.runs]
    np.testing.assert_allclose(summary["rop_mean_m_h"], np.array(WOBS) / 10)
    assert summary["rock.wob_kn"].tolist() == WOBS
    assert (summary["simulation.duration_s"] == 2.0).all()
    assert (summary["n_steps"] == 201).all() and (summary["error"] == "").all()
    series = read_timeseries(directory)
    assert series.groupby("run_id").size().to_dict() == {run.run_id: 21 for run in spec.runs}
    first = series[series["run_id"] == spec.runs[0].run_id]
    np.testing.assert_allclose(first["t_s"], np.arange(21) * 0.1, atol=1e-12)
    manifest = read_manifest(directory)
    assert manifest["counts"] == {
        "total": 6, "ok": 6, "failed": 0, "pending": 0, "skipped": 0, "computed": 6,
        "unsettled": 0,
    }  # fmt: skip
    assert manifest["study"] == "fake" and manifest["backend"] == "loky"
    assert manifest["state"] == "finished" and manifest["started_utc"].endswith("Z")
    assert (directory / "study.yaml").read_text() == spec.source_text


def test_failures_are_rows_and_exit_status_is_1(tmp_path: Path) -> None:
    """Exception, failed status, non-finite state and timeout each give a failed row with the
    simulation's own message; exit 1."""
    spec = make_spec([100.0, 13.0, 66.0, 77.0, 99.0])
    outcome = _run(spec, tmp_path, run_timeout_s=0.1)
    assert (outcome.ok, outcome.failed, outcome.exit_status) == (1, 4, 1)
    summary = read_summary(tmp_path / "fake").set_index("rock.wob_kn")
    assert summary.loc[13.0, "error"] == "ValueError: unlucky 13"
    assert summary.loc[66.0, "error"] == "solver diverged"
    assert summary.loc[77.0, "error"] == "non-finite state"
    assert summary.loc[99.0, "error"] == "TimeoutError: run exceeded its 0.1 s wall-time limit"
    assert (summary.loc[[13.0, 66.0, 77.0, 99.0], "status"] == "failed").all()
    assert summary.loc[[13.0, 66.0, 77.0, 99.0], "rop_mean_m_h"].isna().all()
    assert summary.loc[100.0, "status"] == "ok"
    assert read_timeseries(tmp_path / "fake")["run_id"].unique().tolist() == [spec.runs[0].run_id]
    assert read_manifest(tmp_path / "fake")["counts"]["failed"] == 4


def test_run_one_never_raises() -> None:
    """A simulate returning None gives a failed record ('AttributeError: ...'), not an exception."""
    run = make_spec([100.0]).runs[0]
    record = run_one(run, simulate=lambda params, time_limit_s: None)
    assert record.status == "failed" and record.error.startswith("AttributeError: ")
    assert record.overrides == {"rock.wob_kn": 100.0, "simulation.duration_s": 2.0}
    ok = run_one(run, simulate=fake_simulate, keep_timeseries=True, timeseries_dt_s=0.5)
    assert ok.ok and len(ok.timeseries["t_s"]) == 5


def test_fail_fast_stops_at_first_failure(tmp_path: Path) -> None:
    """Runs 100, 13, 110, 120 with one job and fail-fast: 100 ok, 13 failed, 2 pending; exit 1."""
    outcome = _run(make_spec([100.0, 13.0, 110.0, 120.0]), tmp_path, fail_fast=True)
    assert (outcome.ok, outcome.failed, outcome.pending, outcome.exit_status) == (1, 1, 2, 1)
    assert len(read_summary(tmp_path / "fake")) == 2
    assert read_manifest(tmp_path / "fake")["counts"]["pending"] == 2


def test_resume_skips_done_runs(tmp_path: Path) -> None:
    """A second invocation computes nothing (its simulate would raise) and writes no part."""
    spec = make_spec(WOBS)
    _run(spec, tmp_path)
    parts = part_files(tmp_path / "fake")
    again = _run(spec, tmp_path, simulate=no_simulate)
    assert (again.computed, again.skipped, again.ok, again.exit_status) == (0, 6, 6, 0)
    assert part_files(tmp_path / "fake") == parts


def test_resume_after_partial_study(tmp_path: Path) -> None:
    """3 of 6 runs stored: the full study computes the other 3; each run id once in the summary."""
    _run(make_spec(WOBS[:3]), tmp_path)
    outcome = _run(make_spec(WOBS), tmp_path)
    assert (outcome.skipped, outcome.computed, outcome.ok) == (3, 3, 6)
    summary = read_summary(tmp_path / "fake")
    assert summary["run_id"].is_unique and len(summary) == 6


def test_force_recomputes_and_overwrites(tmp_path: Path) -> None:
    """--force computes all 6 again; summary and timeseries hold each run exactly once."""
    spec = make_spec(WOBS)
    _run(spec, tmp_path)
    outcome = _run(spec, tmp_path, force=True)
    assert (outcome.computed, outcome.skipped, outcome.ok) == (6, 0, 6)
    directory = tmp_path / "fake"
    assert read_summary(directory)["run_id"].is_unique
    assert (read_timeseries(directory).groupby("run_id").size() == 21).all()
    assert len(read_timeseries(directory)) == 6 * 21


def test_corrupt_part_is_recomputed(tmp_path: Path) -> None:
    """A truncated part: the rerun warns, recomputes just its runs, and ends with 6 unique rows."""
    spec = make_spec(WOBS)
    _run(spec, tmp_path)
    first = part_files(tmp_path / "fake")[0]
    first.write_bytes(first.read_bytes()[:50])
    with pytest.warns(CorruptPartWarning):
        outcome = _run(spec, tmp_path)
    assert outcome.computed == 1 and outcome.ok == 6  # 6 runs on 1 job: one run per part
    summary = read_summary(tmp_path / "fake")
    assert sorted(summary["run_id"]) == sorted(run.run_id for run in spec.runs)


def test_dry_run_writes_nothing(tmp_path: Path) -> None:
    """A dry run prints '6 runs: 0 already done, 6 to run' and the axis, creates no directory."""
    out = io.StringIO()
    outcome = _run(make_spec(WOBS), tmp_path, dry_run=True, out=out)
    assert outcome.exit_status == 0 and outcome.dry_run
    text = out.getvalue()
    assert "[fake] 6 runs: 0 already done, 6 to run" in text
    assert "rock.wob_kn: 6 values (100, 110, 120, 130, 140, 150)" in text
    assert not (tmp_path / "fake").exists()
    _run(make_spec(WOBS[:2]), tmp_path)
    out = io.StringIO()
    _run(make_spec(WOBS), tmp_path, dry_run=True, out=out)
    assert "6 runs: 2 already done, 4 to run" in out.getvalue()


# The fake run raises KeyboardInterrupt inside a loky worker (a real worker ignores SIGINT),
# and loky's manager thread then looks up the task it already dropped (KeyError): noise
# of the fake, not of the study, which the test checks below.
@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_interrupt_keeps_finished_runs(tmp_path: Path) -> None:
    """A KeyboardInterrupt at the 3rd run propagates; the 2 finished runs are in the summary."""
    spec = make_spec([100.0, 110.0, 3.0, 120.0])
    with pytest.raises(KeyboardInterrupt):
        _run(spec, tmp_path)
    assert len(read_summary(tmp_path / "fake")) == 2
    assert read_manifest(tmp_path / "fake")["state"] == "interrupted"
    assert completed_run_ids(tmp_path / "fake") == {r.run_id for r in spec.runs[:2]}


@pytest.mark.slow
def test_two_loky_workers_match_one(tmp_path: Path) -> None:
    """40 runs on 2 loky workers (14 chunks of <= 3) give the same summary as on 1 job."""
    spec = make_spec([100.0 + i for i in range(40)])
    _run(spec, tmp_path / "one")
    outcome = _run(spec, tmp_path / "two", jobs=2)
    assert (outcome.ok, outcome.failed) == (40, 0)
    one = read_summary(tmp_path / "one" / "fake").drop(columns="elapsed_s")
    two = read_summary(tmp_path / "two" / "fake").drop(columns="elapsed_s")
    pd.testing.assert_frame_equal(one, two)


def test_no_timeseries_when_study_says_so(tmp_path: Path) -> None:
    """With timeseries: false nothing is stored under timeseries/ and the reader gives no rows."""
    _run(make_spec(WOBS[:2], timeseries=False), tmp_path)
    assert read_timeseries(tmp_path / "fake").empty
    assert not list((tmp_path / "fake").glob("timeseries/*.parquet"))


@pytest.mark.parametrize(
    "options",
    [{"jobs": 0}, {"backend": "spark"}, {"scheduler": "tcp://x:1"}, {"run_timeout_s": 0.0}],
)
def test_bad_options_are_user_errors(tmp_path: Path, options: dict) -> None:
    """Bad jobs, backend, scheduler without dask, zero timeout: PipelineError, nothing written."""
    with pytest.raises(PipelineError):
        _run(make_spec(WOBS), tmp_path, **options)
    assert not (tmp_path / "fake").exists()


def test_chunking() -> None:
    """Chunk size ~ n / (8 workers): 1000 runs on 2 workers → 63; 5 → 1; 10^5 → capped at 64."""
    assert chunk_size(1000, 2) == 63
    assert chunk_size(5, 2) == 1
    assert chunk_size(100_000, 2) == 64
    assert chunks([1, 2, 3, 4, 5], 2) == [[1, 2], [3, 4], [5]]


def test_tapered_chunks_halve_the_last_ones() -> None:
    """1000 runs, chunks of 63, 2 workers: the first 748 in 63s (the last 55), the last 252 =
    2 x 2 x 63 in 9 chunks of 28; every run once, in order. Chunks under 8 stay as they are."""
    runs = list(range(1000))
    parts = tapered_chunks(runs, 63, 2)  # type: ignore[arg-type]
    assert [len(p) for p in parts] == [63] * 11 + [55] + [28] * 9
    assert [run for part in parts for run in part] == runs
    assert tapered_chunks(runs[:40], 3, 2) == chunks(runs[:40], 3)  # type: ignore[arg-type]


def test_plain_progress_lines() -> None:
    """Off a terminal, 20 runs one by one print 10 lines (every 10 %) in the documented form."""
    stream = io.StringIO()
    bar = Progress("freq_sweep", 20, stream=stream)
    for i in range(20):
        bar.update(1, int(i == 4))
    bar.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10
    pattern = r"\[freq_sweep\] 20/20 runs, 1 failed, [0-9.]+ runs/s, ETA 0 s"
    assert re.fullmatch(pattern, lines[-1])
    assert lines[0].startswith("[freq_sweep] 2/20 runs, 0 failed")
    assert lines[2].startswith("[freq_sweep] 6/20 runs, 1 failed")


def test_workers_start_early_only_when_a_plain_study_has_runs_left(tmp_path: Path) -> None:
    """pipeline study's first look at a study file: a grid with no results yet, runs pending,
    another file stored, --force, or --retry-failed with failures → start workers; a sweep,
    an optimization, a stability study, a finished identical study, an unreadable file → not."""
    from pipeline.execution.pool import worth_starting
    from pipeline.storage import study_dir, write_manifest, write_study_file

    text = "name: early\ngrid:\n  rock.wob_kn: [100, 110]\n"
    study = tmp_path / "early.yaml"
    study.write_text(text)
    root = tmp_path / "results"
    assert worth_starting(study, root, False, False)
    for other in (
        "sweep:\n  axis: rock.wob_kn\n",
        "optimize:\n  budget: 4\n",
        "analysis: stability\n",
    ):
        (tmp_path / "other.yaml").write_text(text + other)
        assert not worth_starting(tmp_path / "other.yaml", root, False, False), other
    assert not worth_starting(tmp_path / "missing.yaml", root, False, False)
    directory = study_dir(root, "early")
    write_study_file(directory, text)
    for counts, expected in [
        ({"total": 2, "pending": 0, "failed": 0}, False),
        ({"total": 2, "pending": 1, "failed": 0}, True),
        ({"total": 2, "pending": 0, "failed": 1}, False),
    ]:
        write_manifest(directory, {"counts": counts})
        assert worth_starting(study, root, False, False) is expected, counts
    assert worth_starting(study, root, False, True)  # --retry-failed, one failed
    assert worth_starting(study, root, True, False)  # --force
    write_study_file(directory, text + "# edited\n")
    assert worth_starting(study, root, False, False)
