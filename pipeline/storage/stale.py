"""Runs that no longer belong to a study, kept aside rather than mixed in or deleted.

A study's results folder holds only the runs of the study as it is now. When the
study file changes (a base value, an axis, the model version: every run id changes)
or its histories would no longer match (``outputs.timeseries_dt_s`` changed, or
histories are now wanted where none were kept), or its metrics were computed under
another definition (the part's ``metrics_version``; a part without one counts as
version 1), the rows concerned move to
``stale/<UTC time>/parts/`` and their histories to ``stale/<UTC time>/timeseries/``,
in the same format as the live ones. Nothing reads ``stale/``; delete it to prune.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa

from pipeline.storage.atomic import atomic_write_table, read_verified
from pipeline.storage.commit import part_meta
from pipeline.storage.layout import STALE_DIR, part_files, timeseries_dir
from pipeline.storage.maintenance import (
    filter_runs,
    repair,
    rewrite_part,
    run_ids_of,
    verified_table,
)


@dataclass(frozen=True)
class SetAside:
    """How many stored runs were moved out of the study, and where to."""

    runs: int
    directory: Path | None  #: ``<study>/stale/<UTC time>/``, None when nothing moved


def _same_step(a: object, b: float) -> bool:
    return isinstance(a, int | float) and math.isclose(float(a), b, rel_tol=1e-9)


#: The metrics version of a part that records none (written before versions were kept).
UNRECORDED_METRICS_VERSION = 1


def _stale_ids(
    table: pa.Table, study_ids: set[str], timeseries_dt_s: float | None, metrics_version: int | None
) -> set[str]:
    ids = run_ids_of(table)
    stale = ids - study_ids
    meta = part_meta(table)
    if metrics_version is not None:
        recorded_version = (meta or {}).get("metrics_version", UNRECORDED_METRICS_VERSION)
        if recorded_version != metrics_version:
            return ids  # numbers of another definition: every run of the part again
    recorded = None if meta is None else meta.get("timeseries_dt_s")
    if timeseries_dt_s is None or recorded is None:  # none wanted, or the step is not known
        return stale
    same_step = _same_step(recorded, timeseries_dt_s)  # recorded 0: histories were not kept
    ids_column, status_column = table.column("run_id").to_pylist(), table.column("status")
    statuses = dict(zip(ids_column, status_column.to_pylist(), strict=True))
    for run_id in ids & study_ids:
        if statuses.get(run_id) == "ok" and not same_step:
            stale.add(run_id)
    return stale


def metrics_versions(directory: Path) -> set[int]:
    """The metrics versions the stored parts were computed with (a part recording none
    counts as :data:`UNRECORDED_METRICS_VERSION`); unreadable parts are skipped."""
    import pyarrow.parquet as pq

    found = set()
    for part in part_files(directory):
        try:
            schema = pq.read_schema(part)
        except (OSError, pa.ArrowException):
            continue
        meta = part_meta(schema.empty_table())  # the record is the schema's metadata
        found.add(int((meta or {}).get("metrics_version", UNRECORDED_METRICS_VERSION)))
    return found


def set_aside_stale(
    directory: Path,
    study_ids: set[str],
    timeseries_dt_s: float | None,
    metrics_version: int | None = None,
) -> SetAside:
    """Move out every stored run not in ``study_ids``, whose histories do not match, or
    (given ``metrics_version``) whose metrics were computed under another version.

    Parameters
    ----------
    directory
        The study's results directory (hold :func:`~pipeline.storage.study_lock`).
    study_ids
        The run ids of the study as it is now.
    timeseries_dt_s
        The step the study stores histories at [s], or None when it stores none (then
        the histories of a stored run do not matter).
    metrics_version
        The metrics version the study's numbers must have, or None to keep any.
    """
    target: Path | None = None
    moved = 0
    for part in part_files(directory):
        table = verified_table(part)
        if table is None:
            continue  # repair() quarantines it
        stale = _stale_ids(table, study_ids, timeseries_dt_s, metrics_version)
        if not stale:
            continue
        if target is None:
            stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
            target = directory / STALE_DIR / f"{stamp}-{time.time_ns() % 10**9:09d}"
        # A copy first, then the live part loses the rows: a kill in between leaves the
        # runs in both places (recomputed never), not in neither.
        atomic_write_table(target / "parts" / part.name, filter_runs(table, stale))
        histories = timeseries_dir(directory) / part.name
        if histories.is_file():
            try:
                rows = filter_runs(read_verified(histories), stale)
            except (OSError, pa.ArrowException, ValueError):
                rows = None  # repair() quarantines it with its part
            if rows is not None and rows.num_rows:
                atomic_write_table(target / "timeseries" / part.name, rows)
        rewrite_part(part, table, run_ids_of(table) - stale)
        moved += len(stale)
    if moved:
        repair(directory)  # trims the live histories to the runs their parts still list
    return SetAside(moved, target)
