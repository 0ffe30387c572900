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

#: What each metric means, in one line an engineer reads without the code: the one text
#: the reports' glossary, ``pipeline params --metrics`` and the docs show. Every name of
#: :data:`METRIC_NAMES` has one (``tests/test_metric_meanings.py``); thresholds that are
#: parameters are named by their dotted key (:data:`METRIC_THRESHOLDS` lists them).
METRIC_MEANINGS: dict[str, str] = {
    "rop_mean_m_h": "long-run mean rate of penetration, over the window's last whole "
    "oscillation (or excitation repeat) cycles",
    "rop_window_mean_m_h": "plain mean rate of penetration over the whole analysis window "
    "(depends on the window's phase)",
    "rop_std_m_h": "ROP spread: standard deviation of the rate of penetration over the "
    "analysis window",
    "rop_var_m2_h2": "variance of the rate of penetration over the analysis window",
    "rop_cv": "ROP spread relative to its mean: standard deviation / mean ROP",
    "penetration_m": "depth drilled over the analysis window",
    "bit_rpm_mean": "long-run mean bit speed, over the window's last whole cycles",
    "bit_rpm_window_mean": "plain mean bit speed over the whole analysis window",
    "bit_rpm_max": "highest bit speed in the analysis window",
    "bit_rpm_min": "lowest bit speed in the analysis window",
    "top_rpm_mean": "mean top-drive speed over the analysis window",
    "top_rpm_max": "highest top-drive speed in the analysis window",
    "top_rpm_min": "lowest top-drive speed in the analysis window",
    "stick_slip_severity": "bit-speed swing relative to its mean, (max − min) / (2 × mean): "
    "0 for a steady bit, about 1 when it just stops; at or above "
    "metrics.severity_threshold the run is 'oscillating'",
    "stick_time_fraction": "stick time: share of the window with the bit slower than "
    "metrics.stick_threshold_rpm; above 0 the run is in stick-slip",
    "oscillation_period_s": "period of the visible bit-speed oscillation (empty for a smooth run)",
    "excitation_locking": "whether the bit speed repeats every excitation period (1:1), every "
    "n of them (1:n) or not (unlocked); off without excitation",
    "locking_ratio": "excitation periods per repeat of the bit speed (n of 1:n)",
    "tob_max_knm": "largest torque on bit in the analysis window",
    "tob_mean_knm": "mean torque on bit over the analysis window",
    "torque_top_max_knm": "largest top-drive torque in the analysis window",
    "torque_top_mean_knm": "mean top-drive torque over the analysis window",
    "wob_mean_kn": "mean weight on bit over the analysis window",
    "wob_min_kn": "lowest weight on bit in the analysis window (0 or less: bit bounce)",
    "wob_max_kn": "highest weight on bit in the analysis window",
    "wob_std_kn": "standard deviation of the weight on bit over the analysis window",
    "mse_mpa": "mechanical specific energy: energy delivered to the rock per volume drilled",
    "rock_drives_bit": "the rock did work on the bit at some sample (the bit was driven "
    "backwards by the rock)",
    "bit_bounce": "the WOB reached 0 at some sample of the window (or, with unilateral "
    "contact, the bit left the rock); with a locked bit the run is outside the model",
    "wob_negative_fraction": "share of the window with the WOB below 0",
    "off_bottom_fraction": "share of the window with the bit off bottom (0 for a locked bit)",
    "bit_lift_max_mm": "largest height of the bit above the hole bottom",
    "impact_count": "touch-downs of the bit in the window",
    "impact_speed_max_m_s": "largest downward bit speed at a touch-down",
    "utr": "UTR: (target speed − lowest bit speed) / target speed; 0.95 or more reads as "
    "stick-slip, below 0.1 as stable (Aarsnes & van de Wouw)",
    "depth_of_cut_mm": "mean depth of cut per bit revolution over the window",
    "axial_stick_fraction": "share of the window with the bit's axial speed below "
    "bit.rgd_axial_speed_m_s",
    "friction_torque_knm": "static wall-friction torque of the string",
    "off_bottom_torque_max_knm": "off-bottom torque bound τ_max of the string",
    "off_bottom_torque_min_knm": "off-bottom torque bound τ_min of the string",
    "backward_rotation_fraction": "share of the window with the bit turning backwards "
    "(below −metrics.stick_threshold_rpm)",
    "bit_speed_ratio": "long-run mean bit speed / target speed",
    "stalled": "the mean bit speed is below metrics.stall_ratio of the target: the bit "
    "barely drills, its other numbers mean little",
    "analysis_start_s": "time at which the analysis window starts",
    "cycles_in_window": "window length / oscillation period (empty for a smooth run)",
    "settle_drift": "relative drift between the window's first and last cycles",
    "settled": "the window shows the run's long-run behaviour: at least metrics.min_cycles "
    "whole cycles and a drift of at most metrics.settle_tolerance",
    "valid": "the run's numbers can be believed: settled, and no bit bounce on a locked bit; "
    "runs not valid are shown but never recommended",
    "regime": "the first that applies of bit-bounce, stalled, stick-slip (the bit stops), "
    "oscillating (severity at or above metrics.severity_threshold) and smooth",
}

#: The parameters (dotted keys) whose values set a metric's thresholds.
METRIC_THRESHOLDS: dict[str, tuple[str, ...]] = {
    "stick_slip_severity": ("metrics.severity_threshold",),
    "stick_time_fraction": ("metrics.stick_threshold_rpm",),
    "backward_rotation_fraction": ("metrics.stick_threshold_rpm",),
    "axial_stick_fraction": ("bit.rgd_axial_speed_m_s",),
    "stalled": ("metrics.stall_ratio",),
    "settled": ("metrics.min_cycles", "metrics.settle_tolerance"),
    "regime": ("metrics.severity_threshold", "metrics.stall_ratio"),
}
