"""``pipeline paper [--out DIR]``: the reference study's experiments, figures and metrics table."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "paper",
        help="run the reference study's three experiments -> figures and metrics table",
        description=(
            "Run studies/paper.yaml (experiments 1-3 of the reference study under both ROP laws) "
            "in this process and write the figures (PNG), metrics.md, metrics.json and "
            "validation.html to --out; an --out named paper (results/paper) also rebuilds the "
            "results folder's index.html, where it is a row. "
            "Exit status 0 when every run succeeded, 1 when one failed, 2 on a user error."
        ),
    )
    parser.add_argument(
        "--out", type=Path, default=Path("results/paper"), metavar="DIR",
        help="output folder (default: results/paper)",
    )  # fmt: skip
    parser.add_argument(
        "--studies", type=Path, default=Path("studies"), metavar="DIR",
        help="where paper.yaml is looked up (default: studies)",
    )  # fmt: skip
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.api import write_paper, write_study_index
    from pipeline.errors import PipelineError

    out: Path = args.out
    try:
        results, written = write_paper(out, studies_dir=args.studies)
    except OSError as error:
        raise PipelineError(f"--out {out}: cannot write: {error.strerror or error}") from None
    failed = [run for run in results.runs if not run.result.ok]
    for run in results.runs:
        state = "ok" if run.result.ok else f"FAILED: {run.result.message}"
        print(f"  {run.name:<32} {run.rop_law:<12} {state}")
    print(f"wrote {len(written)} files to {out}")
    if out.name == "paper":  # results/paper: the index of results/ lists what it wrote
        print(f"updated {write_study_index(out.parent, args.studies)}")
    return 1 if failed else 0
