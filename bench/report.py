"""Benchmark 9: building a 255-run study's report, HTML and PDF, as a user waits for it.

The shipped ``wob_rpm_map`` study (15 WOB × 17 speeds) is run once into a temporary
results directory; then each repeat is a fresh ``pipeline report wob_rpm_map`` process,
so it pays for its imports, the linear stability overlay and the natural frequencies
(a forked process), the figures (forked workers) and the text pages, as a user's does.
Wall time is what the target is about (≤ 5 s on two idle cores, settled as an absolute
figure); it is quoted beside the load average, and the CPU time of the report and every
process it waited for (``RUSAGE_CHILDREN``) beside it, which load inflates less.
"""

from __future__ import annotations

import os
import resource
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from bench._common import Row, run_python

NAME = "report"
STUDY = "wob_rpm_map"
#: The quick version: a 5 × 4 map of short runs (checks the benchmark code only).
QUICK_YAML = """\
name: bench_report
description: Benchmark map, 5 WOB values x 4 speeds.
base:
  simulation.duration_s: 40
  metrics.window_start_s: 12
grid:
  rock.wob_kn: {range: [80, 160, 20]}
  top_drive.target_rpm: {range: [60, 150, 30]}
report:
  maps:
    - {x: top_drive.target_rpm, y: rock.wob_kn}
"""


def _pipeline(*args: str) -> None:
    run_python(["-m", "pipeline", *args])


def _cpu_of_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(repeats: int = 5, quick: bool = False) -> tuple[dict[str, Any], list[Row]]:
    """Median wall and CPU time [s] of ``pipeline report`` on a 255-run map (20 runs quick)."""
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        results = Path(tmp) / "results"
        if quick:
            study_file = Path(tmp) / "bench_report.yaml"
            study_file.write_text(QUICK_YAML)
            name = "bench_report"
            _pipeline("study", str(study_file), "--results", str(results), "--quiet")
        else:
            name = STUDY
            _pipeline("study", STUDY, "--results", str(results), "--quiet")
        from pipeline.storage import read_summary

        n_runs = len(read_summary(results / name))
        walls, cpus, loads = [], [], []
        for _ in range(repeats):
            loads.append(os.getloadavg()[0])
            cpu = _cpu_of_children()
            started = time.perf_counter()
            _pipeline("report", name, "--results", str(results))
            walls.append(time.perf_counter() - started)
            cpus.append(_cpu_of_children() - cpu)
    wall, cpu, load = statistics.median(walls), statistics.median(cpus), statistics.median(loads)
    what = f"{n_runs}-run"
    results_out = {
        "study": name,
        "runs": n_runs,
        "wall_s": walls,
        "cpu_s": cpus,
        "load_average_1min": loads,
    }
    rows = [
        Row(
            "9 report",
            f"{what} report (HTML + PDF), wall",
            wall,
            "s",
            f"target ≤ 5 s on 2 idle cores; load average {load:.1f}",
        ),  # fmt: skip
        Row(
            "9 report", f"{what} report, CPU of all its processes", cpu, "s", f"median of {repeats}"
        ),  # fmt: skip
    ]
    return results_out, rows
