"""Committing finished runs: histories first, then the part that marks them done.

The part vouches for its histories: its Parquet key-value metadata
(:data:`PART_META_KEY`) records the SHA-256 of the timeseries file written just
before it, the run ids that file holds and the step they were decimated to, so a
damaged, deleted or foreign timeseries file is found at the next run
(:func:`pipeline.storage.maintenance.repair`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from pipeline.storage.atomic import atomic_write_table
from pipeline.storage.layout import parts_dir, timeseries_dir
from pipeline.storage.parts import new_part_name, rows_table
from pipeline.storage.timeseries import timeseries_table

#: Key of the part's JSON record of its histories in the Parquet key-value metadata.
PART_META_KEY = b"pipeline.part"


def part_meta(table: pa.Table) -> dict[str, Any] | None:
    """The record a part keeps of its histories, or None for a part written without one."""
    raw = (table.schema.metadata or {}).get(PART_META_KEY)
    if raw is None:
        return None
    try:
        meta = json.loads(raw)
    except ValueError:
        return None
    return meta if isinstance(meta, dict) else None


def with_part_meta(table: pa.Table, meta: Mapping[str, Any] | None) -> pa.Table:
    """``table`` carrying ``meta`` as its part record (or none)."""
    metadata = dict(table.schema.metadata or {})
    metadata.pop(PART_META_KEY, None)
    if meta is not None:
        metadata[PART_META_KEY] = json.dumps(dict(meta)).encode("utf-8")
    return table.replace_schema_metadata(metadata)


def write_runs(
    directory: Path,
    rows: Sequence[Mapping[str, object]],
    timeseries: Mapping[str, Mapping[str, np.ndarray]] | None = None,
    *,
    timeseries_dt_s: float | None = None,
    metrics_version: int | None = None,
) -> Path:
    """Commit finished runs: their histories first, then the part that lists them.

    Parameters
    ----------
    directory
        The study's results directory.
    rows
        One mapping per run with at least the :data:`RUN_COLUMNS` keys.
    timeseries
        ``run_id -> {column: array}`` of the (decimated) histories to store, or None.
    timeseries_dt_s
        The step the histories were decimated to [s], recorded in the part; 0 when the
        study keeps none, None when not known.
    metrics_version
        The version of the metrics' definitions the rows were computed with, recorded in
        the part (None: not known, as for a part written before versions were kept).

    Returns
    -------
    Path
        The part file written.
    """
    if not rows:
        raise ValueError("write_runs needs at least one row")
    name = new_part_name()
    meta: dict[str, Any] = {"timeseries_dt_s": timeseries_dt_s, "timeseries_sha256": None}
    meta["timeseries_runs"] = sorted(timeseries) if timeseries else []
    if metrics_version is not None:
        meta["metrics_version"] = metrics_version
    if timeseries:
        path = timeseries_dir(directory) / name
        meta["timeseries_sha256"] = atomic_write_table(path, timeseries_table(timeseries))
    path = parts_dir(directory) / name
    atomic_write_table(path, with_part_meta(rows_table(rows), meta))
    return path
