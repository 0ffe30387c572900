"""Results storage: ``results/<study>/`` parts, timeseries, summary and manifest."""

from pipeline.storage.atomic import atomic_write_bytes, atomic_write_table, atomic_write_text
from pipeline.storage.commit import write_runs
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
from pipeline.storage.manifest import read_manifest, write_manifest, write_study_file
from pipeline.storage.parts import (
    RUN_COLUMNS,
    CorruptPartWarning,
    completed_run_ids,
    read_parts,
    run_statuses,
)
from pipeline.storage.query import connect, find_results, query_results
from pipeline.storage.stale import SetAside, set_aside_stale
from pipeline.storage.summary import PROVENANCE_KEY, read_provenance, read_summary, write_summary
from pipeline.storage.timeseries import (
    TIMESERIES_COLUMNS,
    decimate,
    decimation_step,
    read_timeseries,
)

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
    "part_files",
    "query_results",
    "read_manifest",
    "read_parts",
    "read_provenance",
    "read_summary",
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
    "write_manifest",
    "write_runs",
    "write_study_file",
    "write_summary",
]
