"""Benchmark: one 100-s RGD run at the reference mesh beside a Tucker–Wang run (target <= 2x).

Experiment 1's string (7 elements) at its default WOB, once under the Tucker–Wang law
on the fast default path and once under ``bit.law = rgd`` on the path RGD runs on
(``simulation.method = default``: scipy's Radau until the compiled kernels carry the rock
surface), same tolerances, timed side by side in this process after one warm-up call of
the Tucker–Wang run (JIT cache load).
"""

from __future__ import annotations

from typing import Any

from bench._common import Row, median_time
from pipeline.model.parameters import build_params
from pipeline.model.result import SimulationResult
from pipeline.model.simulate import simulate

NAME = "rgd"
EXPERIMENT_1 = {"string.n_elements": 7, "simulation.duration_s": 100.0}


def run(
    repeats: int = 3, rgd_repeats: int = 1, duration_s: float = 100.0
) -> tuple[dict[str, Any], list[Row]]:
    """Median wall times [s] of both laws and their ratio."""
    base = {**EXPERIMENT_1, "simulation.duration_s": duration_s}
    tucker_wang = build_params(base)
    rgd = build_params({**base, "bit.law": "rgd"})
    results: dict[str, Any] = {"params": base}
    simulate(tucker_wang)  # warm-up: JIT cache load, scipy imports
    for label, params, count in (("tucker_wang", tucker_wang, repeats), ("rgd", rgd, rgd_repeats)):
        runs: list[SimulationResult] = []
        median, times = median_time(lambda p=params, r=runs: r.append(simulate(p)), count)
        last = runs[-1]
        results[label] = {
            "method": last.method,
            "median_s": median,
            "times_s": times,
            "n_steps": last.n_steps,
            "n_rhs": last.n_rhs,
        }
    ratio = results["rgd"]["median_s"] / results["tucker_wang"]["median_s"]
    results["ratio"] = ratio
    tw, rg = results["tucker_wang"], results["rgd"]
    rows = [
        Row(
            "RGD run",
            f"Tucker–Wang ({tw['method']}), {duration_s:g} s, 7 el",
            tw["median_s"],
            "s",
            f"{tw['n_steps']} steps",
        ),
        Row(
            "RGD run",
            f"RGD ({rg['method']}), same run",
            rg["median_s"],
            "s",
            f"{rg['n_steps']} steps, {rg['n_rhs']} rhs",
        ),
        Row("RGD run", "cost RGD / Tucker–Wang", ratio, "x", "target <= 2"),
    ]
    return results, rows
