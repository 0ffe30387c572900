"""The metric functions: one analysis window in, one number (or the regime label) out.

Samples are uniform in time, so sample statistics are time statistics; spreads
are population statistics (``ddof=0``). Every function returns NaN (``None``
for the regime) rather than raising when its value is undefined: an empty
window, a zero mean, no penetration.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.metrics.oscillation import dominant_period_s
from pipeline.metrics.window import Window
from pipeline.model.parameters import RPM_TO_RAD_S

#: Drilling regimes, from calm to violent; ``regime`` returns one of them.
REGIMES = ("smooth", "oscillating", "stick-slip")

_SECONDS_PER_HOUR = 3600.0


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if x.size else math.nan


def _std(x: np.ndarray) -> float:
    return float(np.std(x)) if x.size else math.nan


def _var(x: np.ndarray) -> float:
    return float(np.var(x)) if x.size else math.nan


def _max(x: np.ndarray) -> float:
    return float(np.max(x)) if x.size else math.nan


def _min(x: np.ndarray) -> float:
    return float(np.min(x)) if x.size else math.nan


def rop_mean_m_h(w: Window) -> float:
    """Mean rate of penetration [m/h]."""
    return _mean(w.rop_m_h)


def rop_std_m_h(w: Window) -> float:
    """Standard deviation of the rate of penetration [m/h]."""
    return _std(w.rop_m_h)


def rop_var_m2_h2(w: Window) -> float:
    """Variance of the rate of penetration [(m/h)²]."""
    return _var(w.rop_m_h)


def rop_cv(w: Window) -> float:
    """Coefficient of variation of the rate of penetration, std / mean [-]; NaN if the mean is 0."""
    mean = rop_mean_m_h(w)
    if mean == 0 or not math.isfinite(mean):
        return math.nan
    return rop_std_m_h(w) / mean


def penetration_m(w: Window) -> float:
    """Depth drilled within the window, last minus first sample of the penetration [m]."""
    if w.n_samples == 0:
        return math.nan
    return float(w.penetration_m[-1] - w.penetration_m[0])


def bit_rpm_mean(w: Window) -> float:
    """Mean bit speed [RPM]."""
    return _mean(w.bit_rpm)


def bit_rpm_max(w: Window) -> float:
    """Largest bit speed [RPM]."""
    return _max(w.bit_rpm)


def bit_rpm_min(w: Window) -> float:
    """Smallest bit speed [RPM]."""
    return _min(w.bit_rpm)


def top_rpm_mean(w: Window) -> float:
    """Mean top-drive speed [RPM]."""
    return _mean(w.top_rpm)


def top_rpm_max(w: Window) -> float:
    """Largest top-drive speed [RPM]."""
    return _max(w.top_rpm)


def top_rpm_min(w: Window) -> float:
    """Smallest top-drive speed [RPM]."""
    return _min(w.top_rpm)


def stick_slip_severity(w: Window) -> float:
    """Bit-speed swing relative to its mean, (max − min) / (2 mean) [-]; NaN if the mean is ≤ 0."""
    mean = bit_rpm_mean(w)
    if not mean > 0:
        return math.nan
    return (bit_rpm_max(w) - bit_rpm_min(w)) / (2.0 * mean)


def stick_time_fraction(w: Window) -> float:
    """Share of the window's duration with the bit slower than ``metrics.stick_threshold_rpm`` [-].

    The bit speed is taken as linear between samples, so the time spent below
    the threshold in an interval that crosses it is interpolated rather than
    rounded to whole samples. NaN for a window shorter than two samples.
    """
    duration_s = w.duration_s
    if not duration_s > 0 or not np.all(np.isfinite(w.bit_rpm)):
        return math.nan
    x = w.bit_rpm - w.params.metrics.stick_threshold_rpm  # negative means stuck
    a, b = x[:-1], x[1:]
    share = ((a < 0) & (b < 0)).astype(float)  # share of each interval spent stuck
    crossing = (a < 0) != (b < 0)
    # x is 0 at a fraction a / (a - b) of a crossing interval (a != b there).
    zero_at = a[crossing] / (a[crossing] - b[crossing])
    share[crossing] = np.where(a[crossing] < 0, zero_at, 1.0 - zero_at)
    return float(np.sum(share * np.diff(w.t_s)) / duration_s)


def oscillation_period_s(w: Window) -> float:
    """Fundamental period of the bit speed [s]; NaN without oscillation.

    See :func:`pipeline.metrics.oscillation.dominant_period_s` for the method
    (YIN difference function) and when it gives NaN.
    """
    return dominant_period_s(w.bit_rpm, w.dt_s)


def tob_max_knm(w: Window) -> float:
    """Largest torque on bit [kN m]."""
    return _max(w.tob_knm)


def tob_mean_knm(w: Window) -> float:
    """Mean torque on bit [kN m]."""
    return _mean(w.tob_knm)


def torque_top_max_knm(w: Window) -> float:
    """Largest top-drive torque [kN m]."""
    return _max(w.torque_top_knm)


def torque_top_mean_knm(w: Window) -> float:
    """Mean top-drive torque [kN m]."""
    return _mean(w.torque_top_knm)


def wob_mean_kn(w: Window) -> float:
    """Mean weight on bit [kN]."""
    return _mean(w.wob_kn)


def wob_min_kn(w: Window) -> float:
    """Smallest weight on bit [kN]."""
    return _min(w.wob_kn)


def wob_max_kn(w: Window) -> float:
    """Largest weight on bit [kN]."""
    return _max(w.wob_kn)


def wob_std_kn(w: Window) -> float:
    """Standard deviation of the weight on bit [kN]."""
    return _std(w.wob_kn)


def mse_mpa(w: Window) -> float:
    """Mechanical specific energy: energy given to the rock per volume drilled [MPa].

    ``∫ (T_bit ω_bit + WOB · ROP) dt / (π/4 · d² · penetration)`` over the
    window, by the trapezoidal rule, with ``d = bit.diameter_m``; for constant
    inputs it is Teale's ``WOB/A + T ω / (A · ROP)``. NaN if the penetration is ≤ 0.
    """
    depth_m = penetration_m(w)
    if not depth_m > 0:
        return math.nan
    rotary_w = w.tob_knm * 1e3 * (w.bit_rpm * RPM_TO_RAD_S)
    axial_w = w.wob_kn * 1e3 * (w.rop_m_h / _SECONDS_PER_HOUR)
    energy_j = float(np.trapezoid(rotary_w + axial_w, w.t_s))
    area_m2 = 0.25 * math.pi * w.params.bit.diameter_m**2
    return energy_j / (area_m2 * depth_m) / 1e6


def regime(w: Window) -> str | None:
    """``"stick-slip"`` if the bit ever sticks, else ``"oscillating"`` or ``"smooth"``.

    Stick-slip when ``stick_time_fraction > 0``; otherwise oscillating when
    ``stick_slip_severity >= metrics.severity_threshold``, else smooth. ``None``
    when neither can be computed (empty window, or no sticking and mean ≤ 0).
    """
    stuck = stick_time_fraction(w)
    if math.isnan(stuck):
        return None
    if stuck > 0:
        return "stick-slip"
    severity = stick_slip_severity(w)
    if math.isnan(severity):
        return None
    return "oscillating" if severity >= w.params.metrics.severity_threshold else "smooth"
