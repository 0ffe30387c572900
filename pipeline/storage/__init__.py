"""Results storage: ``results/<study>/`` parts, timeseries, summary and manifest.

Every public name (:data:`__all__`) is loaded from its module on first use (PEP 562): a
study's workers need only :func:`decimate`, and loading the Parquet modules would cost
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
        headline_path,
        part_files,
        read_headline,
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

#: The public names, each imported above for its type (tests/test_storage.py checks that
#: the two agree).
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
    "headline_path",
    "metrics_versions",
    "part_files",
    "query_results",
    "read_headline",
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

#: The modules whose names the block above imports (a name's type for mypy, its home at
#: run time: :func:`__getattr__` finds it in the first of these that defines it, the
#: light ones first, so a worker asking for ``decimate`` loads neither pandas nor pyarrow).
_MODULES = (
    "decimation", "layout", "atomic", "commit", "maintenance", "manifest", "parts", "query",
    "stale", "summary", "timeseries",
)  # fmt: skip


def __getattr__(name: str) -> Any:
    """Import the module that defines public ``name`` and keep the value here."""
    if name in __all__:
        for module in _MODULES:
            home = importlib.import_module(f"{__name__}.{module}")
            if name in vars(home):
                value = getattr(home, name)
                globals()[name] = value
                return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
