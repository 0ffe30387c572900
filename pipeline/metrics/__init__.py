"""Metrics: a simulation result's time histories reduced to numbers over an analysis window."""

from pipeline.metrics.definitions import REGIMES
from pipeline.metrics.oscillation import dominant_period_s
from pipeline.metrics.registry import (
    METRIC_NAMES,
    METRICS,
    TEXT_METRICS,
    MetricValue,
    compute_metrics,
    failed_metrics,
)
from pipeline.metrics.window import Window

__all__ = [
    "METRICS",
    "METRIC_NAMES",
    "REGIMES",
    "TEXT_METRICS",
    "MetricValue",
    "Window",
    "compute_metrics",
    "dominant_period_s",
    "failed_metrics",
]
