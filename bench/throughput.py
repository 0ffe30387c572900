"""Benchmark 3: study throughput, a 1 000-run grid end to end through the study runner.

A 40 × 25 grid (excitation frequency × amplitude; 100-s, 7-element runs, metrics and
decimated histories stored as Parquet) on two loky workers, through
:func:`pipeline.execution.runner.run_study` into a temporary results directory. Each repeat
is a fresh Python process, so it pays for starting the workers and loading the JIT cache
in each, as a user's ``pipeline study`` does; peak memory is sampled from the workers' RSS.
Each repeat also runs the same study as the command ``pipeline study FILE`` (interleaved,
so both see the same load): its wall time from start to exit is the figure users see.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from bench._common import REPO_ROOT, Row

NAME = "throughput"
JOBS = 2
STUDY_YAML = """\
name: bench_throughput
description: Benchmark grid, 40 excitation frequencies x 25 amplitudes.
base:
  simulation.duration_s: 100
  string.n_elements: 7
  metrics.window_start_s: 30
grid:
  excitation.frequency_rad_s: {{linspace: [0.05, 1.5, {n_frequencies}]}}
  excitation.amplitude_kn: {{linspace: [0, 40, {n_amplitudes}]}}
"""


class _MemorySampler(threading.Thread):
    """Polls the RSS of this process and its descendants every ``period_s``; keeps each peak.

    (Not ``getrusage``: Linux carries ``ru_maxrss`` over fork and exec, so a child started
    by a big process reports its parent's peak.) Every 0.25 s: at 0.05 s the polling (a
    process listing and each child's command line) cost the measured process about 2 s
    of CPU over a study.
    """

    def __init__(self, period_s: float = 0.25) -> None:
        super().__init__(daemon=True)
        self.period_s = period_s
        self.peaks: dict[int, tuple[int, str]] = {}
        self.own_peak = 0
        self._stop_event = threading.Event()

    def run(self) -> None:
        import psutil

        me = psutil.Process()
        while not self._stop_event.is_set():
            self.own_peak = max(self.own_peak, me.memory_info().rss)
            for child in me.children(recursive=True):
                try:
                    rss = child.memory_info().rss
                    command = " ".join(child.cmdline())
                except (psutil.NoSuchProcess, psutil.AccessDenied):
                    continue
                previous = self.peaks.get(child.pid, (0, command))[0]
                self.peaks[child.pid] = (max(previous, rss), command)
            self._stop_event.wait(self.period_s)

    def stop(self) -> None:
        self._stop_event.set()
        self.join()


def _child(results_root: str, n_frequencies: int, n_amplitudes: int) -> dict[str, Any]:
    """One end-to-end run of the study in this (fresh) process."""
    started = time.perf_counter()
    from pipeline.execution.runner import run_study
    from pipeline.study import parse_study

    spec = parse_study(STUDY_YAML.format(n_frequencies=n_frequencies, n_amplitudes=n_amplitudes))
    imported = time.perf_counter()
    sampler = _MemorySampler()
    sampler.start()
    outcome = run_study(spec, results_root=Path(results_root), jobs=JOBS, progress=False)
    finished = time.perf_counter()
    sampler.stop()
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=True)
    workers = {
        pid: rss
        for pid, (rss, command) in sampler.peaks.items()
        if "loky" in command and "resource_tracker" not in command
    }
    size = sum(f.stat().st_size for f in Path(results_root).rglob("*") if f.is_file())
    return {
        "runs": len(spec.runs),
        "ok": outcome.ok,
        "failed": outcome.failed,
        "run_study_s": finished - imported,
        "import_and_parse_s": imported - started,
        "worker_peak_rss_mib": sorted(rss / 2**20 for rss in workers.values()),
        "parent_peak_rss_mib": sampler.own_peak / 2**20,
        "results_mib": size / 2**20,
    }


def _one_repeat(n_frequencies: int, n_amplitudes: int) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="bench-throughput-") as results_root:
        command = [
            sys.executable,
            "-m",
            "bench.throughput",
            "--child",
            results_root,
            str(n_frequencies),
            str(n_amplitudes),
        ]
        started = time.perf_counter()
        done = subprocess.run(
            command, cwd=REPO_ROOT, capture_output=True, text=True, check=False, env={**os.environ}
        )
        process_s = time.perf_counter() - started
    if done.returncode != 0:
        raise RuntimeError(f"throughput child failed:\n{done.stderr}")
    data: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    data["process_s"] = process_s
    return data


def _one_command(n_frequencies: int, n_amplitudes: int) -> dict[str, float]:
    """``pipeline study FILE --results TMP`` as a user types it: wall and CPU of all processes."""
    with tempfile.TemporaryDirectory(prefix="bench-throughput-cli-") as folder:
        study = Path(folder) / "bench_throughput.yaml"
        study.write_text(STUDY_YAML.format(n_frequencies=n_frequencies, n_amplitudes=n_amplitudes))
        command = [sys.executable, "-m", "pipeline", "study", str(study), "--results",
                   str(Path(folder) / "results"), "--jobs", str(JOBS), "--quiet"]  # fmt: skip
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        done = subprocess.run(command, cwd=REPO_ROOT, capture_output=True, text=True, check=False)
        wall_s = time.perf_counter() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"pipeline study failed:\n{done.stderr}")
    cpu_s = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall_s, "cpu_s": cpu_s, "load_average_1min": os.getloadavg()[0]}


def run(
    repeats: int = 5, n_frequencies: int = 40, n_amplitudes: int = 25
) -> tuple[dict[str, Any], list[Row]]:
    """Median wall time and runs per second of the study, and the workers' peak memory."""
    _one_repeat(2, 2)  # warm-up: the JIT cache on disk is current
    repeats_data, commands = [], []
    for _ in range(repeats):  # interleaved: both see the same load
        repeats_data.append(_one_repeat(n_frequencies, n_amplitudes))
        commands.append(_one_command(n_frequencies, n_amplitudes))
    runs = repeats_data[0]["runs"]
    walls = [r["run_study_s"] for r in repeats_data]
    wall = statistics.median(walls)
    process = statistics.median(r["process_s"] for r in repeats_data)
    worker_peak = max(max(r["worker_peak_rss_mib"], default=float("nan")) for r in repeats_data)
    results = {
        "jobs": JOBS,
        "grid": [n_frequencies, n_amplitudes],
        "repeats": repeats_data,
        "median_run_study_s": wall,
        "median_process_s": process,
        "runs_per_s": runs / wall,
        "worker_peak_rss_mib": worker_peak,
        "commands": commands,
        "median_command_s": statistics.median(c["wall_s"] for c in commands),
        "median_command_cpu_s": statistics.median(c["cpu_s"] for c in commands),
    }
    rows = [
        Row(
            "3 throughput",
            f"{runs} runs, {JOBS} workers: run_study wall",
            wall,
            "s",
            "target < 20; repeats " + ", ".join(f"{t:.1f}" for t in walls),
        ),
        Row(
            "3 throughput", "runs per second (incl. Parquet)", runs / wall, "runs/s", "target >= 50"
        ),
        Row("3 throughput", "whole process (interpreter + imports too)", process, "s"),
        Row(
            "3 throughput",
            f"`pipeline study` from a fresh process: wall ({JOBS} workers)",
            results["median_command_s"],
            "s",
            "target <= 5 on 2 idle cores; repeats "
            + ", ".join(f"{c['wall_s']:.1f}" for c in commands),
        ),
        Row(
            "3 throughput",
            "`pipeline study`: CPU of all its processes",
            results["median_command_cpu_s"],
            "s",
            "load average " + ", ".join(f"{c['load_average_1min']:.1f}" for c in commands),
        ),
        Row("3 throughput", "peak RSS per worker", worker_peak, "MiB"),
        Row(
            "3 throughput",
            "peak RSS of the parent",
            statistics.median(r["parent_peak_rss_mib"] for r in repeats_data),
            "MiB",
        ),
        Row(
            "3 throughput",
            "ok runs",
            float(min(r["ok"] for r in repeats_data)),
            f"of {runs}",
            f"results {repeats_data[0]['results_mib']:.0f} MiB (summary + 0.1-s histories)",
        ),
    ]
    return results, rows


if __name__ == "__main__" and len(sys.argv) == 5 and sys.argv[1] == "--child":
    print(json.dumps(_child(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))))
