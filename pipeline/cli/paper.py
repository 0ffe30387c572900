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
            "in this process and write the figures (PNG), metrics.md and metrics.json to --out. "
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
    from pipeline.errors import PipelineError
    from pipeline.execution.paper import (
        ROP_LAWS,
        histories,
        run_paper,
        write_tables,
    )
    from pipeline.report.run_plots import save_paper_figures

    results = run_paper(studies_dir=args.studies)
    out: Path = args.out
    base = results.run(1, ROP_LAWS[0]).result.params
    try:
        written = save_paper_figures(
            out,
            [(law, histories(results.by_law(law))) for law in ROP_LAWS],
            [(c.wob_kn, c.speed_rad_s, c.torque_knm) for c in results.curves],
            window_start_s=results.window_start_s,
            eps_rad_s=base.rock.eps_rad_s,
            operating_rpm=base.top_drive.target_rpm,
        )
        written += write_tables(results, out)
    except OSError as error:
        raise PipelineError(f"--out {out}: cannot write: {error.strerror or error}") from None
    failed = [run for run in results.runs if not run.result.ok]
    for run in results.runs:
        state = "ok" if run.result.ok else f"FAILED: {run.result.message}"
        print(f"  {run.name:<32} {run.rop_law:<12} {state}")
    print(f"wrote {len(written)} files to {out}")
    return 1 if failed else 0
