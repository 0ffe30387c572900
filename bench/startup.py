"""Benchmark 4: first-call overhead: JIT compilation (cold cache) and cache load (warm cache).

Each repeat is a fresh Python process with ``NUMBA_CACHE_DIR`` pointing at a temporary
directory: empty for the cold case (every kernel compiled, then the ahead-of-time module
built, as a fresh node's first process does), then the same directory again for the warm
case (the module loaded from it), and once more with ``PIPELINE_KERNELS=jit`` (numba's
dispatchers loading their cache, the fallback where no module can be built). The child
times importing the model, the first and a second 100-s run of experiment 1 on
``fast-rk``, then the same on ``fast-rosenbrock``; a first call's overhead is the first
call's time minus the second's. Another child starts a study's two loky workers
(:mod:`pipeline.execution.pool`) and reports the CPU each spent until the model was
imported, then the extra CPU of each one's first run: with the module and without.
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
    import pipeline.model.fast  # noqa: F401  (the driver; numba only without the module)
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


def _kernels_env(jit: bool) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PIPELINE_KERNELS"}
    return {**env, "PIPELINE_KERNELS": "jit"} if jit else env


def _spawn_workers(jit: bool = False) -> dict[str, float]:
    args = ["-m", "bench.startup", "--workers"]
    data: dict[str, float] = last_json_line(run_python(args, _kernels_env(jit)))
    return data


def _spawn(cache_dir: str, jit: bool = False) -> dict[str, float]:
    env = {**_kernels_env(jit), "NUMBA_CACHE_DIR": cache_dir}
    data: dict[str, float] = last_json_line(run_python(["-m", "bench.startup", "--child"], env))
    return data


def run(repeats: int = 3) -> tuple[dict[str, Any], list[Row]]:
    """Median cold- and warm-cache first-call overheads [s] of both fast methods."""
    cold, warm, jit = [], [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="bench-numba-cache-") as cache_dir:
            cold.append(_spawn(cache_dir))
            warm.append(_spawn(cache_dir))
            jit.append(_spawn(cache_dir, jit=True))

    def med(data: list[dict[str, float]], key: str) -> float:
        return statistics.median(d[key] for d in data)

    results = {"cold": cold, "warm": warm, "warm_jit": jit}
    rows = []
    cases = (("cold cache", cold), ("warm cache, module", warm),
             ("warm cache, numba's dispatchers", jit))  # fmt: skip
    for label, data in cases:
        rows.append(Row("4 first call", f"{label}: import the model", med(data, "import_s"), "s"))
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
    workers, jit_workers = [], []
    for _ in range(repeats):  # interleaved: both see the same load
        workers.append(_spawn_workers())
        jit_workers.append(_spawn_workers(jit=True))
    results["workers"], results["workers_jit"] = workers, jit_workers
    for label, data in (("module", workers), ("numba's dispatchers", jit_workers)):
        rows += [
            Row("4 first call", f"a study's 2 loky workers, {label}: spawn to ready, wall",
                med(data, "workers_ready_s"), "s"),
            Row("4 first call", f"a loky worker's start-up CPU, {label} (interpreter, loky, "
                "imports)", med(data, "worker_startup_cpu_s"), "s"),
            Row("4 first call", f"a loky worker's first run, {label}: extra CPU (kernels' "
                "set-up)", med(data, "first_run_extra_cpu_s"), "s"),
        ]  # fmt: skip
    results["medians"] = {row.quantity: row.value for row in rows}
    return results, rows


if __name__ == "__main__" and sys.argv[1:] == ["--child"]:
    print(json.dumps(_child()))
if __name__ == "__main__" and sys.argv[1:] == ["--workers"]:
    print(json.dumps(_workers_child()))
