"""The names a study may use as outputs, objectives and constraints (the metrics room's)."""

from __future__ import annotations

from pipeline.metrics import NUMERIC_METRICS


def numeric_metrics() -> tuple[str, ...]:
    """Metrics with a number per run (not the labels such as ``regime``, nor the flags)."""
    return tuple(NUMERIC_METRICS)
