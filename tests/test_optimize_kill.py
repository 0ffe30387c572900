"""An optimization killed (SIGKILL, with its workers) mid-way resumes to the same evaluations."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.storage import read_manifest, read_summary, read_timeseries
from tests.test_reliability_processes import sigterm_and_wait

pytestmark = pytest.mark.slow

STUDY = """\
name: killopt
base:
  simulation.duration_s: 20
  metrics.window_start_s: 5
optimize:
  variables: {excitation.frequency_rad_s: [0.05, 2.0], excitation.amplitude_kn: [0, 40]}
  objective: {maximize: rop_mean_m_h}
  subject_to: {wob_min_kn: {min: 10}}
  budget: 48
  batch: 4
  seed: 3
"""


def _command(study: Path, results: Path) -> list[str]:
    return [sys.executable, "-m", "pipeline", "study", str(study), "--results", str(results),
            "--jobs", "2", "--quiet"]  # fmt: skip


def _evaluations(directory: Path) -> list[str]:
    summary = read_summary(directory)
    return summary[summary["trial"].notna()].sort_values("trial")["run_id"].tolist()


def test_killed_optimization_resumes_to_the_uninterrupted_result(tmp_path: Path) -> None:
    """Killed once >= 3 parts are stored, the rerun computes only the rest: its 48 evaluations
    are those of an uninterrupted run, in the same order, each stored once with its history."""
    study = tmp_path / "killopt.yaml"
    study.write_text(STUDY)
    results = tmp_path / "results"
    parts = results / "killopt" / "parts"
    process = subprocess.Popen(_command(study, results), stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and process.poll() is None:
            if len(list(parts.glob("part-*.parquet"))) >= 3:
                break
            time.sleep(0.02)
        assert process.poll() is None, "the optimization ended before it could be killed"
    finally:
        os.killpg(os.getpgid(process.pid), signal.SIGKILL)
        process.wait(timeout=30)
    stored_before = len(list(parts.glob("part-*.parquet")))
    done = subprocess.run(_command(study, results), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    counts = read_manifest(results / "killopt")["counts"]
    assert counts["skipped"] >= stored_before and counts["computed"] == 49 - counts["skipped"]

    fresh = tmp_path / "fresh"
    again = subprocess.run(_command(study, fresh), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    directory = results / "killopt"
    assert _evaluations(directory) == _evaluations(fresh / "killopt")
    summary = read_summary(directory)
    assert len(summary) == 49 and summary["run_id"].is_unique
    assert set(read_timeseries(directory)["run_id"]) == set(summary["run_id"])


@pytest.mark.parametrize("to_group", [False, True], ids=["parent", "group"])
def test_sigterm_stops_an_optimization_as_an_interrupt(tmp_path: Path, to_group: bool) -> None:
    """SIGTERM (to the parent, or to its whole group as `timeout` and SLURM send it) once 2
    parts are stored: exit 143 with 'Interrupted (SIGTERM). N of 49 runs are stored (0
    failed)…' last, N the manifest's count; manifest state 'interrupted'; summary rows =
    N. (It used to kill the process outright, with no manifest of the session; and the
    line said '0 of 0 runs', counting the runs of a grid the optimization has not.)"""
    study = tmp_path / "killopt.yaml"
    study.write_text(STUDY.replace("duration_s: 20", "duration_s: 60"))
    results = tmp_path / "results"
    parts = results / "killopt" / "parts"
    process = subprocess.Popen(_command(study, results), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and len(list(parts.glob("part-*.parquet"))) < 2:
        time.sleep(0.02)
    err = sigterm_and_wait(process, to_group)
    last = err.strip().splitlines()[-1]
    manifest = read_manifest(results / "killopt")
    assert manifest["state"] == "interrupted"
    stored = manifest["counts"]["ok"]
    assert last == (f"Interrupted (SIGTERM). {stored} of 49 runs are stored (0 failed); "
                    "rerun the same command to resume.")  # fmt: skip
    assert 0 < stored < 49 and len(read_summary(results / "killopt")) == stored
    assert "Traceback" not in err
