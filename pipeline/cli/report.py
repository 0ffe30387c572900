"""``pipeline report NAME [--results DIR]``: write results/NAME/report.html and report.pdf."""

from __future__ import annotations

import argparse
from typing import Any

from pipeline.api import build_report
from pipeline.cli._common import add_results_option


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "report",
        help="build results/NAME/report.html and report.pdf",
        description="Build the HTML and PDF report of a study's stored results.",
    )
    parser.add_argument("name", help="study name (results/NAME/) or a results directory")
    add_results_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    name = str(args.name)
    if name.startswith("NAME="):  # `make report NAME=x` typed as an argument
        name = name.removeprefix("NAME=")
    output = build_report(name, results_root=args.results)
    print(
        f"wrote {output.html} and {output.pdf} ({output.n_figures} figures, "
        f"{output.n_pdf_pages} PDF pages)"
    )
    return 0
