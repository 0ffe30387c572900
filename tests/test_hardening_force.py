"""`--force` killed at any moment leaves every previously stored run stored or recomputed."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.storage import completed_run_ids, part_files, repair


@pytest.mark.slow
def test_force_killed_at_any_moment_loses_no_stored_run(tmp_path: Path) -> None:
    """A 6 000-point stability study (3 parts), rerun with --force and SIGKILLed after
    1.5, 3, 4.5 … s: after every kill all 6 000 runs are still stored; a last --force
    run to its end recomputes them all (after the next repair every part is newer than
    the first run's)."""
    study = tmp_path / "fk.yaml"
    study.write_text(
        "name: fk\nanalysis: stability\ngrid:\n  rock.wob_kn: {linspace: [60, 200, 60]}\n"
        "  top_drive.target_rpm: {linspace: [40, 200, 100]}\n"
    )
    results = tmp_path / "results"
    argv = [sys.executable, "-m", "pipeline", "study", str(study), "--results", str(results),
            "--quiet"]  # fmt: skip
    subprocess.run(argv, check=True, capture_output=True, timeout=600)
    directory = results / "fk"
    ids = completed_run_ids(directory)
    assert len(ids) == 6000
    first = max(p.stat().st_mtime for p in part_files(directory))
    for delay in (1.5, 3.0, 4.5, 6.0, 8.0):
        process = subprocess.Popen([*argv, "--force"], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)  # fmt: skip
        time.sleep(delay)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
        assert completed_run_ids(directory) == ids
    subprocess.run([*argv, "--force"], check=True, capture_output=True, timeout=600)
    assert completed_run_ids(directory) == ids
    repair(directory)  # as the next run does: superseded rows (and emptied parts) go
    assert completed_run_ids(directory) == ids
    assert min(p.stat().st_mtime for p in part_files(directory)) > first
