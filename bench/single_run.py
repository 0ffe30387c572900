"""Benchmark 1: one 100-s run of experiment 1 (7 elements), fast default vs BDF.

Both paths at the same tolerances (the defaults, rtol 1e-6 and atol 1e-8), timed side by
side in this process after one warm-up call each (JIT cache load, scipy imports).
"""

from __future__ import annotations

from typing import Any

from bench._common import Row, time_runs
from pipeline.model.parameters import build_params

NAME = "single_run"
EXPERIMENT_1 = {"string.n_elements": 7, "simulation.duration_s": 100.0}


def run(repeats: int = 7, reference_repeats: int = 5) -> tuple[dict[str, Any], list[Row]]:
    """Median wall times [s] of ``simulate`` on both paths and their ratio."""
    fast = build_params(EXPERIMENT_1)
    bdf = fast.with_overrides({"simulation.method": "BDF"})
    results: dict[str, Any] = {
        "params": EXPERIMENT_1,
        "rtol": fast.simulation.rtol,
        "atol": fast.simulation.atol,
    }
    results.update(time_runs([("fast", fast, repeats), ("BDF", bdf, reference_repeats)]))
    ratio = results["BDF"]["median_s"] / results["fast"]["median_s"]
    results["speedup"] = ratio
    fast_run, bdf_run = results["fast"], results["BDF"]
    rows = [
        Row(
            "1 single run",
            f"fast ({fast_run['method']}), 100 s, 7 el",
            fast_run["median_s"],
            "s",
            f"{fast_run['n_steps']} steps, {fast_run['n_rhs']} rhs",
        ),
        Row(
            "1 single run",
            "BDF, same rtol/atol",
            bdf_run["median_s"],
            "s",
            f"{bdf_run['n_steps']} steps, {bdf_run['n_rhs']} rhs",
        ),
        Row("1 single run", "speed-up BDF / fast", ratio, "x", "target >= 100"),
    ]
    return results, rows
