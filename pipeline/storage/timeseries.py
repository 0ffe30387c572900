"""Decimated time histories: one Parquet dataset with a ``run_id`` column.

Decimation keeps every k-th stored sample, ``k = round(timeseries_dt_s / output_dt_s)``
(at least 1), so the kept values are exact samples of the simulation at multiples of
its output step, never averages: a peak that falls between kept samples is not seen
in the histories (the metrics are computed on the full-rate data before decimation).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.errors import ResultsCorruptedError
from pipeline.model.result import TIMESERIES_NAMES  # a name the model owns
from pipeline.storage.layout import timeseries_dir
from pipeline.storage.parts import scan_parts

#: Histories of a result that studies do not store: the angles grow without bound and
#: say nothing a map or a history plot shows that the speeds do not.
UNSTORED_NAMES = ("top_angle_rad", "bit_angle_rad")
#: Columns of the stored histories (besides ``run_id``), in the model's order.
TIMESERIES_COLUMNS = tuple(name for name in TIMESERIES_NAMES if name not in UNSTORED_NAMES)


def decimation_step(output_dt_s: float, timeseries_dt_s: float) -> int:
    """How many output samples one stored sample stands for (>= 1)."""
    return max(1, round(timeseries_dt_s / output_dt_s))


def decimate(
    timeseries: Mapping[str, np.ndarray], output_dt_s: float, timeseries_dt_s: float
) -> dict[str, np.ndarray]:
    """Keep every k-th sample of the :data:`TIMESERIES_COLUMNS` histories (see module doc).

    Parameters
    ----------
    timeseries
        Histories sampled every ``output_dt_s`` [s], all of one length; extra keys are dropped.
    output_dt_s, timeseries_dt_s
        The simulation's output step and the wanted stored step [s].

    Returns
    -------
    dict
        ``column -> float64 array`` for each of :data:`TIMESERIES_COLUMNS` present.
    """
    step = decimation_step(output_dt_s, timeseries_dt_s)
    return {
        name: np.ascontiguousarray(np.asarray(timeseries[name], dtype=np.float64)[::step])
        for name in TIMESERIES_COLUMNS
        if name in timeseries
    }


def timeseries_table(histories: Mapping[str, Mapping[str, np.ndarray]]) -> pa.Table:
    """``run_id -> {column: array}`` as one long table (``run_id`` then the columns).

    A column a run lacks is stored as NaN; every column of a run must have one length.
    """
    ids = list(histories)
    lengths = []
    columns: dict[str, list[np.ndarray]] = {name: [] for name in TIMESERIES_COLUMNS}
    for run_id, series in histories.items():
        length = len(next(iter(series.values()))) if series else 0
        lengths.append(length)
        for name in TIMESERIES_COLUMNS:
            values = np.asarray(series.get(name, np.full(length, np.nan)), dtype=np.float64)
            if len(values) != length:
                raise ValueError(f"run {run_id}: {name} has {len(values)} samples, not {length}")
            columns[name].append(values)
    owner = np.repeat(np.arange(len(ids)), lengths)
    data = {"run_id": pa.array(ids, type=pa.string()).take(pa.array(owner, type=pa.int64()))}
    for name, chunks in columns.items():
        data[name] = pa.array(np.concatenate(chunks) if chunks else [], type=pa.float64())
    return pa.table(data)


def read_timeseries(directory: Path, run_ids: Sequence[str] | None = None) -> pd.DataFrame:
    """The stored histories (``run_id``, ``t_s``, ...), optionally of some run ids only.

    A timeseries file counts only while its part exists, and only for the run ids
    that part lists (a writer killed in between leaves rows that are ignored here
    and removed by the next run); a run id stored twice is read from its newest
    part, as in the summary.

    Raises
    ------
    ResultsCorruptedError
        If a timeseries file cannot be read (an unreadable part only warns).
    """
    wanted = None if run_ids is None else set(run_ids)
    seen: set[str] = set()
    tables = []
    for part, listed_table in reversed(scan_parts(directory, columns=["run_id"])):  # newest first
        listed = set(listed_table.column("run_id").to_pylist())
        keep = (listed if wanted is None else listed & wanted) - seen
        seen |= listed
        path = timeseries_dir(directory) / part.name
        if not keep or not path.is_file():
            continue
        try:
            tables.append(pq.read_table(path, filters=[("run_id", "in", sorted(keep))]))
        except (OSError, pa.ArrowException, ValueError) as error:
            raise ResultsCorruptedError(f"cannot read timeseries file {path}: {error}") from error
    tables.reverse()
    if not tables:
        empty = {"run_id": pd.Series(dtype=str)}
        empty.update({c: pd.Series(dtype=float) for c in TIMESERIES_COLUMNS})
        return pd.DataFrame(empty)
    return pa.concat_tables(tables, promote_options="permissive").to_pandas()
