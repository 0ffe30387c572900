"""``pipeline query NAME "SQL" [--csv]``: DuckDB over a study's ``runs`` and ``timeseries``."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from pipeline.cli._common import add_results_option

#: Default time limit of a query [s] (``--timeout``).
DEFAULT_TIMEOUT_S = 60.0

#: Rows the table output shows at most (CSV output has no limit).
MAX_TABLE_ROWS = 1000


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "query",
        help="SQL (DuckDB) over a study's results",
        description=(
            "Run one SQL query with DuckDB over a study's results: the view `runs` "
            "(one row per run: run_id, status, error, elapsed_s, n_steps, n_rhs, the "
            'study\'s parameters under their dotted names - quote them: "rock.wob_kn" - '
            "and the metrics) and the view `timeseries` (run_id, t_s and the histories)."
        ),
    )
    parser.add_argument("name", help="study name (results/NAME/) or a results directory")
    parser.add_argument("sql", metavar="SQL", help='the query, e.g. "SELECT count(*) FROM runs"')
    parser.add_argument("--csv", action="store_true", help="print CSV instead of a table")
    parser.add_argument(
        "--unsafe-sql", action="store_true",
        help="lift the sandbox: let the SQL write files, read files outside the study, "
        "attach databases and install extensions (default: read the study's views only)",
    )  # fmt: skip
    parser.add_argument(
        "--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="SECONDS",
        help=f"stop a query running longer than this (default {DEFAULT_TIMEOUT_S:g} s; "
        "0 for no limit)",
    )  # fmt: skip
    add_results_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.api import query_study

    timeout = None if args.timeout == 0 else args.timeout
    frame = query_study(
        args.name, args.sql, results_root=args.results, sandbox=not args.unsafe_sql,
        timeout_s=timeout,
    )  # fmt: skip
    if frame is None:
        return 0
    if args.csv:
        frame.to_csv(sys.stdout, index=False)
        return 0
    shown = frame.head(MAX_TABLE_ROWS)
    print(shown.to_string(index=False) if len(frame.columns) else "(no columns)")
    rows = len(frame)
    if rows > len(shown):
        print(f"({len(shown)} of {rows} rows shown; use --csv or LIMIT)")
    else:
        print(f"({rows} row{'s' if rows != 1 else ''})")
    return 0
