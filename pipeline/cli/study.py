"""``pipeline study NAME|PATH [...]``: run a study's missing runs and store them."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from pipeline.cli._common import add_results_option

#: Failure messages printed after a study; the rest are in the summary table.
FAILURES_SHOWN = 5


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "study",
        help="run a study (resumable) into results/NAME/",
        description=(
            "Run every run of a study not stored yet, in parallel, into results/NAME/. "
            "Interrupt it any time: the rerun resumes. Exit status 0 when no run failed, "
            "1 when some did, 2 on a user error."
        ),
    )
    parser.add_argument("study", metavar="NAME|PATH", help="studies/NAME.yaml or a study file")
    parser.add_argument("--jobs", type=int, default=2, metavar="N", help="workers (default: 2)")
    parser.add_argument(
        "--backend", choices=("loky", "dask"), default="loky",
        help="loky processes (default) or a dask cluster",
    )  # fmt: skip
    parser.add_argument(
        "--scheduler", metavar="ADDRESS",
        help="dask scheduler to use (default: start a local cluster of --jobs workers)",
    )  # fmt: skip
    parser.add_argument("--force", action="store_true", help="recompute runs already stored")
    parser.add_argument(
        "--retry-failed", action="store_true",
        help="recompute the stored failed runs (the ok ones stay)",
    )  # fmt: skip
    parser.add_argument(
        "--dry-run", action="store_true", help="print the runs and what is done; run nothing"
    )
    parser.add_argument("--fail-fast", action="store_true", help="stop at the first failed run")
    parser.add_argument(
        "--run-timeout", type=float, default=600.0, metavar="SECONDS",
        help="wall-clock limit of one run; longer runs fail (default: 600; 0: none)",
    )  # fmt: skip
    parser.add_argument(
        "--max-runs", type=int, default=None, metavar="N",
        help="refuse a study with more runs than this (default: 20000)",
    )  # fmt: skip
    parser.add_argument(
        "--max-run-memory", type=float, default=None, metavar="GIB",
        help="refuse runs whose outputs would need more memory than this (default: 2)",
    )  # fmt: skip
    add_results_option(parser)
    parser.add_argument(
        "--studies", type=Path, default=Path("studies"), metavar="DIR",
        help="where bare study names are looked up (default: studies)",
    )  # fmt: skip
    parser.add_argument(
        "--quiet", action="store_true",
        help="no progress output and no headline: the one-line summary only (scripts and "
        "benchmarks; the headline reads the results with pandas, some 0.5 s)",
    )  # fmt: skip
    parser.add_argument(
        "--no-headline", action="store_true",
        help="do not end with the study's headline sentences (`make study` leaves them to "
        "the report that follows)",
    )  # fmt: skip
    parser.set_defaults(func=run)


def _kept(spec: Any, results: Any) -> str:
    """How many of the study's runs are stored after an interruption (read back from disk)."""
    from pathlib import Path

    from pipeline.api import study_run_counts

    try:
        stored, failed, total = study_run_counts(spec, Path(results))
    except Exception:  # the message must come out whatever the state of the disk
        return "The finished runs are stored; rerun to resume."
    return (
        f"{stored} of {total} runs are stored ({failed} failed); rerun the same command to resume."
    )


