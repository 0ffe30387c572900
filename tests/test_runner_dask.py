"""The dask backend: a real process LocalCluster gives the same stored results as loky, and
a run that kills its worker ends as it does on loky (a failed row, the study finished)."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from pipeline.execution.runner import run_study
from pipeline.storage import read_manifest, read_summary, read_timeseries
from tests._fakes import fake_simulate, killing_simulate, make_spec

pytestmark = pytest.mark.slow  # starts dask clusters

distributed = pytest.importorskip("distributed")


def _frames(directory: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    summary = read_summary(directory).sort_values("run_id").drop(columns="elapsed_s")
    series = read_timeseries(directory).sort_values(["run_id", "t_s"])
    return summary.reset_index(drop=True), series.reset_index(drop=True)


def test_dask_local_cluster_matches_loky(tmp_path: Path) -> None:
    """6 real 5-s runs on a 2-worker process LocalCluster (own scheduler address) and on loky:
    identical summaries (sorted by run id, elapsed_s dropped) and identical timeseries."""
    spec = make_spec([100.0, 110.0, 120.0, 130.0, 140.0, 150.0], duration_s=5.0)
    loky = run_study(spec, results_root=tmp_path / "loky", jobs=2, progress=False)
    assert (loky.ok, loky.failed) == (6, 0)
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    ) as cluster:
        dask = run_study(
            spec,
            results_root=tmp_path / "dask",
            backend="dask",
            scheduler=cluster.scheduler_address,
            progress=False,
        )
    assert (dask.ok, dask.failed) == (6, 0)
    loky_summary, loky_series = _frames(tmp_path / "loky" / "fake")
    dask_summary, dask_series = _frames(tmp_path / "dask" / "fake")
    pd.testing.assert_frame_equal(loky_summary, dask_summary)
    pd.testing.assert_frame_equal(loky_series, dask_series)
    manifest = read_manifest(tmp_path / "dask" / "fake")
    assert manifest["backend"] == "dask" and manifest["scheduler"] == cluster.scheduler_address


def test_dask_starts_and_closes_its_own_cluster(tmp_path: Path) -> None:
    """Without a scheduler, backend='dask' starts a 2-worker LocalCluster: 8 fake runs, one
    failing (wob 13), stored once each; no dask client is left behind."""
    spec = make_spec([100.0, 13.0, 110.0, 120.0, 130.0, 140.0, 150.0, 160.0])
    outcome = run_study(
        spec,
        results_root=tmp_path,
        backend="dask",
        jobs=2,
        simulate=fake_simulate,
        progress=False,
    )
    assert (outcome.ok, outcome.failed, outcome.exit_status) == (7, 1, 1)
    summary = read_summary(tmp_path / "fake")
    assert sorted(summary["run_id"]) == sorted(run.run_id for run in spec.runs)
    with pytest.raises(ValueError):
        distributed.get_client()


def test_dask_a_run_that_kills_its_worker_becomes_a_failed_row(tmp_path: Path) -> None:
    """8 runs on the 2-worker LocalCluster the runner starts, one of them (WOB 55) SIGKILLs
    its worker every time: the study finishes, 7 runs ok and that one failed, named, with
    loky's reason 'worker died (exit SIGKILL(-9): killed, often by the out-of-memory
    killer); it did 2 times running alone'. (Left to dask's own retries the study hung
    for ever once the scheduler gave the task up after 4 deaths.) A rerun computes nothing."""
    wobs = [100.0, 110.0, 55.0, 120.0, 130.0, 140.0, 150.0, 160.0]
    spec = make_spec(wobs)
    run = dict(results_root=tmp_path, backend="dask", jobs=2, progress=False,
               simulate=killing_simulate)  # fmt: skip
    outcome = run_study(spec, **run)
    assert (outcome.ok, outcome.failed, outcome.pending) == (7, 1, 0)
    culprit = spec.runs[2].run_id
    summary = read_summary(tmp_path / "fake").set_index("run_id")
    assert summary.loc[culprit, "error"] == (
        "worker died (exit SIGKILL(-9): killed, often by the out-of-memory killer); "
        "it did 2 times running alone"
    )
    assert outcome.failures == ((culprit, summary.loc[culprit, "error"]),)
    assert (summary.drop(culprit)["status"] == "ok").all()
    assert run_study(spec, **run).computed == 0


@pytest.fixture
def outside_cluster(tmp_path: Path) -> Iterator[str]:
    """A 2-worker dask cluster in a process of its own (its workers are not the study's
    children), allowing each task 1 failure; yields its scheduler address."""
    code = (
        "import time; from distributed import LocalCluster\n"
        "c = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=':0')\n"
        "print(c.scheduler_address, flush=True)\n"
        "time.sleep(900)\n"
    )
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"}
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, cwd=Path(__file__).parents[1],
                               env=env, start_new_session=True)  # fmt: skip
    try:
        assert process.stdout is not None
        yield process.stdout.readline().decode().strip()
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)


def test_dask_scheduler_of_ones_own(tmp_path: Path, outside_cluster: str) -> None:
    """The same 8 runs on a cluster of another process, whose scheduler gives a task up
    after 2 worker deaths: 7 ok (its workers, not children of the study, do not take
    themselves for orphans and exit), and WOB 55 failed after one give-up while alone,
    which stands for 2 deaths: 'worker died (dask: 2 workers died running it); it did
    2 times running alone'."""
    spec = make_spec([100.0, 110.0, 55.0, 120.0, 130.0, 140.0, 150.0, 160.0])
    outcome = run_study(spec, results_root=tmp_path, backend="dask", scheduler=outside_cluster,
                        progress=False, simulate=killing_simulate)  # fmt: skip
    assert (outcome.ok, outcome.failed, outcome.pending) == (7, 1, 0)
    error = read_summary(tmp_path / "fake").set_index("run_id").loc[spec.runs[2].run_id, "error"]
    assert error == "worker died (dask: 2 workers died running it); it did 2 times running alone"
