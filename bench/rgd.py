"""Benchmark: one 100-s RGD run at the reference mesh beside a Tucker–Wang run (target <= 2x).

Experiment 1's string (7 elements) at its default WOB, once under the Tucker–Wang law
and once under ``bit.law = rgd``, both on ``simulation.method = default`` (the compiled
path: DOPRI5 for Tucker–Wang here, RODAS4 for RGD), same tolerances, timed side by side
in this process after one warm-up call each (JIT cache load). The rows say each run's
lowest bit speed: at this point the Tucker–Wang run drills without sticking while the
RGD run is in stick-slip, which needs many more (and stiff) steps; the cost per
right-hand side is given beside the ratio.
"""

from __future__ import annotations

from typing import Any

from bench._common import Row, time_runs
from pipeline.model.parameters import build_params

NAME = "rgd"
EXPERIMENT_1 = {"string.n_elements": 7, "simulation.duration_s": 100.0}


def run(
    repeats: int = 3, rgd_repeats: int = 3, duration_s: float = 100.0
) -> tuple[dict[str, Any], list[Row]]:
    """Median wall times [s] of both laws and their ratio."""
    base = {**EXPERIMENT_1, "simulation.duration_s": duration_s}
    tucker_wang = build_params(base)
    rgd = build_params({**base, "bit.law": "rgd"})
    results: dict[str, Any] = {"params": base}
    results.update(time_runs([("tucker_wang", tucker_wang, repeats), ("rgd", rgd, rgd_repeats)]))
    tw, rg = results["tucker_wang"], results["rgd"]
    ratio = rg["median_s"] / tw["median_s"]
    results["ratio"] = ratio
    per_rhs = {label: r["median_s"] / r["n_rhs"] * 1e6 for label, r in (("tw", tw), ("rgd", rg))}
    results["per_rhs_us"] = per_rhs
    rows = [
        Row(
            "RGD run",
            f"Tucker–Wang ({tw['method']}), {duration_s:g} s, 7 el",
            tw["median_s"],
            "s",
            f"{tw['n_steps']} steps, bit ≥ {tw['bit_rpm_min']:.0f} RPM",
        ),
        Row(
            "RGD run",
            f"RGD ({rg['method']}), same run",
            rg["median_s"],
            "s",
            f"{rg['n_steps']} steps, {rg['n_rhs']} rhs, bit ≥ {rg['bit_rpm_min']:.0f} RPM",
        ),
        Row("RGD run", "cost RGD / Tucker–Wang", ratio, "x", "target <= 2"),
        Row(
            "RGD run",
            "time per right-hand side, RGD / Tucker–Wang",
            per_rhs["rgd"] / per_rhs["tw"],
            "x",
            f"{per_rhs['rgd']:.2f} us / {per_rhs['tw']:.2f} us (steps, solves, samples included)",
        ),
    ]
    return results, rows
