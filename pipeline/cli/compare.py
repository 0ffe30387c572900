"""``pipeline compare A B``: difference maps and a table of two studies that share axes."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pipeline.cli._common import add_results_option


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="compare two studies that share axes -> results/compare/B-vs-A.html",
        description=(
            "Match the runs of two studies on the axes they share and write difference "
            "maps (B - A) and a table to results/compare/B-vs-A.html."
        ),
    )
    parser.add_argument("a", help="first study (name or results directory)")
    parser.add_argument("b", help="second study")
    parser.add_argument("--out", type=Path, default=None, help="output file (default above)")
    add_results_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.report import resolve_study_dir
    from pipeline.report.documents.compare import write_comparison

    a_dir = resolve_study_dir(str(args.a), Path(args.results))
    b_dir = resolve_study_dir(str(args.b), Path(args.results))
    out = args.out or Path(args.results) / "compare" / f"{b_dir.name}-vs-{a_dir.name}.html"
    out.parent.mkdir(parents=True, exist_ok=True)
    print(f"wrote {write_comparison(a_dir, b_dir, out)}")
    return 0
