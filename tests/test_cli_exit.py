"""``cli.exit_now``: the command's quick exit keeps its status, its output and its exit handlers."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def _run(body: str, tmp_path) -> subprocess.CompletedProcess[str]:  # type: ignore[no-untyped-def]
    script = textwrap.dedent(body)
    return subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, timeout=60
    )


def test_quick_exit_flushes_output_and_runs_exit_handlers(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Buffered output (a pipe, not a terminal) arrives whole, the exit status is the
    command's, and ``atexit`` handlers run before the process ends."""
    done = _run(
        """
        import atexit, sys
        from pathlib import Path
        from pipeline.cli import exit_now
        atexit.register(lambda: Path("handler-ran").write_text("yes"))
        for i in range(20000):
            print(f"line {i}")
        print("to stderr", file=sys.stderr)
        exit_now(3)
        print("never")
        """,
        tmp_path,
    )
    assert done.returncode == 3
    lines = done.stdout.splitlines()
    assert len(lines) == 20000 and lines[-1] == "line 19999"
    assert done.stderr.strip() == "to stderr"
    assert (tmp_path / "handler-ran").read_text() == "yes"


def test_quick_exit_waits_for_threads_still_running(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """With another thread alive (a study's workers' managers), the ordinary exit joins it."""
    done = _run(
        """
        import threading, time
        from pathlib import Path
        from pipeline.cli import exit_now
        def late():
            time.sleep(0.3)
            Path("thread-done").write_text("yes")
        threading.Thread(target=late).start()
        exit_now(0)
        """,
        tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "thread-done").read_text() == "yes"
