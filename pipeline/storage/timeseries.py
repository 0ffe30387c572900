"""Decimated time histories: one Parquet dataset with a ``run_id`` column.

Decimation (:mod:`pipeline.storage.decimation`) keeps every k-th stored sample,
``k = round(timeseries_dt_s / output_dt_s)`` (at least 1), so the kept values are
exact samples of the simulation at multiples of its output step, never averages: a
peak that falls between kept samples is not seen in the histories (the metrics are
computed on the full-rate data before decimation).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.errors import ResultsCorruptedError
from pipeline.storage.arrays import float_array, repeated_strings, table_of
from pipeline.storage.decimation import TIMESERIES_COLUMNS
from pipeline.storage.layout import timeseries_dir
from pipeline.storage.parts import scan_parts

if TYPE_CHECKING:  # pandas only for the reader (the runner writes without it)
    import pandas as pd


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
            given = series.get(name)
            values = np.full(length, np.nan) if given is None else np.asarray(given, np.float64)
            if len(values) != length:
                raise ValueError(f"run {run_id}: {name} has {len(values)} samples, not {length}")
            columns[name].append(values)
    data = {"run_id": repeated_strings(ids, lengths)}
    for name, chunks in columns.items():
        data[name] = float_array(np.concatenate(chunks) if chunks else np.empty(0))
    return table_of(data)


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
        import pandas as pd

        empty = {"run_id": pd.Series(dtype=str)}
        empty.update({c: pd.Series(dtype=float) for c in TIMESERIES_COLUMNS})
        return pd.DataFrame(empty)
    return pa.concat_tables(tables, promote_options="permissive").to_pandas()
