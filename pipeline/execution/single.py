"""Files of a single run outside any study (``pipeline simulate --out``)."""

from __future__ import annotations

from pathlib import Path

from pipeline.execution.point import PointResult
from pipeline.model.result import TIMESERIES_NAMES
from pipeline.storage.history import write_history


def save_history(path: Path | str, result: PointResult) -> Path:
    """Every sample of every :data:`~pipeline.model.result.TIMESERIES_NAMES` history as Parquet.

    Written atomically (temporary file, then rename); raises ``OSError`` when ``path``
    cannot be written.
    """
    return write_history(path, result.timeseries, TIMESERIES_NAMES)
