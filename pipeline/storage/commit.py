"""Committing finished runs: histories first, then the part that marks them done."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from pipeline.storage.atomic import atomic_write_table
from pipeline.storage.layout import parts_dir, timeseries_dir
from pipeline.storage.parts import new_part_name, rows_table
from pipeline.storage.timeseries import timeseries_table


def write_runs(
    directory: Path,
    rows: Sequence[Mapping[str, object]],
    timeseries: Mapping[str, Mapping[str, np.ndarray]] | None = None,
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

    Returns
    -------
    Path
        The part file written.
    """
    if not rows:
        raise ValueError("write_runs needs at least one row")
    name = new_part_name()
    table = rows_table(rows)
    if timeseries:
        atomic_write_table(timeseries_dir(directory) / name, timeseries_table(timeseries))
    path = parts_dir(directory) / name
    atomic_write_table(path, table)
    return path
