"""Benchmark: one 100-s run of the shipped 3 000 m vertical string at 10-m elements.

``strings/vertical_3000m.yaml`` (drill pipe, HWDP, collars: 300 elements, 602 states) at
the reference operating point, timed in CPU seconds (the target: at most 1 s) after a
warm-up call, and compared with a run at rtol 1e-10, atol 1e-12 (the same method): the
largest deviation of the bit speed and the top-drive torque over the run, and of the
window's mean bit speed.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench._common import Row
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate
from pipeline.study.strings import load_config

NAME = "field_string"
STRING_FILE = Path(__file__).resolve().parents[1] / "strings" / "vertical_3000m.yaml"
TIGHT = {"simulation.rtol": 1e-10, "simulation.atol": 1e-12}


def run(repeats: int = 5) -> tuple[dict[str, Any], list[Row]]:
    """Median CPU time [s] of the run, and its accuracy against the tight run."""
    overrides = {**load_config(STRING_FILE), "simulation.duration_s": 100.0}
    params = build_params(overrides)
    warm = simulate(params)  # warm-up: kernels' load, assembly cached afterwards
    cpu = []
    for _ in range(repeats):
        started = time.process_time()
        simulate(params)
        cpu.append(time.process_time() - started)
    tight = simulate(params.with_overrides({**TIGHT, "simulation.method": warm.method}))
    deviation = {}
    for name in ("bit_rpm", "torque_top_knm", "wob_kn"):
        a, b = warm.timeseries[name], tight.timeseries[name]
        deviation[name] = float(np.max(np.abs(a - b)))
    window = warm.timeseries["t_s"] >= 30.0
    mean_error = float(
        abs(
            np.mean(warm.timeseries["bit_rpm"][window])
            - np.mean(tight.timeseries["bit_rpm"][window])
        )
    )
    median = statistics.median(cpu)
    results = {
        "string_file": str(STRING_FILE.name),
        "n_elements": params.string.element_count,
        "method": warm.method,
        "cpu_s": cpu,
        "median_cpu_s": median,
        "n_steps": warm.n_steps,
        "n_rhs": warm.n_rhs,
        "tight_n_steps": tight.n_steps,
        "max_deviation": deviation,
        "bit_rpm_mean_error": mean_error,
    }
    rows = [
        Row(
            "field string",
            f"{warm.method}, 100 s, 3 000 m vertical, {params.string.element_count} el",
            median,
            "s CPU",
            f"target <= 1; {warm.n_steps} steps, {warm.n_rhs} rhs",
        ),
        Row(
            "field string",
            "largest bit-speed deviation from rtol 1e-10",
            deviation["bit_rpm"],
            "RPM",
            f"torque {deviation['torque_top_knm']:.2g} kN·m, WOB {deviation['wob_kn']:.2g} kN, "
            f"mean bit speed {mean_error:.2g} RPM",
        ),
    ]
    return results, rows
