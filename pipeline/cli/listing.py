"""``pipeline list``: the studies and the state of their results."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pipeline.cli._common import add_results_option

HEADER = ("STUDY", "RUNS", "STATE", "FAILED", "LAST RUN")


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "list",
        help="the studies and the state of their results",
        description=(
            "List the studies of studies/*.yaml (and any study with results but no file) "
            "with their state: not run, partial k of n, complete; failed runs; last run time."
        ),
    )
    add_results_option(parser)
    parser.add_argument(
        "--studies", type=Path, default=Path("studies"), metavar="DIR",
        help="folder of the study files (default: studies)",
    )  # fmt: skip
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.api import study_states

    states = study_states(args.results, args.studies)
    if not states:
        print(f"no studies in {args.studies}/ and no results in {args.results}/")
        return 0
    rows = [HEADER] + [
        (
            s.name,
            "?" if s.runs is None else str(s.runs),
            s.state,
            str(s.failed) if s.stored else "-",
            (s.last_run_utc or "-") + (f" ({s.sessions} sessions)" if s.sessions > 1 else ""),
        )
        for s in states
    ]
    width = [max(len(row[i]) for row in rows) for i in range(4)]
    for name, runs, state, failed, last in rows:
        print(f"{name:<{width[0]}}  {runs:>{width[1]}}  {state:<{width[2]}}  "
              f"{failed:>{width[3]}}  {last}")  # fmt: skip
    return 0
