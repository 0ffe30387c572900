"""Shared helpers of the benchmarks: timing by medians, log–log fits, JSON, the table."""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

RESULTS_DIR = Path(__file__).resolve().parent / "results"
REPO_ROOT = Path(__file__).resolve().parents[1]


def run_python(args: list[str], env: dict[str, str] | None = None) -> str:
    """Runs ``python ARGS`` from the repository root and returns its stdout.

    A child that fails raises with its stderr, so a benchmark never quotes a broken run.
    """
    done = subprocess.run(
        [sys.executable, *args], cwd=REPO_ROOT, env=env, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise RuntimeError(f"python {' '.join(args)} failed:\n{done.stderr}")
    return done.stdout


def last_json_line(stdout: str) -> Any:
    """The JSON object a benchmark child prints as its last line."""
    return json.loads(stdout.strip().splitlines()[-1])


@dataclass(frozen=True)
class Row:
    """One line of the printed table."""

    benchmark: str
    quantity: str
    value: float
    unit: str
    note: str = ""  #: target, counts, side figures

    def as_dict(self) -> dict[str, Any]:
        return {
            "benchmark": self.benchmark,
            "quantity": self.quantity,
            "value": self.value,
            "unit": self.unit,
            "note": self.note,
        }


def median_time(function: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    """Median and all wall times [s] of ``repeats`` calls (no warm-up here: call it first)."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return statistics.median(times), times


def time_runs(cases: list[tuple[str, Any, int]]) -> dict[str, dict[str, Any]]:
    """``simulate`` timed per case ``(label, params, repeats)``: one warm-up call (JIT cache
    load, imports) then the median of ``repeats`` wall and CPU times [s], with the warm-up
    run's method, steps, right-hand sides and lowest bit speed [RPM], by label."""
    from pipeline.model.simulate import simulate

    results: dict[str, dict[str, Any]] = {}
    for label, params, repeats in cases:
        warm = simulate(params)
        cpu: list[float] = []

        def timed(p: Any = params, times: list[float] = cpu) -> None:
            started = time.process_time()
            simulate(p)
            times.append(time.process_time() - started)

        median, times = median_time(timed, repeats)
        results[label] = {
            "method": warm.method,
            "median_s": median,
            "times_s": times,
            "cpu_median_s": statistics.median(cpu),
            "n_steps": warm.n_steps,
            "n_rhs": warm.n_rhs,
            "bit_rpm_min": float(warm.timeseries["bit_rpm"].min()),
        }
    return results


def fit_exponent(xs: list[float], ys: list[float]) -> float:
    """Slope of log y against log x (least squares)."""
    import numpy as np

    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def machine() -> dict[str, Any]:
    """What the figures were measured on (the machine is shared: note its load)."""
    import numba
    import numpy
    import scipy

    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=REPO_ROOT,
            capture_output=True,
            text=True,
            check=False,
        ).stdout.strip()
    except OSError:
        commit = ""
    return {
        "utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "commit": commit,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "load_average_1min": os.getloadavg()[0],
    }


def save(name: str, payload: dict[str, Any]) -> Path:
    """Write ``bench/results/<name>.json`` and return its path."""
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    path = RESULTS_DIR / f"{name}.json"
    path.write_text(json.dumps(payload, indent=2, default=float) + "\n")
    return path


def format_value(value: float) -> str:
    if value != value:  # NaN
        return "nan"
    magnitude = abs(value)
    if magnitude == 0 or 1e-3 <= magnitude < 1e5:
        return f"{value:.4g}"
    return f"{value:.3e}"


def table(rows: list[Row]) -> str:
    """The rows as a Markdown table."""
    lines = ["| benchmark | quantity | value | unit | target, notes |", "|---|---|---:|---|---|"]
    for r in rows:
        lines.append(
            f"| {r.benchmark} | {r.quantity} | {format_value(r.value)} | {r.unit} | {r.note} |"
        )
    return "\n".join(lines)
