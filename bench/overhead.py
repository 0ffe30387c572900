"""Benchmark 8: where a study run's CPU goes, outside the compiled integrator.

The runs of the throughput grid (100-s, 7-element runs; a spread sample of it), each
through :func:`pipeline.execution.records.run_one` with its histories kept, as a study's
worker runs them (:func:`~pipeline.execution.records.run_chunk`), in this process after a
warm-up. CPU time (``time.process_time``) is
split into: the compiled integrator (the kernel calls alone), the metrics, the rest of the
run (assembly and set-up of the run, the Python around the kernel, decimating the
histories, the record), and pickling the record (what the worker sends back). Timings of
one repeat are CPU times of the same runs side by side, so the *ratios* to the kernel's
time hold on a loaded machine; the medians over repeats are reported.

A worker's start-up is measured apart, in fresh interpreters: the CPU its imports take
(``pipeline.execution.records`` and ``pipeline.execution.point``, what a loky worker loads
to run a chunk), and whether they load pandas or pyarrow.
"""

from __future__ import annotations

import json
import pickle
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

from bench._common import REPO_ROOT, Row
from bench.throughput import STUDY_YAML

NAME = "overhead"
_WORKER_IMPORTS = """\
import sys, time
import pipeline.execution.records, pipeline.execution.point
from pipeline.model.fast import simulate_fast
imports = time.process_time()
print(sys.modules.get("pandas") is not None, sys.modules.get("pyarrow") is not None, imports)
"""


class _Clock:
    """Accumulates the CPU time spent inside one function, wherever it is called from."""

    def __init__(self) -> None:
        self.cpu_s = 0.0

    def wrap(self, function: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            started = time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                self.cpu_s += time.process_time() - started

        return timed


def _split(runs: list[Any], repeats: int) -> dict[str, list[float]]:
    """CPU seconds per run of each part, one value per repeat."""
    from pipeline.execution import point
    from pipeline.execution.records import default_simulate, run_one
    from pipeline.model.fast import driver

    kernel, metrics = _Clock(), _Clock()
    kernel_of = driver.kernel_of

    def timed_kernel_of(*args: Any, **kwargs: Any) -> Any:
        compiled, extra = kernel_of(*args, **kwargs)
        return kernel.wrap(compiled), extra

    driver.kernel_of = timed_kernel_of
    compute_metrics = point.compute_metrics
    point.compute_metrics = metrics.wrap(compute_metrics)
    parts: dict[str, list[float]] = {"total": [], "kernel": [], "metrics": [], "pickle": []}
    simulate = default_simulate()  # as run_chunk: resolved once per chunk of runs
    try:
        for run in runs[:4]:  # warm-up: JIT cache load, shared assemblies
            run_one(run, simulate=simulate, keep_timeseries=True)
        for _ in range(repeats):
            kernel.cpu_s = metrics.cpu_s = 0.0
            pickling_s = 0.0
            started = time.process_time()
            for run in runs:
                record = run_one(run, simulate=simulate, keep_timeseries=True)
                if not record.ok:
                    raise RuntimeError(f"overhead benchmark: run {run.run_id} failed")
                pickled = time.process_time()
                pickle.dumps(record, protocol=pickle.HIGHEST_PROTOCOL)
                pickling_s += time.process_time() - pickled
            total_s = time.process_time() - started - pickling_s
            n = len(runs)
            parts["total"].append(total_s / n)
            parts["kernel"].append(kernel.cpu_s / n)
            parts["metrics"].append(metrics.cpu_s / n)
            parts["pickle"].append(pickling_s / n)
    finally:
        driver.kernel_of = kernel_of
        point.compute_metrics = compute_metrics
    return parts


def _worker_imports(repeats: int) -> dict[str, Any]:
    """CPU seconds of a fresh interpreter importing the worker's modules (median)."""
    cpu, loads = [], set()
    for _ in range(repeats):
        done = subprocess.run(
            [sys.executable, "-c", _WORKER_IMPORTS],
            cwd=REPO_ROOT,
            capture_output=True,
            text=True,
            check=True,
        )
        pandas, pyarrow, seconds = done.stdout.split()
        cpu.append(float(seconds))
        loads.add((pandas == "True", pyarrow == "True"))
    return {"cpu_s": statistics.median(cpu), "all_s": cpu, "pandas_pyarrow": sorted(loads)}


def run(repeats: int = 5, n_runs: int = 50) -> tuple[dict[str, Any], list[Row]]:
    """Median CPU per run of kernel, metrics, rest and pickling, and their ratios to the kernel."""
    from pipeline.study import parse_study

    spec = parse_study(STUDY_YAML.format(n_frequencies=40, n_amplitudes=25))
    stride = max(1, len(spec.runs) // n_runs)
    runs = list(spec.runs)[::stride][:n_runs]
    parts = _split(runs, repeats)
    total, kernel, metrics = parts["total"], parts["kernel"], parts["metrics"]
    rest = [t - k - m for t, k, m in zip(total, kernel, metrics, strict=True)]
    ratio = [(t - k + p) / k for t, k, p in zip(total, kernel, parts["pickle"], strict=True)]
    med = {name: statistics.median(values) for name, values in parts.items()}
    med["rest"] = statistics.median(rest)
    startup = _worker_imports(max(1, repeats // 2))
    results = {
        "runs": len(runs),
        "repeats": repeats,
        "cpu_s_per_run": parts,
        "rest_s_per_run": rest,
        "overhead_over_kernel": ratio,
        "worker_imports": startup,
    }
    kernel_ms = med["kernel"] * 1e3
    note = f"{len(runs)} runs of the throughput grid, median of {repeats}"

    def share(name: str) -> str:
        return f"{med[name] / med['kernel']:.0%} of the kernel"

    loads = startup["pandas_pyarrow"]
    rows = [
        Row("8 overhead", "compiled integrator, CPU per run", kernel_ms, "ms", note),
        Row("8 overhead", "metrics, CPU per run", med["metrics"] * 1e3, "ms", share("metrics")),
        Row(
            "8 overhead",
            "rest of run_one (set-up, Python around the kernel, histories, record)",
            med["rest"] * 1e3,
            "ms",
            share("rest"),
        ),
        Row("8 overhead", "pickling the record", med["pickle"] * 1e3, "ms", share("pickle")),
        Row(
            "8 overhead",
            "all outside the kernel / kernel",
            statistics.median(ratio),
            "x",
            "target <= 0.20; repeats " + ", ".join(f"{r:.2f}" for r in ratio),
        ),
        Row(
            "8 overhead",
            "worker imports (fresh interpreter), CPU",
            startup["cpu_s"],
            "s",
            "pandas/pyarrow loaded: " + ", ".join(f"{p}/{a}" for p, a in loads),
        ),
    ]
    return results, rows


if __name__ == "__main__":
    _results, _rows = run(*(int(a) for a in sys.argv[1:3]))
    print(json.dumps([r.as_dict() for r in _rows], indent=1))
