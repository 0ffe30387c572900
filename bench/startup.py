"""Benchmark 4: first-call overhead: JIT compilation (cold cache) and cache load (warm cache).

Each repeat is a fresh Python process with ``NUMBA_CACHE_DIR`` pointing at a temporary
directory: empty for the cold case (every kernel compiled), then the same directory again
for the warm case (the kernels loaded from it). The child times importing the model, the
first and a second 100-s run of experiment 1 on ``fast-rk``, then the same on
``fast-rosenbrock`` (whose compilation reuses the right-hand side compiled for the first);
a first call's overhead is the first call's time minus the second's.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

from bench._common import REPO_ROOT, Row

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


def _spawn(cache_dir: str) -> dict[str, float]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    done = subprocess.run(
        [sys.executable, "-m", "bench.startup", "--child"],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(f"startup child failed:\n{done.stderr}")
    data: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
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
    results["medians"] = {row.quantity: row.value for row in rows}
    return results, rows


if __name__ == "__main__" and sys.argv[1:] == ["--child"]:
    print(json.dumps(_child()))
