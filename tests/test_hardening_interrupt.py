"""Ctrl-C stops every command within a second: exit 130, one line, no traceback.

Each command is started as a user starts it, given time to get into its work (imports,
the first runs, the first figures), then sent SIGINT; the test measures from the signal
to the process's end. `pipeline query` has its own case in test_hardening_query.py.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
LONG_SIMULATION = ["--set", "simulation.method=Radau", "--set", "simulation.duration_s=5000",
                   "--set", "string.n_elements=30"]  # fmt: skip


def _interrupt(command: list[str], after_s: float, cwd: Path) -> tuple[int, float, str]:
    """Start ``pipeline COMMAND``, SIGINT it ``after_s`` later: (exit status, seconds from
    the signal to the end, stderr)."""
    process = subprocess.Popen(
        [sys.executable, "-m", "pipeline", *command],
        cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(after_s)
    assert process.poll() is None, f"{command[0]} ended before the signal"
    sent = time.monotonic()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=30)
    return process.returncode, time.monotonic() - sent, err


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A working directory with the smoke study's results (and its study file)."""
    root = tmp_path_factory.mktemp("interrupt")
    shutil.copytree(REPO / "studies", root / "studies")
    (root / "studies" / "long.yaml").write_text(
        "name: long\n"
        "description: runs that take a while, to be interrupted\n"
        "base: {simulation.duration_s: 3000, string.n_elements: 60}\n"
        "grid: {rock.wob_kn: [100, 110, 120, 130, 140, 150]}\n"
    )
    done = subprocess.run(
        [sys.executable, "-m", "pipeline", "study", "smoke", "--quiet"],
        cwd=root, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return root


@pytest.mark.slow
@pytest.mark.parametrize(
    "command, after_s",
    [
        (["simulate", *LONG_SIMULATION], 4.0),
        (["study", "long"], 6.0),
        (["report", "smoke"], 2.0),
        (["stability", "--set", "string.n_elements=4000"], 2.5),
    ],
    ids=["simulate", "study", "report", "stability"],
)
def test_ctrl_c_stops_the_command_within_a_second(
    workdir: Path, command: list[str], after_s: float
) -> None:
    status, seconds, err = _interrupt(command, after_s, workdir)
    assert status == 130, (status, err[-2000:])
    assert "Traceback" not in err, err[-2000:]
    last = err.strip().splitlines()[-1]
    assert last.startswith("Interrupted (SIGINT)."), err[-2000:]
    assert seconds < 1.0, f"{command[0]} took {seconds:.2f} s to stop"


@pytest.mark.slow
def test_a_study_stopped_by_ctrl_c_keeps_its_results_readable(workdir: Path) -> None:
    """The study stopped above left its summary and manifest, and its lock free: the
    dry run of the same study reads them and plans the rest."""
    done = subprocess.run(
        [sys.executable, "-m", "pipeline", "study", "long", "--dry-run"],
        cwd=workdir, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (workdir / "results" / "long" / "summary.parquet").is_file()
    assert (workdir / "results" / "long" / "manifest.json").is_file()
