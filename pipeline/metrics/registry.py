"""The metrics registry and the one call that reduces a simulation result to a row."""

from __future__ import annotations

import math
from collections.abc import Callable

from pipeline.metrics import definitions as _d
from pipeline.metrics.window import Window
from pipeline.model.result import SimulationResult

#: A metric's value: a float (NaN when undefined) or, for ``regime``, a label or None.
MetricValue = float | str | None

#: Every metric, by name, in the column order of the results table. All take a
#: :class:`Window` and return a :data:`MetricValue`.
METRICS: dict[str, Callable[[Window], MetricValue]] = {
    "rop_mean_m_h": _d.rop_mean_m_h,
    "rop_std_m_h": _d.rop_std_m_h,
    "rop_var_m2_h2": _d.rop_var_m2_h2,
    "rop_cv": _d.rop_cv,
    "penetration_m": _d.penetration_m,
    "bit_rpm_mean": _d.bit_rpm_mean,
    "bit_rpm_max": _d.bit_rpm_max,
    "bit_rpm_min": _d.bit_rpm_min,
    "top_rpm_mean": _d.top_rpm_mean,
    "top_rpm_max": _d.top_rpm_max,
    "top_rpm_min": _d.top_rpm_min,
    "stick_slip_severity": _d.stick_slip_severity,
    "stick_time_fraction": _d.stick_time_fraction,
    "oscillation_period_s": _d.oscillation_period_s,
    "tob_max_knm": _d.tob_max_knm,
    "tob_mean_knm": _d.tob_mean_knm,
    "torque_top_max_knm": _d.torque_top_max_knm,
    "torque_top_mean_knm": _d.torque_top_mean_knm,
    "wob_mean_kn": _d.wob_mean_kn,
    "wob_min_kn": _d.wob_min_kn,
    "wob_max_kn": _d.wob_max_kn,
    "wob_std_kn": _d.wob_std_kn,
    "mse_mpa": _d.mse_mpa,
    "regime": _d.regime,
}

#: Metric names in table order.
METRIC_NAMES: tuple[str, ...] = tuple(METRICS)

#: Metrics whose value is a label (``str`` or ``None``) rather than a float.
TEXT_METRICS: tuple[str, ...] = ("regime",)


def failed_metrics() -> dict[str, MetricValue]:
    """The row of a run that has no usable history: NaN for numbers, ``None`` for labels."""
    return {name: None if name in TEXT_METRICS else math.nan for name in METRIC_NAMES}


def compute_metrics(result: SimulationResult) -> dict[str, MetricValue]:
    """Every metric of ``result`` over its analysis window, keyed and ordered as METRIC_NAMES.

    A failed run, or one without a sample in its window, gives
    :func:`failed_metrics`. Numbers are plain Python floats.
    """
    if not result.ok:
        return failed_metrics()
    window = Window.from_result(result)
    if window.n_samples == 0:
        return failed_metrics()
    row: dict[str, MetricValue] = {}
    for name, metric in METRICS.items():
        value = metric(window)
        row[name] = value if value is None or isinstance(value, str) else float(value)
    return row
