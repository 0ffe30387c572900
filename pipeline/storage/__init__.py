"""Results storage: ``results/<study>/`` parts, timeseries, summary and manifest.

Every name below is loaded from its module on first use (PEP 562): a study's
workers need only :func:`decimate`, and loading the Parquet modules would cost
each of them pandas and pyarrow at start-up (about 0.5 s of CPU).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pipeline.storage.atomic import atomic_write_bytes, atomic_write_table, atomic_write_text
    from pipeline.storage.commit import write_runs
    from pipeline.storage.decimation import TIMESERIES_COLUMNS, decimate, decimation_step
    from pipeline.storage.layout import (
        ResultsNotFoundError,
        part_files,
        report_paths,
        study_dir,
        study_file_path,
        summary_path,
        timeseries_files,
    )
    from pipeline.storage.maintenance import repair, retract, study_lock
    from pipeline.storage.manifest import (
        read_manifest,
        with_sessions,
        write_manifest,
        write_study_file,
    )
    from pipeline.storage.parts import (
        RUN_COLUMNS,
        CorruptPartWarning,
        completed_run_ids,
        read_parts,
        run_statuses,
    )
    from pipeline.storage.query import connect, find_results, query_results
    from pipeline.storage.stale import SetAside, metrics_versions, set_aside_stale
    from pipeline.storage.summary import (
        PROVENANCE_KEY,
        read_provenance,
        read_summary,
        read_summary_rows,
        summary_statuses,
        write_summary,
        write_summary_table,
    )
    from pipeline.storage.timeseries import read_timeseries

#: The module of ``pipeline.storage`` that defines each public name.
_HOME = {
    "PROVENANCE_KEY": "summary",
    "RUN_COLUMNS": "parts",
    "TIMESERIES_COLUMNS": "decimation",
    "CorruptPartWarning": "parts",
    "ResultsNotFoundError": "layout",
    "SetAside": "stale",
    "atomic_write_bytes": "atomic",
    "atomic_write_table": "atomic",
    "atomic_write_text": "atomic",
    "completed_run_ids": "parts",
    "connect": "query",
    "decimate": "decimation",
    "decimation_step": "decimation",
    "find_results": "query",
    "metrics_versions": "stale",
    "part_files": "layout",
    "query_results": "query",
    "read_manifest": "manifest",
    "read_parts": "parts",
    "read_provenance": "summary",
    "read_summary": "summary",
    "read_summary_rows": "summary",
    "summary_statuses": "summary",
    "read_timeseries": "timeseries",
    "repair": "maintenance",
    "report_paths": "layout",
    "retract": "maintenance",
    "run_statuses": "parts",
    "set_aside_stale": "stale",
    "study_dir": "layout",
    "study_file_path": "layout",
    "study_lock": "maintenance",
    "summary_path": "layout",
    "timeseries_files": "layout",
    "with_sessions": "manifest",
    "write_manifest": "manifest",
    "write_runs": "commit",
    "write_study_file": "manifest",
    "write_summary": "summary",
    "write_summary_table": "summary",
}

__all__ = [
    "PROVENANCE_KEY",
    "RUN_COLUMNS",
    "TIMESERIES_COLUMNS",
    "CorruptPartWarning",
    "ResultsNotFoundError",
    "SetAside",
    "atomic_write_bytes",
    "atomic_write_table",
    "atomic_write_text",
    "completed_run_ids",
    "connect",
    "decimate",
    "decimation_step",
    "find_results",
    "metrics_versions",
    "part_files",
    "query_results",
    "read_manifest",
    "read_parts",
    "read_provenance",
    "read_summary",
    "read_summary_rows",
    "summary_statuses",
    "read_timeseries",
    "repair",
    "report_paths",
    "retract",
    "run_statuses",
    "set_aside_stale",
    "study_dir",
    "study_file_path",
    "study_lock",
    "summary_path",
    "timeseries_files",
    "with_sessions",
    "write_manifest",
    "write_runs",
    "write_study_file",
    "write_summary",
    "write_summary_table",
]


def __getattr__(name: str) -> Any:
    """Import the module that defines ``name`` and keep the value here."""
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
