"""The names a study may use as outputs, objectives and constraints (the metrics room's)."""

from __future__ import annotations

from pipeline.metrics import METRIC_NAMES, TEXT_METRICS


def numeric_metrics() -> tuple[str, ...]:
    """Metrics with a number per run (every metric but the labels, such as ``regime``)."""
    return tuple(name for name in METRIC_NAMES if name not in TEXT_METRICS)


def flag_metrics() -> tuple[str, ...]:
    """Metrics that are true or false per run (none yet)."""
    return ()
