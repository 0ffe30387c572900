"""``summary.parquet``: every part compacted into one row per run id, with provenance."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.errors import ResultsCorruptedError
from pipeline.storage.atomic import atomic_write_table
from pipeline.storage.layout import ResultsNotFoundError, part_files, summary_path
from pipeline.storage.parts import compacted_parts

if TYPE_CHECKING:  # the readers return DataFrames; writing the summary needs no pandas
    import pandas as pd

#: Key of the provenance JSON in the summary's Parquet key-value metadata.
PROVENANCE_KEY = b"pipeline.provenance"


def write_summary_table(
    directory: Path, provenance: Mapping[str, Any], order: Sequence[str] | None = None
) -> pa.Table:
    """Compact the parts into ``summary.parquet`` (atomically) and return its table.

    Rows are deduplicated and ordered as by :func:`~pipeline.storage.parts.read_parts`;
    ``provenance`` is stored as JSON under :data:`PROVENANCE_KEY` in the file's
    key-value metadata.
    """
    table = compacted_parts(directory, order)
    metadata = {PROVENANCE_KEY: json.dumps(provenance, default=str).encode("utf-8")}
    table = table.replace_schema_metadata(metadata)
    atomic_write_table(summary_path(directory), table)
    return table


def write_summary(
    directory: Path, provenance: Mapping[str, Any], order: Sequence[str] | None = None
) -> pd.DataFrame:
    """:func:`write_summary_table`, its rows returned as a DataFrame."""
    return write_summary_table(directory, provenance, order).to_pandas()


def _summary_file(directory: Path) -> Path:
    path = summary_path(directory)
    if not path.is_file():
        raise ResultsNotFoundError(
            f"no summary at {path}; run the study first (`pipeline study NAME`)"
        )
    return path


def read_summary(directory: Path) -> pd.DataFrame:
    """The study's run table (``summary.parquet``), one row per run id.

    Raises
    ------
    ResultsNotFoundError
        If there is no summary yet.
    ResultsCorruptedError
        If the summary cannot be read.
    """
    path = _summary_file(directory)
    try:
        return pq.read_table(path).to_pandas()
    except (OSError, pa.ArrowException, ValueError) as error:
        raise ResultsCorruptedError(f"cannot read {path}: {error}") from error


def read_summary_rows(directory: Path) -> list[dict[str, Any]]:
    """:func:`read_summary` as plain rows (dicts, a null as None), read without pandas.

    For a process that needs a few columns of a few hundred rows and no DataFrame (half a
    second of import), as the report's physics process does.
    """
    path = _summary_file(directory)
    try:
        with pq.ParquetFile(path) as parquet:  # not read_table: pyarrow.dataset loads pandas
            return parquet.read().to_pylist()
    except (OSError, pa.ArrowException, ValueError) as error:
        raise ResultsCorruptedError(f"cannot read {path}: {error}") from error


def summary_is_current(directory: Path) -> bool:
    """``summary.parquet`` exists and no part is newer: it holds every stored run.

    A study running, or interrupted since the summary was written, has parts the
    summary lacks; then the parts themselves are the answer.
    """
    path = summary_path(directory)
    if not path.is_file():
        return False
    newest_part = max((p.stat().st_mtime_ns for p in part_files(directory)), default=0)
    return path.stat().st_mtime_ns >= newest_part


def summary_statuses(directory: Path) -> dict[str, str] | None:
    """``run_id -> status`` from ``summary.parquet`` when it is current
    (:func:`summary_is_current`), else None (then
    :func:`~pipeline.storage.parts.run_statuses` answers, from every part). Two columns
    of one file, for the index of every study, which each report rebuilds. An
    unreadable summary gives None too.
    """
    if not summary_is_current(directory):
        return None
    try:
        with pq.ParquetFile(summary_path(directory)) as parquet:
            table = parquet.read(columns=["run_id", "status"])
    except (OSError, pa.ArrowException, ValueError, KeyError):
        return None
    ids, status = table.column("run_id").to_pylist(), table.column("status").to_pylist()
    return dict(zip(ids, status, strict=True))


def read_provenance(directory: Path) -> dict[str, Any]:
    """The provenance stored in ``summary.parquet``'s metadata ({} if it has none)."""
    path = _summary_file(directory)
    try:
        metadata = pq.read_schema(path).metadata or {}
        raw = metadata.get(PROVENANCE_KEY)
        return {} if raw is None else dict(json.loads(raw))
    except (OSError, pa.ArrowException, ValueError) as error:
        raise ResultsCorruptedError(f"cannot read the provenance of {path}: {error}") from error
