"""Benchmark 5: the optimizer against a dense grid on a two-variable drilling problem.

Variables: excitation frequency (0.05–2 rad/s) and amplitude (0–40 kN); 150-s runs of
7 elements, metrics over 50–150 s; feasible when the WOB stays above 10 kN (no bit
bounce) and the run is valid and not stalled. Two objectives on the same runs: maximize
mean ROP (the shipped study's) and minimize the ROP standard deviation (smoother
drilling). The reference is the best feasible point of a 40 × 40 grid (1 600 runs);
each optimization (Optuna TPE through ``run_study``, batches of 8 on 2 workers,
every evaluation a stored run) has a budget of 400 and is repeated for several seeds.
Reported: the evaluations each needed to come within 1 % of the grid's optimum, and the
final gap.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench._common import Row
from pipeline.execution.runner import run_study
from pipeline.storage import read_summary
from pipeline.study import parse_study

NAME = "optimize"
BASE = """\
base:
  simulation.duration_s: 150
  string.n_elements: 7
  metrics.window_start_s: 50
outputs:
  timeseries: false
"""
BOUNDS = {"excitation.frequency_rad_s": (0.05, 2.0), "excitation.amplitude_kn": (0.0, 40.0)}
PROBLEMS = {"max mean ROP": ("maximize", "rop_mean_m_h"),
            "min ROP std": ("minimize", "rop_std_m_h")}  # fmt: skip
CONSTRAINT = "wob_min_kn: {min: 10}"


def _grid_text(n: int) -> str:
    axes = "\n".join(f"  {k}: {{linspace: [{lo}, {hi}, {n}]}}" for k, (lo, hi) in BOUNDS.items())
    return f"name: grid\n{BASE}grid:\n{axes}\n"


def _optimize_text(direction: str, metric: str, budget: int, seed: int) -> str:
    variables = ", ".join(f"{k}: [{lo}, {hi}]" for k, (lo, hi) in BOUNDS.items())
    return (
        f"name: opt\n{BASE}optimize:\n  variables: {{{variables}}}\n"
        f"  objective: {{{direction}: {metric}}}\n  subject_to: {{{CONSTRAINT}}}\n"
        f"  budget: {budget}\n  batch: 8\n  seed: {seed}\n"
    )


def _within(value: float, optimum: float, direction: str, tolerance: float = 0.01) -> bool:
    if direction == "maximize":
        return value >= optimum - tolerance * abs(optimum)
    return value <= optimum + tolerance * abs(optimum)


def run(
    n_grid: int = 40, budget: int = 400, seeds: tuple[int, ...] = (1, 2, 3), jobs: int = 2
) -> tuple[dict[str, Any], list[Row]]:
    """Grid optimum, then evaluations-to-1 % and final gaps of each seeded optimization."""
    results: dict[str, Any] = {"n_grid": n_grid, "budget": budget, "seeds": list(seeds)}
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="bench-optimize-") as tmp:
        root = Path(tmp)
        started = time.perf_counter()
        grid_spec = parse_study(_grid_text(n_grid))
        grid_outcome = run_study(grid_spec, results_root=root / "grid", jobs=jobs,
                                 progress=False)  # fmt: skip
        results["grid_wall_s"] = time.perf_counter() - started
        grid = read_summary(grid_outcome.directory)
        for label, (direction, metric) in PROBLEMS.items():
            probe = parse_study(_optimize_text(direction, metric, budget, seeds[0])).optimize
            assert probe is not None
            feasible = grid[[probe.feasible(r) for r in grid.to_dict("records")]]
            values = feasible[metric].to_numpy(dtype=float)
            optimum = float(values.max() if direction == "maximize" else values.min())
            entry: dict[str, Any] = {"grid_optimum": optimum, "grid_feasible": len(feasible),
                                     "seeds": {}}  # fmt: skip
            for seed in seeds:
                spec = parse_study(_optimize_text(direction, metric, budget, seed))
                assert spec.optimize is not None
                started = time.perf_counter()
                outcome = run_study(spec, results_root=root / f"{metric}-{seed}",
                                    jobs=jobs, progress=False)  # fmt: skip
                wall = time.perf_counter() - started
                summary = read_summary(outcome.directory)
                trials = summary[summary["trial"].notna()].sort_values("trial")
                records = trials.to_dict("records")
                sign = 1.0 if direction == "maximize" else -1.0
                best, reached, best_so_far = -np.inf, None, []
                for k, row in enumerate(records, start=1):
                    if spec.optimize.feasible(row):
                        best = max(best, sign * float(row[metric]))
                    best_so_far.append(sign * best)
                    if reached is None and np.isfinite(best) and _within(sign * best, optimum,
                                                                         direction):  # fmt: skip
                        reached = k
                final = sign * best
                entry["seeds"][seed] = {
                    "evaluations_to_1pct": reached,
                    "final_best": final,
                    "final_gap_pct": 100 * sign * (optimum - final) / abs(optimum),
                    "wall_s": wall,
                    "best_so_far": best_so_far,
                }
            results[label] = entry
            per_seed = entry["seeds"].values()
            reached_all = [s["evaluations_to_1pct"] for s in per_seed]
            n_ok = sum(r is not None for r in reached_all)
            worst = max((r for r in reached_all if r is not None), default=float("nan"))
            rows += [
                Row("5 optimize", f"{label}: {n_grid}x{n_grid} grid optimum", optimum,
                    "m/h",
                    f"{len(feasible)} of {n_grid**2} grid points feasible (valid, not stalled, "
                    f"{CONSTRAINT})"),
                Row("5 optimize", f"{label}: evaluations to within 1 % (worst of {len(seeds)} "
                    "seeds)", float(worst), "evaluations",
                    f"target <= {n_grid**2 // 4}; {n_ok}/{len(seeds)} seeds reached it; each: "
                    + ", ".join(str(r) for r in reached_all)),
                Row("5 optimize", f"{label}: gap after {budget} evaluations (worst seed)",
                    max(s["final_gap_pct"] for s in per_seed), "% of optimum",
                    "negative: better than the grid's best"),
            ]  # fmt: skip
    rows.append(Row("5 optimize", f"{n_grid}x{n_grid} grid wall time", results["grid_wall_s"],
                    "s", f"{jobs} workers"))  # fmt: skip
    return results, rows
