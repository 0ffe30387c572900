"""Benchmark 6: a race against an independent compiled implementation of the same model.

The peer (``floor/fast.py`` of the folder that ``PIPELINE_PEER_BENCH`` names, default
``../shared/bench`` beside the repository) integrates the same string with its own
numba DOPRI5 and RODAS4. Both run case 2 of the reference study (25 kN excitation at
0.286 rad/s, the project's sign of the excitation) for 100 s at rtol 1e-6, atol 1e-8,
sampling every 0.01 s, in this process, interleaved, timed in CPU seconds (the
machine is shared: wall time would count other people's work). The project runs
``fast`` (its own method choice) and each compiled method; the peer runs both of
its methods.

Accuracy: the largest deviation of the sampled bit speed from a tight reference (the
project's DOPRI5 at rtol 1e-10, atol 1e-12; RODAS4 at the same tolerances for the
stiff case), over the whole run, as a fraction of the target speed, for both codes.
"""

from __future__ import annotations

import importlib
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from bench._common import REPO_ROOT, Row
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate

NAME = "peer"
#: Environment variable naming the peer's folder (the one holding ``floor/fast.py``).
PEER_ENV = "PIPELINE_PEER_BENCH"
DEFAULT_PEER_DIR = REPO_ROOT.parent / "shared" / "bench"
ELEMENTS = (7, 28, 56, 100, 200, 400)
DURATION_S = 100.0
RTOL, ATOL = 1e-6, 1e-8
REFERENCE_RTOL, REFERENCE_ATOL = 1e-10, 1e-12
EXCITATION = {"excitation.amplitude_kn": 25.0, "excitation.frequency_rad_s": 0.286}
STIFF = {"string.n_elements": 100, "string.damping_model": "stiffness",
         "string.damping_ratio": 0.02}  # fmt: skip
PEER_METHODS = {"fast-rk": "dopri5", "fast-rosenbrock": "rodas4"}


def peer_dir() -> Path:
    """Where the peer lives: ``$PIPELINE_PEER_BENCH`` or ``../shared/bench``."""
    return Path(os.environ.get(PEER_ENV, str(DEFAULT_PEER_DIR)))


def load_peer() -> ModuleType | None:
    """The peer's ``fast`` module, or None when its folder is absent."""
    floor = peer_dir() / "floor"
    if not (floor / "fast.py").is_file():
        return None
    # As its README says: numba's cache of the peer knows it as the top-level ``fast``.
    sys.path.insert(0, str(floor))
    return importlib.import_module("fast")


def _cpu(function: Callable[[], object]) -> float:
    started = time.process_time()
    function()
    return time.process_time() - started


def _deviation(bit_rpm: np.ndarray, reference_rpm: np.ndarray, target_rpm: float) -> float:
    count = min(bit_rpm.size, reference_rpm.size)
    return float(np.max(np.abs(bit_rpm[:count] - reference_rpm[:count])) / target_rpm)


def race(peer: ModuleType, overrides: dict[str, Any], repeats: int) -> dict[str, Any]:
    """One case: CPU medians, steps and bit-speed deviations of both codes."""
    base = {**EXCITATION, **overrides, "simulation.duration_s": DURATION_S,
            "simulation.rtol": RTOL, "simulation.atol": ATOL}  # fmt: skip
    stiff = "string.damping_model" in overrides
    n = int(base["string.n_elements"])
    reference_method = "fast-rosenbrock" if stiff else "fast-rk"
    reference = simulate(build_params({**base, "simulation.method": reference_method,
                                       "simulation.rtol": REFERENCE_RTOL,
                                       "simulation.atol": REFERENCE_ATOL}))  # fmt: skip
    ref_rpm = reference.timeseries["bit_rpm"]
    target_rpm = reference.params.top_drive.target_rpm
    model_args = {"damping": "stiffness", "zeta": 0.02} if stiff else {}
    drill_params = peer.drill.case_params(2, ex_sign=-1, w_ex=EXCITATION[
        "excitation.frequency_rad_s"])  # fmt: skip
    peer_model = peer.FastModel(drill_params, N=n, **model_args)
    ours = {label: build_params({**base, "simulation.method": label})
            for label in ("fast", "fast-rk", "fast-rosenbrock")}  # fmt: skip
    runs: dict[str, Any] = {}
    calls: dict[str, Callable[[], Any]] = {}
    for label, params in ours.items():
        calls[f"project {label}"] = lambda p=params: simulate(p)
    for method in PEER_METHODS.values():
        calls[f"peer {method}"] = lambda m=method: peer_model.simulate(
            T=DURATION_S, dt=0.01, method=m, rtol=RTOL, atol=ATOL)  # fmt: skip
    outputs = {label: call() for label, call in calls.items()}  # warm-up, and the accuracy
    times: dict[str, list[float]] = {label: [] for label in calls}
    for _ in range(repeats):
        for label, call in calls.items():
            times[label].append(_cpu(call))
    for label, result in outputs.items():
        if label.startswith("project"):
            rpm = result.timeseries["bit_rpm"]
            steps, method = result.n_steps, result.method
        else:
            rpm = result["w_bit"] * 30.0 / np.pi
            steps, method = result["naccept"], result["method"]
        runs[label] = {"cpu_s": statistics.median(times[label]), "times_s": times[label],
                       "steps": int(steps), "method": method,
                       "deviation": _deviation(rpm, ref_rpm, target_rpm)}  # fmt: skip
    best_peer = min(runs[f"peer {m}"]["cpu_s"] for m in PEER_METHODS.values())
    runs["ratio_fast_vs_best_peer"] = runs["project fast"]["cpu_s"] / best_peer
    for ours_label, method in PEER_METHODS.items():
        runs[f"ratio_{ours_label}"] = runs[f"project {ours_label}"]["cpu_s"] / runs[
            f"peer {method}"]["cpu_s"]  # fmt: skip
    return runs


