"""What has been run: the state of every study, and SQL over one study's results."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.errors import PipelineError
from pipeline.execution.provenance import utc_iso
from pipeline.storage import (
    find_results,
    part_files,
    query_results,
    read_manifest,
    run_statuses,
    study_dir,
)
from pipeline.study import load_study


@dataclass(frozen=True)
class StudyState:
    """A study and how far its results are."""

    name: str
    runs: int | None  #: runs in the study; None if its file is invalid or missing
    stored: int  #: runs of the study stored (ok or failed)
    failed: int
    state: (
        str  #: "not run", "partial k of n", "complete", "invalid: ...", "results only (k stored)"
    )
    last_run_utc: str | None  #: end of the last invocation (or newest part), ISO UTC


def _last_run(directory: Path) -> str | None:
    try:
        finished = read_manifest(directory).get("finished_utc")
        if finished:
            return str(finished)
    except PipelineError:
        pass
    stamps = [p.stat().st_mtime for p in part_files(directory)]
    return utc_iso(max(stamps)) if stamps else None


def _state(name: str, run_ids: list[str] | None, directory: Path) -> StudyState:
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
    runs = None if run_ids is None else len(ids)
    return StudyState(name, runs, len(stored), failed, state, _last_run(directory))


def study_states(results_root: Path, studies_dir: Path) -> list[StudyState]:
    """Every study of ``studies_dir/*.yaml``, then every other study with results."""
    states: list[StudyState] = []
    seen: set[str] = set()
    for path in sorted(Path(studies_dir).glob("*.yaml")):
        try:
            spec = load_study(path)
        except PipelineError as error:
            states.append(StudyState(path.stem, None, 0, 0, f"invalid: {error}", None))
            seen.add(path.stem)
            continue
        seen.add(spec.name)
        ids = [run.run_id for run in spec.runs]
        states.append(_state(spec.name, ids, study_dir(results_root, spec.name)))
    if Path(results_root).is_dir():
        for directory in sorted(p for p in Path(results_root).iterdir() if p.is_dir()):
            if directory.name not in seen and part_files(directory):
                states.append(_state(directory.name, None, directory))
    return states


def query_study(name: str, sql: str, *, results_root: Path = Path("results")) -> Any:
    """Run ``sql`` (DuckDB) over study ``name``'s views ``runs`` and ``timeseries``.

    ``name`` may also be a results directory. Returns a pandas DataFrame, or None
    for a statement without rows; raises PipelineError for missing results or bad SQL.
    """
    return query_results(find_results(name, results_root), sql)
