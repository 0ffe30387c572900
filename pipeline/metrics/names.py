"""The names of the metrics and of their labels: constants any room may import.

The metric functions live in :mod:`pipeline.metrics.registry`; this module holds
only names, so that the study room (objectives) and the report room can refer
to a metric, a flag or a regime without importing anything that computes.
"""

from __future__ import annotations

#: Drilling regimes in the order of the report's palette: from calm to violent,
#: then the two states in which the other numbers mean little. A run gets the
#: first of ``bit-bounce``, ``stalled``, ``stick-slip``, ``oscillating``, ``smooth``
#: that applies (see :func:`pipeline.metrics.validity.regime`).
REGIMES = ("smooth", "oscillating", "stick-slip", "stalled", "bit-bounce")

#: The metrics' definitions, stored with every part of results: bumped when a metric's
#: definition changes, so that runs stored under another version are set aside and
#: computed again (:func:`pipeline.storage.set_aside_stale`). 2: long-run means of
#: excited runs over whole repeat periods or tapered (:mod:`pipeline.metrics.cycles`).
METRICS_VERSION = 2

#: Labels of ``excitation_locking``: ``"off"`` without excitation, ``"1:n"`` when
#: the bit speed repeats after ``n`` excitation periods (``"1:1"``: at the
#: excitation's own period; ``n >= 2``: a sub-harmonic), ``"unlocked"`` otherwise.
LOCKING_OFF = "off"
LOCKING_UNLOCKED = "unlocked"
MAX_SUBHARMONIC = 8

#: Every metric, in the column order of the results table.
METRIC_NAMES: tuple[str, ...] = (
    "rop_mean_m_h",
    "rop_window_mean_m_h",
    "rop_std_m_h",
    "rop_var_m2_h2",
    "rop_cv",
    "penetration_m",
    "bit_rpm_mean",
    "bit_rpm_window_mean",
    "bit_rpm_max",
    "bit_rpm_min",
    "top_rpm_mean",
    "top_rpm_max",
    "top_rpm_min",
    "stick_slip_severity",
    "stick_time_fraction",
    "oscillation_period_s",
    "excitation_locking",
    "locking_ratio",
    "tob_max_knm",
    "tob_mean_knm",
    "torque_top_max_knm",
    "torque_top_mean_knm",
    "wob_mean_kn",
    "wob_min_kn",
    "wob_max_kn",
    "wob_std_kn",
    "mse_mpa",
    "rock_drives_bit",
    "bit_bounce",
    "wob_negative_fraction",
    "off_bottom_fraction",
    "bit_lift_max_mm",
    "impact_count",
    "impact_speed_max_m_s",
    "utr",
    "depth_of_cut_mm",
    "axial_stick_fraction",
    "friction_torque_knm",
    "off_bottom_torque_max_knm",
    "off_bottom_torque_min_knm",
    "backward_rotation_fraction",
    "bit_speed_ratio",
    "stalled",
    "analysis_start_s",
    "cycles_in_window",
    "settle_drift",
    "settled",
    "valid",
    "regime",
)

#: Metrics whose value is a label (``str``, or ``None`` when undefined).
TEXT_METRICS: tuple[str, ...] = ("excitation_locking", "regime")

#: Metrics whose value is a flag (``bool``, or ``None`` for a failed run).
BOOL_METRICS: tuple[str, ...] = ("rock_drives_bit", "bit_bounce", "stalled", "settled", "valid")

#: Metrics whose value is a number (NaN when undefined).
NUMERIC_METRICS: tuple[str, ...] = tuple(
    name for name in METRIC_NAMES if name not in TEXT_METRICS and name not in BOOL_METRICS
)
