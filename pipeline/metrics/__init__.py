"""Metrics: a simulation result's time histories reduced to numbers over an analysis window."""

from pipeline.metrics.names import (
    BOOL_METRICS,
    METRIC_MEANINGS,
    METRIC_NAMES,
    METRIC_THRESHOLDS,
    METRICS_VERSION,
    NUMERIC_METRICS,
    REGIMES,
    TEXT_METRICS,
)
from pipeline.metrics.oscillation import dominant_period_s, visible_period_s
from pipeline.metrics.registry import METRICS, MetricValue, compute_metrics, failed_metrics
from pipeline.metrics.window import Window

__all__ = [
    "BOOL_METRICS",
    "METRICS",
    "METRIC_MEANINGS",
    "METRIC_NAMES",
    "METRIC_THRESHOLDS",
    "METRICS_VERSION",
    "NUMERIC_METRICS",
    "REGIMES",
    "TEXT_METRICS",
    "MetricValue",
    "Window",
    "compute_metrics",
    "dominant_period_s",
    "failed_metrics",
    "visible_period_s",
]
