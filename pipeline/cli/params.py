"""``pipeline params [--json] [PATTERN]``: every parameter with its default, unit and range."""

from __future__ import annotations

import argparse
import json
from typing import Any

#: Columns wider than this are not padded further (a long list of choices runs over).
MAX_WIDTH = 34


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "params",
        help="list every parameter: dotted name, default, unit, allowed values, meaning",
        description=(
            "List every model parameter by its dotted name (as used in study files, "
            "`--set` and the results' columns) with its default (the reference operating "
            "point), unit, allowed values or range, and meaning. The physics behind them: "
            "docs/model.md."
        ),
    )
    parser.add_argument("pattern", nargs="?", default="", help="only names containing this")
    parser.add_argument("--json", action="store_true", help="one JSON object per parameter")
    parser.add_argument(
        "--metrics", action="store_true",
        help="list the metrics and flags of every run instead, each with its definition "
        "(the reports' glossary)",
    )  # fmt: skip
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.metrics:
        return _metrics(args)
    from pipeline.api import parameter_rows

    rows = [r for r in parameter_rows() if args.pattern in r.name]
    if args.json:
        for r in rows:
            print(json.dumps(r.__dict__, ensure_ascii=False))
        return 0
    header = ("parameter", "default", "unit", "allowed", "meaning")
    table = [(r.name, f"{r.default:g}" if isinstance(r.default, float) else str(r.default),
              r.unit, r.allowed, r.meaning) for r in rows]  # fmt: skip
    widths = [min(MAX_WIDTH, max(len(h), *(len(t[i]) for t in table))) if table else len(h)
              for i, h in enumerate(header[:-1])]  # fmt: skip
    for line in (header, *table):
        cells = [cell.ljust(width) for cell, width in zip(line[:-1], widths, strict=True)]
        print("  ".join([*cells, line[-1]]).rstrip())
    return 0


def _metrics(args: argparse.Namespace) -> int:
    """Every metric whose name contains the pattern, with its definition."""
    from pipeline.api import metric_definitions

    rows = {k: v for k, v in metric_definitions().items() if args.pattern in k}
    if args.json:
        for name, text in rows.items():
            print(json.dumps({"name": name, "meaning": text}, ensure_ascii=False))
        return 0
    width = min(MAX_WIDTH, max((len(k) for k in rows), default=0))
    for name, text in rows.items():
        print(f"{name.ljust(width)}  {text}")
    return 0