def run(args: argparse.Namespace) -> int:
    from pipeline.errors import PipelineError
    from pipeline.execution.pool import end_workers_at_exit, start_workers, worth_starting
    from pipeline.execution.supervise import shielded, terminate_as_interrupt
    from pipeline.study import DEFAULT_MAX_RUNS, read_study_file
    from pipeline.study.budget import DEFAULT_RUN_MEMORY_GIB

    max_runs = DEFAULT_MAX_RUNS if args.max_runs is None else args.max_runs
    if max_runs < 1:
        raise PipelineError(f"--max-runs must be an integer >= 1, got {max_runs}")
    if args.run_timeout < 0:
        raise PipelineError(f"--run-timeout must be >= 0 seconds, got {args.run_timeout:g}")
    memory_gib = DEFAULT_RUN_MEMORY_GIB if args.max_run_memory is None else args.max_run_memory
    if not memory_gib > 0:
        raise PipelineError(f"--max-run-memory must be a number of GiB > 0, got {memory_gib:g}")
    # SIGTERM before the study's own handling starts (its workers starting, its file read)
    # is an interrupt too; one that comes while loky starts the workers waits for it.
    with terminate_as_interrupt():
        file = read_study_file(args.study, studies_dir=args.studies)  # the YAML, read once
        if (
            args.backend == "loky"
            and not args.dry_run
            and args.jobs >= 1
            and worth_starting(file, args.results, args.force, args.retry_failed)
        ):
            # The workers start while the runs are expanded (ended at once if it needs
            # none), and are killed at exit rather than waited for: this process ends with it.
            end_workers_at_exit()
            with shielded():
                start_workers(args.jobs)
        return _run(args, file, max_runs, memory_gib)


def _run(args: argparse.Namespace, file: Any, max_runs: int, memory_gib: float) -> int:
    from pipeline.execution.runner import run_study
    from pipeline.study import expand_study

    spec = expand_study(file, max_runs=max_runs, max_run_memory_gib=memory_gib)
    extra: dict[str, Any] = {"retry_failed": True} if args.retry_failed else {}
    try:
        outcome = run_study(
            spec,
            results_root=args.results,
            jobs=args.jobs,
            backend=args.backend,
            scheduler=args.scheduler,
            force=args.force,
            dry_run=args.dry_run,
            fail_fast=args.fail_fast,
            run_timeout_s=args.run_timeout or None,
            progress=not args.quiet,
            **extra,
        )
    except KeyboardInterrupt as interrupt:
        interrupt.kept = _kept(spec, args.results)  # type: ignore[attr-defined]  # main prints it
        raise
    for note in outcome.notes:
        print(f"Note: {note}", file=sys.stderr)
    if outcome.dry_run:
        return 0
    print(
        f"[{outcome.name}] {outcome.total} runs: {outcome.ok} ok, {outcome.failed} failed, "
        f"{outcome.pending} pending ({outcome.computed} computed, {outcome.skipped} already "
        f"stored) in {outcome.elapsed_s:.1f} s -> {outcome.directory}"
    )
    for line in outcome.lines:  # what the study's kind adds (an optimization: its best)
        print(line)
    if outcome.set_aside:
        print(
            f"  set aside {outcome.set_aside} stored runs that are no longer in the study (its "
            f"file, the model version, the metrics' definition or the stored histories "
            f"changed) to "
            f"{outcome.set_aside_dir}; delete that folder to prune them"
        )
    for run_id, error in outcome.failures[:FAILURES_SHOWN]:
        print(f"  failed {run_id}: {error.splitlines()[0] if error else ''}")
    if outcome.failed > len(outcome.failures[:FAILURES_SHOWN]):
        print(
            f"  see all failures: pipeline query {outcome.name} "
            "\"SELECT run_id, error FROM runs WHERE status = 'failed'\""
        )
    if not (args.no_headline or args.quiet) and outcome.ok:
        print_headline(outcome.directory)
    return outcome.exit_status


def print_headline(directory: Any) -> None:
    """The study's headline sentences (what its report opens with), one a line."""
    from pipeline.api import study_headline
    from pipeline.errors import PipelineError

    try:
        sentences = study_headline(Path(directory))
    except PipelineError as error:  # results a report cannot read: the study still ran
        print(f"  (no headline: {error})")
        return
    except Exception as error:  # the study ran and is stored: its summary never fails it
        print(f"  (no headline: {type(error).__name__}: {error})")
        return
    print("In short:")
    for sentence in sentences:
        print(f"  • {sentence}")
