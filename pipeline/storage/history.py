"""One run's full time history as a single Parquet file (``pipeline simulate --out``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa

from pipeline.storage.atomic import atomic_write_table


def write_history(
    path: Path | str, timeseries: Mapping[str, np.ndarray], columns: Sequence[str]
) -> Path:
    """Write ``columns`` of ``timeseries`` (1-D arrays, one length) as float64 Parquet, atomically.

    Raises
    ------
    KeyError
        If a column is missing from ``timeseries``.
    OSError
        If ``path`` cannot be written (the old file, if any, is left as it was).
    """
    table = pa.table(
        {name: pa.array(np.asarray(timeseries[name], dtype=np.float64)) for name in columns}
    )
    atomic_write_table(path, table)
    return Path(path)
