"""The metrics registry and the one call that reduces a simulation result to a row."""

from __future__ import annotations

import math
from collections.abc import Callable

from pipeline.metrics import contact as _c
from pipeline.metrics import definitions as _d
from pipeline.metrics import validity as _v
from pipeline.metrics import wall as _w
from pipeline.metrics.names import BOOL_METRICS, METRIC_NAMES, TEXT_METRICS
from pipeline.metrics.window import Window
from pipeline.model.result import SimulationResult

#: A metric's value: a float (NaN when undefined), a flag, or a label (None when undefined).
MetricValue = float | bool | str | None

#: Every metric, by name, in the column order of the results table. All take a
#: :class:`Window` and return a :data:`MetricValue`.
METRICS: dict[str, Callable[[Window], MetricValue]] = {
    "rop_mean_m_h": _d.rop_mean_m_h,
    "rop_window_mean_m_h": _d.rop_window_mean_m_h,
    "rop_std_m_h": _d.rop_std_m_h,
    "rop_var_m2_h2": _d.rop_var_m2_h2,
    "rop_cv": _d.rop_cv,
    "penetration_m": _d.penetration_m,
    "bit_rpm_mean": _d.bit_rpm_mean,
    "bit_rpm_window_mean": _d.bit_rpm_window_mean,
    "bit_rpm_max": _d.bit_rpm_max,
    "bit_rpm_min": _d.bit_rpm_min,
    "top_rpm_mean": _d.top_rpm_mean,
    "top_rpm_max": _d.top_rpm_max,
    "top_rpm_min": _d.top_rpm_min,
    "stick_slip_severity": _d.stick_slip_severity,
    "stick_time_fraction": _d.stick_time_fraction,
    "oscillation_period_s": _d.oscillation_period_s,
    "excitation_locking": _d.excitation_locking,
    "locking_ratio": _d.locking_ratio,
    "tob_max_knm": _d.tob_max_knm,
    "tob_mean_knm": _d.tob_mean_knm,
    "torque_top_max_knm": _d.torque_top_max_knm,
    "torque_top_mean_knm": _d.torque_top_mean_knm,
    "wob_mean_kn": _d.wob_mean_kn,
    "wob_min_kn": _d.wob_min_kn,
    "wob_max_kn": _d.wob_max_kn,
    "wob_std_kn": _d.wob_std_kn,
    "mse_mpa": _d.mse_mpa,
    "rock_drives_bit": _d.rock_drives_bit,
    "bit_bounce": _v.bit_bounce,
    "wob_negative_fraction": _v.wob_negative_fraction,
    "off_bottom_fraction": _c.off_bottom_fraction,
    "bit_lift_max_mm": _c.bit_lift_max_mm,
    "impact_count": _c.impact_count,
    "impact_speed_max_m_s": _c.impact_speed_max_m_s,
    "friction_torque_knm": _w.friction_torque_knm,
    "off_bottom_torque_max_knm": _w.off_bottom_torque_max_knm,
    "off_bottom_torque_min_knm": _w.off_bottom_torque_min_knm,
    "backward_rotation_fraction": _v.backward_rotation_fraction,
    "bit_speed_ratio": _v.bit_speed_ratio,
    "stalled": _v.stalled,
    "analysis_start_s": _v.analysis_start_s,
    "cycles_in_window": _v.cycles_in_window,
    "settle_drift": _v.settle_drift,
    "settled": _v.settled,
    "valid": _v.valid,
    "regime": _v.regime,
}

if tuple(METRICS) != METRIC_NAMES:  # one list of names, kept by pipeline.metrics.names
    raise ImportError("pipeline.metrics: METRICS and names.METRIC_NAMES disagree")


def failed_metrics() -> dict[str, MetricValue]:
    """The row of a run without a usable history: NaN for numbers, None for flags and labels."""
    return {
        name: None if name in TEXT_METRICS or name in BOOL_METRICS else math.nan
        for name in METRIC_NAMES
    }


_FLAGS = frozenset(BOOL_METRICS)


def compute_metrics(result: SimulationResult) -> dict[str, MetricValue]:
    """Every metric of ``result`` over its analysis window, keyed and ordered as METRIC_NAMES.

    A failed run, or one without a sample in its window, gives
    :func:`failed_metrics`. Numbers are plain Python floats, flags plain ``bool``.
    """
    if not result.ok:
        return failed_metrics()
    window = Window.from_result(result)
    if window.n_samples == 0:
        return failed_metrics()
    row: dict[str, MetricValue] = {}
    for name, metric in METRICS.items():
        value = metric(window)
        if name in _FLAGS:
            row[name] = None if value is None else bool(value)
        else:
            row[name] = value if value is None or isinstance(value, str) else float(value)
    return row
