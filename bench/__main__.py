"""``python -m bench`` (``make bench``): run the benchmarks, print one table, save JSON.

Each benchmark writes ``bench/results/<name>.json`` (its raw times and the machine it ran
on); the table of all of them goes to stdout and ``bench/results/table.md``. ``--only``
picks benchmarks, ``--quick`` runs a small, fast version of each (a smoke check of the
benchmark code, not figures to quote).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from typing import Any

from bench import (
    bounce,
    deviated,
    field_string,
    optimize,
    overhead,
    peer,
    report,
    rgd,
    scaling,
    single_run,
    startup,
    throughput,
)
from bench._common import RESULTS_DIR, Row, machine, save, table

Benchmark = Callable[[bool], tuple[dict[str, Any], list[Row]]]

BENCHMARKS: dict[str, Benchmark] = {
    peer.NAME: lambda quick: peer.run(*((1, (7, 28)) if quick else ())),
    single_run.NAME: lambda quick: single_run.run(*((3, 3) if quick else ())),
    scaling.NAME: lambda quick: scaling.run(
        **(
            {
                "repeats": 3,
                "elements": (7, 14, 28),
                "stiff": {**scaling.STIFF, "string.n_elements": 30, "simulation.duration_s": 10.0},
            }
            if quick
            else {}
        )
    ),
    throughput.NAME: lambda quick: throughput.run(
        **({"repeats": 1, "n_frequencies": 10, "n_amplitudes": 5} if quick else {})
    ),
    startup.NAME: lambda quick: startup.run(**({"repeats": 1} if quick else {})),
    optimize.NAME: lambda quick: optimize.run(
        **({"n_grid": 8, "budget": 40, "seeds": (1,)} if quick else {})
    ),
    bounce.NAME: lambda quick: bounce.run(*((2, 1) if quick else ())),
    overhead.NAME: lambda quick: overhead.run(*((1, 8) if quick else ())),
    report.NAME: lambda quick: report.run(*((1, True) if quick else ())),
    rgd.NAME: lambda quick: rgd.run(*((1, 1, 5.0) if quick else ())),
    field_string.NAME: lambda quick: field_string.run(*((1,) if quick else ())),
    deviated.NAME: lambda quick: deviated.run(*((1, 5.0) if quick else ())),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--only",
        nargs="+",
        choices=list(BENCHMARKS),
        default=list(BENCHMARKS),
        help="benchmarks to run (default all)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="small versions: checks the benchmark code, figures not to quote",
    )
    args = parser.parse_args(argv)
    rows: list[Row] = []
    results_by_name: dict[str, dict[str, Any]] = {}
    info = machine()
    for name in args.only:
        started = time.perf_counter()
        print(f"[bench] {name} …", file=sys.stderr, flush=True)
        results, new_rows = BENCHMARKS[name](args.quick)
        results_by_name[name] = results
        elapsed = time.perf_counter() - started
        save(
            name,
            {
                "benchmark": name,
                "quick": args.quick,
                "machine": info,
                "elapsed_s": elapsed,
                "rows": [r.as_dict() for r in new_rows],
                "results": results,
            },
        )
        print(f"[bench] {name} done in {elapsed:.0f} s", file=sys.stderr, flush=True)
        rows += new_rows
    text = table(rows)
    if peer.NAME in results_by_name:
        text = peer.race_table(results_by_name[peer.NAME]) + "\n\n" + text
    print(text)
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    (RESULTS_DIR / "table.md").write_text(text + "\n")
    print(
        f"\n(load average at start {info['load_average_1min']:.2f} on {info['cpu_count']} "
        f"cores; JSON in {RESULTS_DIR})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
