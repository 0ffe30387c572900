"""Benchmark 4: first-call overhead: JIT compilation (cold cache) and cache load (warm cache).

Each repeat is a fresh Python process with ``NUMBA_CACHE_DIR`` pointing at a temporary
directory: empty for the cold case (every kernel compiled), then the same directory again
for the warm case (the kernels loaded from it). The child times importing the model, the
first and a second 100-s run of experiment 1 on ``fast-rk``, then the same on
``fast-rosenbrock`` (whose compilation reuses the right-hand side compiled for the first);
a first call's overhead is the first call's time minus the second's. A third child
starts a study's two loky workers (:mod:`pipeline.execution.pool`) and reports the CPU
each spent until the model was imported, then the extra CPU of each one's first run.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import tempfile
import time
from typing import Any

from bench._common import Row, last_json_line, run_python

NAME = "startup"
METHODS = ("fast-rk", "fast-rosenbrock")


def _child() -> dict[str, float]:
    started = time.perf_counter()
    import pipeline.model.fast  # noqa: F401  (numba and the kernel modules)
    from pipeline.model.parameters import build_params
    from pipeline.model.simulate import simulate

    out = {"import_s": time.perf_counter() - started}
    for method in METHODS:
        params = build_params({"simulation.method": method})
        for call in ("first", "second"):
            t0 = time.perf_counter()
            simulate(params)
            out[f"{method}_{call}_s"] = time.perf_counter() - t0
        out[f"{method}_overhead_s"] = out[f"{method}_first_s"] - out[f"{method}_second_s"]
    return out


def _probe(hold_s: float = 0.3) -> tuple[int, float]:
    """In a worker: its pid and the CPU it has used so far [s] (held a moment, so that
    the next probe goes to the other worker)."""
    cpu_s = time.process_time()
    time.sleep(hold_s)
    return os.getpid(), cpu_s


def _first_runs() -> tuple[int, float, float]:
    """In a worker: pid, CPU of its first and of its second 100-s run [s]."""
    from pipeline.model.parameters import build_params
    from pipeline.model.simulate import simulate

    params = build_params({"simulation.duration_s": 100, "string.n_elements": 7})
    times = []
    for _ in range(2):
        started = time.process_time()
        simulate(params)
        times.append(time.process_time() - started)
    time.sleep(0.3)
    return os.getpid(), times[0], times[1]


def _workers_child() -> dict[str, float]:
    """A study's two loky workers: start-up to model imported, then the first run's extra."""
    started = time.perf_counter()
    from pipeline.execution.pool import prepare_worker
    from pipeline.execution.supervise import start_workers

    executor = start_workers(2, prepare_worker)
    probes = dict(f.result() for f in [executor.submit(_probe) for _ in range(2)])
    ready_s = time.perf_counter() - started
    runs = [f.result() for f in [executor.submit(_first_runs) for _ in range(2)]]
    executor.shutdown(wait=True, kill_workers=True)
    return {
        "workers_ready_s": ready_s,
        "worker_startup_cpu_s": statistics.mean(probes.values()),
        "workers_probed": float(len(probes)),
        "first_run_extra_cpu_s": statistics.mean(first - second for _, first, second in runs),
    }


def _spawn_workers() -> dict[str, float]:
    data: dict[str, float] = last_json_line(run_python(["-m", "bench.startup", "--workers"]))
    return data


def _spawn(cache_dir: str) -> dict[str, float]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    data: dict[str, float] = last_json_line(run_python(["-m", "bench.startup", "--child"], env))
    return data


def run(repeats: int = 3) -> tuple[dict[str, Any], list[Row]]:
    """Median cold- and warm-cache first-call overheads [s] of both fast methods."""
    cold, warm = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="bench-numba-cache-") as cache_dir:
            cold.append(_spawn(cache_dir))
            warm.append(_spawn(cache_dir))

    def med(data: list[dict[str, float]], key: str) -> float:
        return statistics.median(d[key] for d in data)

    results = {"cold": cold, "warm": warm}
    rows = []
    for label, data in (("cold cache", cold), ("warm cache", warm)):
        rows.append(
            Row("4 first call", f"{label}: import model + numba", med(data, "import_s"), "s")
        )
        for method in METHODS:
            rows.append(
                Row(
                    "4 first call",
                    f"{label}: {method} first-call overhead",
                    med(data, f"{method}_overhead_s"),
                    "s",
                )
            )
    for method in METHODS:
        rows.append(
            Row(
                "4 first call",
                f"for scale: a later 100-s run, {method}",
                med(warm, f"{method}_second_s") * 1e3,
                "ms",
            )
        )
    workers = [_spawn_workers() for _ in range(repeats)]
    results["workers"] = workers
    rows += [
        Row("4 first call", "a study's 2 loky workers: spawn to model imported, wall",
            med(workers, "workers_ready_s"), "s"),
        Row("4 first call", "a loky worker's start-up CPU (interpreter, loky, imports)",
            med(workers, "worker_startup_cpu_s"), "s"),
        Row("4 first call", "a loky worker's first run: extra CPU (numba set-up, kernels)",
            med(workers, "first_run_extra_cpu_s"), "s"),
    ]  # fmt: skip
    results["medians"] = {row.quantity: row.value for row in rows}
    return results, rows


if __name__ == "__main__" and sys.argv[1:] == ["--child"]:
    print(json.dumps(_child()))
if __name__ == "__main__" and sys.argv[1:] == ["--workers"]:
    print(json.dumps(_workers_child()))
