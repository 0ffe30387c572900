"""The dask backend: a real process LocalCluster gives the same stored results as loky."""

from __future__ import annotations

import logging
from pathlib import Path

import pandas as pd
import pytest

from pipeline.execution.runner import run_study
from pipeline.storage import read_manifest, read_summary, read_timeseries
from tests._fakes import fake_simulate, make_spec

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
        dashboard_address=None,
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
