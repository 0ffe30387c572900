"""``pipeline list``: the studies and the state of their results."""

from __future__ import annotations

import argparse
import datetime as _dt
from dataclasses import dataclass
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "list",
        help="the studies and the state of their results",
        description=(
            "List the studies of studies/*.yaml (and any study with results but no file) "
            "with their state: not run, partial k of n, complete; failed runs; last run time."
        ),
    )
    parser.add_argument(
        "--results", type=Path, default=Path("results"), metavar="DIR",
        help="folder holding the studies' results (default: results)",
    )  # fmt: skip
    parser.add_argument(
        "--studies", type=Path, default=Path("studies"), metavar="DIR",
        help="folder of the study files (default: studies)",
    )  # fmt: skip
    parser.set_defaults(func=run)


@dataclass(frozen=True)
class StudyState:
    """One line of the listing."""

    name: str
    runs: str  #: number of runs, "?" if the file is invalid
    state: str
    failed: str
    last_run: str


def _last_run(directory: Path) -> str:
    from pipeline.errors import PipelineError
    from pipeline.storage import part_files, read_manifest

    try:
        return str(read_manifest(directory).get("finished_utc") or "-")
    except PipelineError:
        pass
    stamps = [p.stat().st_mtime for p in part_files(directory)]
    if not stamps:
        return "-"
    when = _dt.datetime.fromtimestamp(max(stamps), _dt.UTC).replace(microsecond=0)
    return when.isoformat().replace("+00:00", "Z")


def _state_of(name: str, run_ids: list[str] | None, directory: Path) -> StudyState:
    from pipeline.storage import run_statuses

    statuses = run_statuses(directory)
    ids = list(statuses) if run_ids is None else run_ids
    stored = [statuses[i] for i in ids if i in statuses]
    failed = sum(status != "ok" for status in stored)
    if run_ids is None:
        state = f"results only ({len(stored)} stored)"
    elif not stored:
        state = "not run"
    elif len(stored) < len(ids):
        state = f"partial {len(stored)} of {len(ids)}"
    else:
        state = "complete"
    runs = "?" if run_ids is None else str(len(ids))
    return StudyState(name, runs, state, str(failed) if stored else "-", _last_run(directory))


def collect(results: Path, studies: Path) -> list[StudyState]:
    """The state of every study file in ``studies`` and every other study in ``results``."""
    from pipeline.errors import PipelineError
    from pipeline.storage import study_dir
    from pipeline.study import load_study

    states: list[StudyState] = []
    seen: set[str] = set()
    for path in sorted(Path(studies).glob("*.yaml")):
        try:
            spec = load_study(path)
        except PipelineError as error:
            states.append(StudyState(path.stem, "?", f"invalid: {error}", "-", "-"))
            seen.add(path.stem)
            continue
        seen.add(spec.name)
        ids = [run.run_id for run in spec.runs]
        states.append(_state_of(spec.name, ids, study_dir(results, spec.name)))
    if Path(results).is_dir():
        for directory in sorted(p for p in Path(results).iterdir() if p.is_dir()):
            if directory.name not in seen and (directory / "parts").is_dir():
                states.append(_state_of(directory.name, None, directory))
    return states


def run(args: argparse.Namespace) -> int:
    states = collect(args.results, args.studies)
    if not states:
        print(f"no studies in {args.studies}/ and no results in {args.results}/")
        return 0
    header = StudyState("STUDY", "RUNS", "STATE", "FAILED", "LAST RUN")
    rows = [header, *states]
    width = [max(len(getattr(r, f)) for r in rows) for f in ("name", "runs", "state", "failed")]
    for r in rows:
        print(
            f"{r.name:<{width[0]}}  {r.runs:>{width[1]}}  {r.state:<{width[2]}}  "
            f"{r.failed:>{width[3]}}  {r.last_run}"
        )
    return 0
