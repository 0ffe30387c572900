"""The names a study may use as outputs, objectives and constraints (the metrics room's)."""

from __future__ import annotations

from pipeline.metrics import BOOL_METRICS, NUMERIC_METRICS


def numeric_metrics() -> tuple[str, ...]:
    """Metrics with a number per run (not the labels such as ``regime``, nor the flags)."""
    return tuple(NUMERIC_METRICS)


def flag_metrics() -> tuple[str, ...]:
    """Metrics that are true or false per run (``valid``, ``settled``, ``stalled``, …)."""
    return tuple(BOOL_METRICS)
