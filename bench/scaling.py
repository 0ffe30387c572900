"""Benchmark 2: element-count scaling, and the stiff case.

For N = 7 … 224 elements, runs of ``DURATION_S`` on both paths (fast default and BDF at the
default tolerances): BDF at 224 elements needs about a minute for 20 s of drilling, so both
paths run 20 s at every N. The fast path's cost per right-hand side is timed directly, by a
compiled loop of ``kernels.rhs`` calls. Steps grow with N on both paths (the undamped
string's highest modes get resolved), so run times grow faster than the per-rhs cost.
``fast`` switches to Rosenbrock on fine meshes, so both compiled methods are timed at
every N as well.

Stiff case: stiffness-proportional damping ζ = 0.02 on 100 elements, 100 s, fast (auto →
Rosenbrock), fast-rk and BDF.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np
from numba import njit

from bench._common import Row, fit_exponent, median_time
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.fast import kernels as kn
from pipeline.model.fast.layout import pack
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate

NAME = "scaling"
ELEMENTS = (7, 14, 28, 56, 112, 224)
DURATION_S = 20.0
STIFF = {
    "string.damping_model": "stiffness",
    "string.damping_ratio": 0.02,
    "string.n_elements": 100,
    "simulation.duration_s": 100.0,
}
#: A reference run longer than this [s] is repeated 3 times instead of 5.
SLOW_RUN_S = 3.0


@njit
def _rhs_loop(calls, y, out, par, coef, idx):  # type: ignore[no-untyped-def]
    total = 0.0
    for i in range(calls):
        y[0] += 1e-9  # a changing state, so nothing is hoisted out of the loop
        total += kn.rhs(1e-3 * i, y, out, par, coef, idx)
    return total


def rhs_time_s(n_elements: int, repeats: int = 5) -> float:
    """Median time of one compiled ``kernels.rhs`` call [s] at a drilling state."""
    ode = DrillStringODE(build_params({"string.n_elements": n_elements}))
    pk = pack(ode)
    y = ode.initial_state()
    out = np.empty_like(y)
    _rhs_loop(10, y, out, pk.par, pk.coef, pk.idx)
    calls = max(20_000, 2_000_000 // n_elements)
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        _rhs_loop(calls, y, out, pk.par, pk.coef, pk.idx)
        times.append((time.perf_counter() - started) / calls)
    return statistics.median(times)


def _timed(overrides: dict[str, object], repeats: int) -> dict[str, Any]:
    params = build_params(overrides)
    started = time.perf_counter()
    warm = simulate(params)  # warm-up, and a first estimate of the cost
    first_s = time.perf_counter() - started
    count = repeats if first_s < SLOW_RUN_S else max(3, repeats // 2)
    median, times = median_time(lambda: simulate(params), count)
    return {
        "method": warm.method,
        "median_s": median,
        "times_s": times,
        "n_steps": warm.n_steps,
        "n_rhs": warm.n_rhs,
        "n_jac": warm.n_jac,
    }


def run(
    repeats: int = 5, elements: tuple[int, ...] = ELEMENTS, stiff: dict[str, object] = STIFF
) -> tuple[dict[str, Any], list[Row]]:
    """Per-N times of both paths, per-rhs times, fitted exponents; the stiff case."""
    per_n: list[dict[str, Any]] = []
    for n in elements:
        base = {"string.n_elements": n, "simulation.duration_s": DURATION_S}
        entry: dict[str, Any] = {"n_elements": n, "fast": _timed(base, repeats)}
        # Both compiled methods at every N too: `fast` switches to Rosenbrock on fine meshes.
        for method in ("fast-rk", "fast-rosenbrock"):
            entry[method] = _timed({**base, "simulation.method": method}, repeats)
        entry["BDF"] = _timed({**base, "simulation.method": "BDF"}, repeats)
        entry["rhs_s"] = rhs_time_s(n)
        entry["steps_per_element"] = entry["fast"]["n_steps"] / n
        per_n.append(entry)
    ns = [float(r["n_elements"]) for r in per_n]

    def fit(path: str, key: str = "median_s") -> float:
        return fit_exponent(ns, [r[path][key] for r in per_n])

    fits = {
        "fast_time": fit("fast"),
        "fast_rk_time": fit("fast-rk"),
        "fast_rosenbrock_time": fit("fast-rosenbrock"),
        "bdf_time": fit("BDF"),
        "fast_rk_steps": fit("fast-rk", "n_steps"),
        "fast_rosenbrock_steps": fit("fast-rosenbrock", "n_steps"),
        "bdf_steps": fit("BDF", "n_steps"),
        "rhs_time": fit_exponent(ns, [r["rhs_s"] for r in per_n]),
    }
    tail = [r for r in per_n if r["n_elements"] >= 28]
    if len(tail) >= 2:
        fits["rhs_time_n_ge_28"] = fit_exponent(
            [float(r["n_elements"]) for r in tail], [r["rhs_s"] for r in tail]
        )
    stiff_runs = {
        "fast": _timed(dict(stiff), repeats),
        "fast-rk": _timed({**stiff, "simulation.method": "fast-rk"}, repeats),
        "BDF": _timed({**stiff, "simulation.method": "BDF"}, repeats),
    }
    results = {
        "duration_s": DURATION_S,
        "per_n": per_n,
        "exponents": fits,
        "stiff": {"params": stiff, "runs": stiff_runs},
    }
    rows = []
    for r in per_n:
        n, fast, bdf = r["n_elements"], r["fast"], r["BDF"]
        rk, ros = r["fast-rk"], r["fast-rosenbrock"]
        rows.append(
            Row(
                "2 scaling",
                f"N={n}, {DURATION_S:g} s: fast ({fast['method']})",
                fast["median_s"],
                "s",
                f"{fast['n_steps']} steps ({r['steps_per_element']:.0f}/element); "
                f"fast-rk {rk['median_s']:.3g} s, {rk['n_steps']} steps; "
                f"fast-rosenbrock {ros['median_s']:.3g} s, {ros['n_steps']} steps",
            )
        )
        rows.append(
            Row(
                "2 scaling",
                f"N={n}, {DURATION_S:g} s: BDF",
                bdf["median_s"],
                "s",
                f"{bdf['n_steps']} steps; speed-up {bdf['median_s'] / fast['median_s']:.0f}x",
            )
        )
        rows.append(Row("2 scaling", f"N={n}: fast time per rhs", r["rhs_s"] * 1e9, "ns"))
    rows += [
        Row("2 scaling", "exponent vs N: fast time (auto)", fits["fast_time"], ""),
        Row(
            "2 scaling",
            "exponent vs N: fast-rk time",
            fits["fast_rk_time"],
            "",
            f"fast-rosenbrock {fits['fast_rosenbrock_time']:.2f}",
        ),
        Row("2 scaling", "exponent vs N: BDF time", fits["bdf_time"], ""),
        Row(
            "2 scaling",
            "exponent vs N: fast-rk steps",
            fits["fast_rk_steps"],
            "",
            f"BDF {fits['bdf_steps']:.2f}; fast-rosenbrock {fits['fast_rosenbrock_steps']:.2f}",
        ),
        Row("2 scaling", "exponent vs N: fast time per rhs", fits["rhs_time"], "", "target <= 1.1"),
    ]
    if "rhs_time_n_ge_28" in fits:
        rows.append(
            Row(
                "2 scaling",
                "exponent vs N: time per rhs, N >= 28",
                fits["rhs_time_n_ge_28"],
                "",
                "target <= 1.1",
            )
        )
    n_stiff = stiff["string.n_elements"]
    for label, data in stiff_runs.items():
        rows.append(
            Row(
                "2 stiff",
                f"{n_stiff} el, {stiff['simulation.duration_s']:g} s: {label} ({data['method']})",
                data["median_s"],
                "s",
                f"{data['n_steps']} steps",
            )
        )
    return results, rows
