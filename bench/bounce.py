"""Benchmark 6: one 100-s bouncing run (unilateral contact), fast default vs scipy's paths.

40 kN of axial excitation at 1.7 rad/s, next to the first axial mode: the bit lifts off
and hits the rock again about once per excitation cycle. Every path locates each event
on its steps' dense output and restarts there. The fast default, BDF (the other
benchmarks' reference; under unilateral contact it estimates its Jacobian by finite
differences, since the analytic one changes with the contact phase) and DOP853 (the
accuracy gate's reference for non-stiff runs) at the same tolerances (rtol 1e-6, atol
1e-8), timed side by side in this process as CPU time, after one warm-up call each.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

from bench._common import Row
from pipeline.model.parameters import build_params
from pipeline.model.result import TOUCH_DOWN
from pipeline.model.simulate import simulate

NAME = "bounce"
BOUNCING = {
    "bit.contact": "unilateral",
    "excitation.amplitude_kn": 40.0,
    "excitation.frequency_rad_s": 1.7,
    "simulation.duration_s": 100.0,
}
REFERENCES = ("BDF", "DOP853")


def _cpu_median(params: Any, repeats: int) -> tuple[float, list[float]]:
    times = []
    for _ in range(repeats):
        started = time.process_time()
        simulate(params)
        times.append(time.process_time() - started)
    return statistics.median(times), times


def run(repeats: int = 7, reference_repeats: int = 3) -> tuple[dict[str, Any], list[Row]]:
    """Median CPU times [s] of the bouncing run on every path and the ratios to fast."""
    fast = build_params(BOUNCING)
    results: dict[str, Any] = {"params": BOUNCING, "rtol": fast.simulation.rtol}
    paths = [("fast", fast, repeats)] + [
        (name, fast.with_overrides({"simulation.method": name}), reference_repeats)
        for name in REFERENCES
    ]
    for label, params, count in paths:
        warm = simulate(params)  # warm-up: JIT cache load / imports
        median, times = _cpu_median(params, count)
        results[label] = {
            "method": warm.method,
            "median_cpu_s": median,
            "times_cpu_s": times,
            "n_steps": warm.n_steps,
            "impacts": int((warm.contact_events[:, 1] == TOUCH_DOWN).sum()),
            "events": int(warm.contact_events.shape[0]),
        }
    f = results["fast"]
    rows = [
        Row(
            "6 bouncing run",
            f"fast ({f['method']}), 100 s, 40 kN at 1.7 rad/s",
            f["median_cpu_s"],
            "s",
            f"{f['n_steps']} steps, {f['impacts']} impacts, {f['events']} events",
        )
    ]
    for name in REFERENCES:
        r = results[name]
        ratio = r["median_cpu_s"] / f["median_cpu_s"]
        results[f"speedup_{name}"] = ratio
        rows.append(
            Row(
                "6 bouncing run",
                f"{name}, same rtol/atol",
                r["median_cpu_s"],
                "s",
                f"{r['n_steps']} steps, {r['impacts']} impacts",
            )
        )
        rows.append(Row("6 bouncing run", f"speed-up {name} / fast", ratio, "x", "target >= 50"))
    return results, rows
