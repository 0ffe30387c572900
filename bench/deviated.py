"""Benchmark: a 100-s run of the shipped deviated string, with wall friction.

``strings/deviated_3000m.yaml``: the shipped string (drill pipe, HWDP, collars at 10-m
elements: 300 elements) in a well that kicks off at 500 m, builds at 3°/30 m to 60° and
holds, with soft-string wall friction (μ_s 0.30, μ_k 0.25), 10 ppg mud, the bit on bottom
at the reference point: CPU time of ``simulate`` on the default path (the target: at
most 2 s), and its accuracy against the compiled Rosenbrock method at rtol 1e-10 (a tight
reference on the same right-hand side: the reference path's Python right-hand side
would take hours at this size). The same run without friction is timed beside it.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from bench._common import Row
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate
from pipeline.study.strings import load_config

NAME = "deviated"
STRING_FILE = Path(__file__).resolve().parents[1] / "strings" / "deviated_3000m.yaml"
TIGHT = {"simulation.method": "fast-rosenbrock", "simulation.rtol": 1e-10, "simulation.atol": 1e-12}
WITHOUT_FRICTION = {"well.friction_static": 0.0, "well.friction_kinetic": 0.0}


def _cpu(params: Any) -> tuple[float, Any]:
    start = time.process_time()
    result = simulate(params)
    return time.process_time() - start, result


def run(repeats: int = 3, duration_s: float = 100.0) -> tuple[dict[str, Any], list[Row]]:
    """Median CPU time [s] of the deviated run and its largest bit-speed error [RPM]."""
    overrides = load_config(STRING_FILE)
    params = build_params({**overrides, "simulation.duration_s": duration_s})
    simulate(params.with_overrides({"simulation.duration_s": 1.0}))  # warm-up
    times, plain, result = [], [], None
    for _ in range(repeats):
        seconds, result = _cpu(params)
        times.append(seconds)
        plain.append(_cpu(params.with_overrides(WITHOUT_FRICTION))[0])
    assert result is not None
    _, tight = _cpu(params.with_overrides(TIGHT))
    error = float(np.max(np.abs(result.timeseries["bit_rpm"] - tight.timeseries["bit_rpm"])))
    torque = float(
        np.max(np.abs(result.timeseries["torque_top_knm"] - tight.timeseries["torque_top_knm"]))
    )
    median = float(np.median(times))
    results = {
        "string_file": STRING_FILE.name,
        "median_cpu_s": median,
        "median_cpu_without_friction_s": float(np.median(plain)),
        "times_s": times,
        "method": result.method,
        "n_steps": result.n_steps,
        "bit_rpm_max_error": error,
        "torque_top_max_error_knm": torque,
        "reference_steps": tight.n_steps,
    }
    rows = [
        Row(
            "deviated well",
            f"fast ({result.method}), 100 s, shipped string, friction",
            median,
            "s CPU",
            f"target <= 2; {result.n_steps} steps; without friction "
            f"{float(np.median(plain)):.2f} s",
        ),
        Row(
            "deviated well",
            "max |bit speed − tight reference|",
            error,
            "RPM",
            f"torque {torque:.2g} kN·m; reference rtol 1e-10",
        ),
    ]
    return results, rows
