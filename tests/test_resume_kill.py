"""Resume after SIGKILL: a real study killed twice mid-run and rerun, loses, repeats nothing."""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from pipeline.storage import completed_run_ids, read_manifest, read_summary, read_timeseries

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        importlib.util.find_spec("pipeline.execution.point") is None,
        reason="the real simulation (pipeline.execution.point) is not there yet",
    ),
]

WOBS = [100, 104, 108, 112, 116, 120, 124, 128, 132, 136, 140, 144]
STUDY = f"""\
name: killme
description: resumed after SIGKILL
base:
  simulation.duration_s: 20
  metrics.window_start_s: 5
grid:
  rock.wob_kn: {WOBS}
"""


def _command(study: Path, results: Path) -> list[str]:
    return [sys.executable, "-m", "pipeline", "study", str(study), "--results", str(results),
            "--jobs", "2"]  # fmt: skip


def _kill_after_parts(
    study: Path, results: Path, parts: int, signal_number: int = signal.SIGKILL
) -> None:
    """Start the study and signal its whole process group once ``parts`` parts exist."""
    process = subprocess.Popen(
        _command(study, results),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its loky workers share the group: kill them too
    )
    parts_dir = results / "killme" / "parts"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and process.poll() is None:
            if len(list(parts_dir.glob("part-*.parquet"))) >= parts:
                break
            time.sleep(0.02)
        assert process.poll() is None, "the study ended before it could be killed"
    finally:
        with_group = os.getpgid(process.pid)
        os.killpg(with_group, signal_number)
        process.wait(timeout=30)


def test_kill_and_resume(tmp_path: Path) -> None:
    """12 runs: killed after >= 2 and >= 5 stored parts, the rerun completes the study with
    every run id exactly once (12 rows, all ok), 201 samples per run (20 s at 0.1 s), no
    temporary file left and every Parquet file readable."""
    study = tmp_path / "killme.yaml"
    study.write_text(STUDY)
    results = tmp_path / "results"
    directory = results / "killme"
    _kill_after_parts(study, results, 2)
    first = completed_run_ids(directory)
    assert len(first) >= 2
    _kill_after_parts(study, results, len(first) + 3)
    second = completed_run_ids(directory)
    assert first <= second and len(second) >= len(first) + 3

    done = subprocess.run(_command(study, results), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    summary = read_summary(directory)
    assert len(summary) == 12 and summary["run_id"].is_unique
    assert sorted(summary["rock.wob_kn"]) == [float(w) for w in WOBS]
    assert (summary["status"] == "ok").all()
    counts = read_manifest(directory)["counts"]
    assert counts["skipped"] == len(second) and counts["computed"] == 12 - len(second)
    sizes = read_timeseries(directory).groupby("run_id").size()
    assert sorted(sizes.index) == sorted(summary["run_id"]) and (sizes == 201).all()
    assert not [p for p in directory.rglob("*") if p.name.endswith((".tmp", ".corrupt"))]
    for path in directory.rglob("*.parquet"):
        pq.read_metadata(path)


def test_resumed_study_keeps_the_first_sessions_times(tmp_path: Path) -> None:
    """Interrupted by SIGTERM after >= 2 parts, then resumed to the end: the manifest keeps
    the first invocation (its start, end, runs computed, state 'interrupted') and adds the
    resumption's; the study's start stays the first one's, its end is the resumption's,
    the computed runs of the two sessions add up to the 12 runs, and `pipeline list` says
    how many sessions there were."""
    study = tmp_path / "killme.yaml"
    # runs long enough that the signal lands while runs remain, not after the last one
    study.write_text(STUDY.replace("simulation.duration_s: 20", "simulation.duration_s: 1000"))
    results = tmp_path / "results"
    directory = results / "killme"
    _kill_after_parts(study, results, 2, signal.SIGTERM)
    first = read_manifest(directory)
    assert first["state"] == "interrupted" and len(first["sessions"]) == 1
    done = subprocess.run(_command(study, results), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    manifest = read_manifest(directory)
    one, two = manifest["sessions"]
    assert one == first["sessions"][0]
    assert (one["state"], two["state"]) == ("interrupted", "finished")
    assert one["computed"] >= 2 and one["computed"] + two["computed"] == 12
    assert manifest["started_utc"] == one["started_utc"] == first["started_utc"]
    assert manifest["finished_utc"] == two["finished_utc"] >= two["started_utc"]
    assert two["started_utc"] >= one["finished_utc"]
    listing = subprocess.run(
        [sys.executable, "-m", "pipeline", "list", "--results", str(results),
         "--studies", str(tmp_path)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    row = next(line for line in listing.stdout.splitlines() if line.startswith("killme"))
    assert "complete" in row and row.endswith(f"{two['finished_utc']} (2 sessions)")
