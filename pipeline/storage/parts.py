"""Run rows: small Parquet parts written as runs finish, read back deduplicated.

A part holds one row per finished run: ``run_id``, ``status`` (``ok`` | ``failed``),
``error`` (``""`` when ok), ``elapsed_s``, ``n_steps``, ``n_rhs``, then every parameter
the study sets under its dotted name, then every metric. Writing the part is what
marks its runs complete (see :func:`pipeline.storage.commit.write_runs`).
"""

from __future__ import annotations

import os
import secrets
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import pyarrow as pa

from pipeline.storage.arrays import column_array, integers_as_floats, table_of
from pipeline.storage.atomic import read_verified
from pipeline.storage.layout import part_files

if TYPE_CHECKING:  # pandas only for the readers that return a DataFrame (not the runner)
    import pandas as pd

#: The columns every part starts with, in this order.
RUN_COLUMNS = ("run_id", "status", "error", "elapsed_s", "n_steps", "n_rhs")


class CorruptPartWarning(UserWarning):
    """A stored part could not be read; its runs count as not done."""


def new_part_name() -> str:
    """A unique part file name that sorts in creation order (nanosecond clock first)."""
    return f"part-{time.time_ns():020d}-{os.getpid()}-{secrets.token_hex(4)}.parquet"


def rows_table(rows: Sequence[Mapping[str, object]]) -> pa.Table:
    """Rows (dicts) as a table; columns in order of first appearance, missing values null."""
    for row in rows:
        missing = [c for c in RUN_COLUMNS if c not in row]
        if missing:
            raise ValueError(f"run row lacks {', '.join(missing)}: {dict(row)!r}")
    names = dict.fromkeys(RUN_COLUMNS)
    for row in rows:
        names.update(dict.fromkeys(row))
    return table_of({name: column_array([row.get(name) for row in rows]) for name in names})


def _read_table(path: Path, columns: Sequence[str] | None) -> pa.Table | None:
    try:
        table = read_verified(path)  # whole, checksums checked: a damaged page anywhere counts
    except (OSError, pa.ArrowException, ValueError) as error:
        warnings.warn(
            f"ignoring unreadable part {path}: {error}; its runs count as not done",
            CorruptPartWarning,
            stacklevel=3,
        )
        return None
    if "run_id" not in table.column_names:
        warnings.warn(
            f"ignoring part {path}: it has no run_id column", CorruptPartWarning, stacklevel=3
        )
        return None
    return table.select(list(columns)) if columns else table


def scan_parts(
    directory: Path, columns: Sequence[str] | None = None
) -> list[tuple[Path, pa.Table]]:
    """Every readable part with its table, oldest first; unreadable ones warn and are skipped."""
    found = []
    for path in part_files(directory):
        table = _read_table(path, columns)
        if table is not None:
            found.append((path, table))
    return found


def concat_tables(tables: Iterable[pa.Table]) -> pa.Table:
    """Concatenate tables whose columns may differ (null-only columns take the others' type)."""
    return pa.concat_tables(list(tables), promote_options="permissive")


def compacted_parts(directory: Path, order: Sequence[str] | None = None) -> pa.Table:
    """All run rows from the readable parts, one per run id (the newest part wins).

    Rows come in ``order`` (run ids, e.g. the study's) first, then any other stored
    run ids sorted. Integer columns with nulls become float (NaN), as pandas stores them.
    """
    tables = [table for _, table in scan_parts(directory)]
    if not tables:
        # from buffers, not pa.table / pa.array: those import pandas (a second of a
        # study's Ctrl-C, when nothing was stored yet)
        empty = pa.Array.from_buffers(pa.null(), 0, [None])
        return table_of({c: empty for c in RUN_COLUMNS})
    table = concat_tables(tables).replace_schema_metadata(None)
    ids = table.column("run_id").to_pylist()
    newest = {run_id: i for i, run_id in enumerate(ids)}  # the last row of an id wins
    rank = {run_id: i for i, run_id in enumerate(order or ())}
    rows = sorted(newest.values(), key=lambda i: (rank.get(ids[i], len(rank)), ids[i]))
    table = _rows_of(table, rows)
    for i, column in enumerate(table.columns):
        if pa.types.is_integer(column.type) and column.null_count:
            table = table.set_column(i, table.field(i).name, integers_as_floats(column))
    return table


def _rows_of(table: pa.Table, rows: Sequence[int]) -> pa.Table:
    """``table.take(rows)``, as slices of its consecutive runs of rows (``take`` goes
    through ``pyarrow.compute``, which imports pandas into a study's parent)."""
    pieces, start = [], 0
    for k in range(1, len(rows) + 1):
        if k == len(rows) or rows[k] != rows[k - 1] + 1:
            pieces.append(table.slice(rows[start], k - start))
            start = k
    if not pieces:
        return table.slice(0, 0)
    return pa.concat_tables(pieces).combine_chunks()


def read_parts(directory: Path, order: Sequence[str] | None = None) -> pd.DataFrame:
    """All run rows from the readable parts, one per run id (the newest part wins).

    Rows come in ``order`` (run ids, e.g. the study's) first, then any other stored
    run ids sorted.
    """
    import pandas as pd

    table = compacted_parts(directory, order)
    if table.num_rows == 0:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in RUN_COLUMNS})
    return table.to_pandas()


def completed_run_ids(directory: Path) -> set[str]:
    """Run ids recorded in readable parts (ok or failed); unreadable parts are ignored."""
    done: set[str] = set()
    for _, table in scan_parts(directory, columns=["run_id"]):
        done.update(table.column("run_id").to_pylist())
    return done


def run_statuses(directory: Path) -> dict[str, str]:
    """``run_id -> status`` of every stored run (newest part wins); unreadable parts ignored."""
    statuses: dict[str, str] = {}
    for _, table in scan_parts(directory, columns=["run_id", "status"]):
        ids, status = table.column("run_id").to_pylist(), table.column("status").to_pylist()
        statuses.update(zip(ids, status, strict=True))
    return statuses