def run(repeats: int = 5, elements: tuple[int, ...] = ELEMENTS
        ) -> tuple[dict[str, Any], list[Row]]:  # fmt: skip
    """The race at every N and on the stiff case, or one row saying why it was skipped."""
    peer = load_peer()
    if peer is None:
        message = f"skipped: no peer at {peer_dir()} (set {PEER_ENV})"
        print(f"[bench] peer {message}", file=sys.stderr)
        return {"skipped": message}, [Row("6 peer race", "skipped", float("nan"), "", message)]
    cases = [(f"N={n}", {"string.n_elements": n}) for n in elements]
    cases.append((f"N={STIFF['string.n_elements']}, 2 % stiffness damping", STIFF))
    results: dict[str, Any] = {"peer_dir": str(peer_dir()), "cases": {}}
    rows = []
    for label, overrides in cases:
        count = repeats if overrides.get("string.n_elements", 7) <= 100 else max(2, repeats // 2)
        r = race(peer, dict(overrides), count)
        results["cases"][label] = r
        fast, rk, ros = r["project fast"], r["project fast-rk"], r["project fast-rosenbrock"]
        dp, rd = r["peer dopri5"], r["peer rodas4"]
        rows.append(Row("6 peer race", f"{label}: project fast / best peer",
                        r["ratio_fast_vs_best_peer"], "",
                        f"fast ({fast['method']}) {fast['cpu_s'] * 1e3:.1f} ms, dev "
                        f"{fast['deviation']:.1e}; peer DOPRI5 {dp['cpu_s'] * 1e3:.1f} ms, dev "
                        f"{dp['deviation']:.1e}; peer RODAS4 {rd['cpu_s'] * 1e3:.1f} ms, dev "
                        f"{rd['deviation']:.1e}"))  # fmt: skip
        rows.append(Row("6 peer race", f"{label}: DOPRI5 project / peer", r["ratio_fast-rk"], "",
                        f"{rk['cpu_s'] * 1e3:.1f} vs {dp['cpu_s'] * 1e3:.1f} ms; steps "
                        f"{rk['steps']} vs {dp['steps']}; dev {rk['deviation']:.1e} vs "
                        f"{dp['deviation']:.1e}"))  # fmt: skip
        rows.append(Row("6 peer race", f"{label}: RODAS4 project / peer",
                        r["ratio_fast-rosenbrock"], "",
                        f"{ros['cpu_s'] * 1e3:.1f} vs {rd['cpu_s'] * 1e3:.1f} ms; steps "
                        f"{ros['steps']} vs {rd['steps']}; dev {ros['deviation']:.1e} vs "
                        f"{rd['deviation']:.1e}"))  # fmt: skip
    return results, rows


def race_table(results: dict[str, Any]) -> str:
    """The race as one Markdown table: CPU time, steps and bit-speed deviation per code."""
    if "cases" not in results:
        return f"(peer race {results.get('skipped', 'not run')})"
    head = ("| 100-s run, case 2, rtol 1e-6 | project fast | project DOPRI5 | project RODAS4 "
            "| peer DOPRI5 | peer RODAS4 | project fast / best peer | DOPRI5 ratio "
            "| RODAS4 ratio |")  # fmt: skip
    lines = [head, "|---" + "|---:" * 8 + "|"]
    for label, r in results["cases"].items():
        cells = []
        for code in ("project fast", "project fast-rk", "project fast-rosenbrock",
                     "peer dopri5", "peer rodas4"):  # fmt: skip
            c = r[code]
            cells.append(
                f"{c['cpu_s'] * 1e3:,.1f} ms, {c['steps']:,} steps, dev {c['deviation']:.1e}"
            )
        ratios = [r["ratio_fast_vs_best_peer"], r["ratio_fast-rk"], r["ratio_fast-rosenbrock"]]
        lines.append(f"| {label} | " + " | ".join(cells) + " | "
                     + " | ".join(f"**{x:.2f}**" for x in ratios) + " |")  # fmt: skip
    chosen = ", ".join(r["project fast"]["method"] for r in results["cases"].values())
    lines.append(f"\nfast chose: {chosen}. dev: largest |bit speed − reference| / target "
                 "speed. CPU time, medians of interleaved repeats.")  # fmt: skip
    return "\n".join(lines)
