"""``pipeline report NAME [--results DIR] [--out DIR]``: write report.html and report.pdf."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pipeline.cli._common import add_results_option


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "report",
        help="build results/NAME/report.html and report.pdf",
        description=(
            "Build the HTML and PDF report of a study's stored results, into the study's "
            "folder (results/NAME/), and rebuild results/index.html. With --out the report "
            "goes to another folder and the results are only read: a study in a folder you "
            "cannot write is reported that way."
        ),
    )
    parser.add_argument("name", help="study name (results/NAME/) or a results directory")
    add_results_option(parser)
    parser.add_argument(
        "--out", type=Path, default=None, metavar="DIR",
        help="write report.html and report.pdf into DIR (created if needed) instead of the "
        "study's folder; results/index.html is then left alone",
    )  # fmt: skip
    parser.set_defaults(func=run)


def _progress() -> Callable[[int, int, str], None]:
    """Figures drawn so far, on one line of stderr (a line each when it is not a terminal)."""
    interactive = sys.stderr.isatty()

    def show(done: int, total: int, title: str) -> None:
        line = f"[report] figure {done}/{total}: {title}"
        if interactive:
            end = "\n" if done == total else ""
            print(f"\r\033[K{line[:120]}", end=end, file=sys.stderr, flush=True)
        else:
            print(line, file=sys.stderr, flush=True)

    return show


def run(args: argparse.Namespace) -> int:
    name = str(args.name)
    if name.startswith("NAME="):  # `make report NAME=x` typed as an argument
        name = name.removeprefix("NAME=")
    from pipeline.api import build_report

    output = build_report(name, results_root=args.results, progress=_progress(), out_dir=args.out)
    index = "" if args.out is not None else f"; updated {args.results}/index.html"
    print(
        f"wrote {output.html} and {output.pdf} ({output.n_figures} figures, "
        f"{output.n_pdf_pages} PDF pages){index}"
    )
    if output.headline:
        print("In short:")
        for sentence in output.headline:
            print(f"  • {sentence}")
    return 0
