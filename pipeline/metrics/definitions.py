"""The metric functions: one analysis window in, one number (or the regime label) out.

Samples are uniform in time, so sample statistics are time statistics; spreads
are population statistics (``ddof=0``). Every function returns NaN (``None``
for a label) rather than raising when its value is undefined: an empty
window, a zero mean, no penetration. The flags that say whether a run's numbers
can be believed are in :mod:`pipeline.metrics.validity`.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.metrics.cycles import cycle_mean, whole_cycles
from pipeline.metrics.cycles import locking_ratio as _locking_ratio
from pipeline.metrics.integrals import IntervalIntegrals, readonly_floats, reductions
from pipeline.metrics.names import LOCKING_OFF, LOCKING_UNLOCKED, MAX_SUBHARMONIC
from pipeline.metrics.oscillation import MIN_OVERLAP
from pipeline.metrics.window import Window, per_window
from pipeline.model.parameters import RPM_TO_RAD_S, SECONDS_PER_HOUR


# The windows' own compiled summaries (Window.summary), shared by every metric of a history.
def _mean(w: Window, name: str) -> float:
    return w.summary(name)[2]


def _max(w: Window, name: str) -> float:
    return w.summary(name)[1]


def _min(w: Window, name: str) -> float:
    return w.summary(name)[0]


def bit_rpm_range(w: Window) -> tuple[float, float]:
    """Smallest and largest bit speed [RPM] (NaN for an empty window; NaN if one is NaN)."""
    lowest, highest, _ = w.summary("bit_rpm")
    return lowest, highest


def wob_range(w: Window) -> tuple[float, float]:
    """Smallest and largest weight on bit [kN], as :func:`bit_rpm_range`."""
    lowest, highest, _ = w.summary("wob_kn")
    return lowest, highest


def time_fraction_below(
    w: Window, x: np.ndarray, level: float, x_range: tuple[float, float]
) -> float:
    """Share of the window's duration with ``x`` below ``level`` [-], linear between samples.

    ``x_range``: the smallest and largest value of ``x``; all are finite exactly when
    both are (NaN propagates to them), and ``x`` never goes below ``level`` when the
    smallest does not, which most runs' signals show without a pass over the samples.
    The time spent below the level in an interval that crosses it is interpolated
    rather than rounded to whole samples. NaN for a window shorter than two samples
    or with non-finite values.
    """
    duration_s = w.duration_s
    lowest, highest = x_range
    if not duration_s > 0 or not (math.isfinite(lowest) and math.isfinite(highest)):
        return math.nan
    if lowest >= level:
        return 0.0
    y = x - level  # negative means below
    a, b = y[:-1], y[1:]
    a_below, b_below = a < 0, b < 0
    share = (a_below & b_below).astype(float)  # share of each interval spent below
    crossing = np.flatnonzero(a_below != b_below)
    a_cross, b_cross = a[crossing], b[crossing]
    # y is 0 at a fraction a / (a - b) of a crossing interval (a != b there).
    zero_at = a_cross / (a_cross - b_cross)
    share[crossing] = np.where(a_cross < 0, zero_at, 1.0 - zero_at)
    return float(np.sum(share * np.diff(w.t_s)) / duration_s)


def _long_run_mean(w: Window, x: np.ndarray, integrals: IntervalIntegrals) -> float:
    """The long-run mean of the history ``x`` (module notes of :mod:`pipeline.metrics.cycles`):
    over whole dominant cycles; under excitation, over whole repeat periods of a locked
    run, else tapered."""
    period_ex_s = excitation_period_s(w)
    if not math.isfinite(period_ex_s):
        return cycle_mean(w.t_s, x, w.period_s, integrals)
    n = locking_ratio(w)
    if math.isfinite(n) and whole_cycles(w.t_s, n * period_ex_s) >= 1:
        return cycle_mean(w.t_s, x, n * period_ex_s, integrals)
    if x.size == 0:
        return math.nan
    return float(np.dot(w.tapered_weights, x))


@per_window
def rop_mean_m_h(w: Window) -> float:
    """Long-run mean rate of penetration [m/h]: over the window's last whole dominant cycles.

    For a run without oscillation (or with less than one cycle in the window) it
    is the window mean, :func:`rop_window_mean_m_h`. Under axial excitation, where the
    ROP carries the excitation's period as well, it is taken over whole repeat periods
    of a locked run and tapered otherwise (:mod:`pipeline.metrics.cycles`).
    """
    return _long_run_mean(w, w.rop_m_h, IntervalIntegrals(w.t_s, w.rop_m_h, w.half_steps_s))


def rop_window_mean_m_h(w: Window) -> float:
    """Mean rate of penetration over the whole window [m/h] (depends on the window's phase)."""
    return w.moments("rop_m_h")[0]


def rop_std_m_h(w: Window) -> float:
    """Standard deviation of the rate of penetration [m/h]."""
    return math.sqrt(w.moments("rop_m_h")[1])


def rop_var_m2_h2(w: Window) -> float:
    """Variance of the rate of penetration [(m/h)²]."""
    return w.moments("rop_m_h")[1]


def rop_cv(w: Window) -> float:
    """Coefficient of variation of the rate of penetration, std / mean [-]; NaN if the mean is 0."""
    mean = rop_mean_m_h(w)
    if mean == 0 or not math.isfinite(mean):
        return math.nan
    return rop_std_m_h(w) / mean


@per_window
def penetration_m(w: Window) -> float:
    """Depth drilled within the window, last minus first sample of the penetration [m]."""
    if w.n_samples == 0:
        return math.nan
    return float(w.penetration_m[-1] - w.penetration_m[0])


@per_window
def bit_rpm_mean(w: Window) -> float:
    """Long-run mean bit speed [RPM]: over the window's last whole dominant cycles.

    For a run without oscillation it is the window mean, :func:`bit_rpm_window_mean`;
    under axial excitation as :func:`rop_mean_m_h`.
    """
    return _long_run_mean(w, w.bit_rpm, w.bit_rpm_integrals)


def bit_rpm_window_mean(w: Window) -> float:
    """Mean bit speed over the whole window [RPM]."""
    return w.summary("bit_rpm")[2]


def bit_rpm_max(w: Window) -> float:
    """Largest bit speed [RPM]."""
    return bit_rpm_range(w)[1]


def bit_rpm_min(w: Window) -> float:
    """Smallest bit speed [RPM]."""
    return bit_rpm_range(w)[0]


def top_rpm_mean(w: Window) -> float:
    """Mean top-drive speed [RPM]."""
    return _mean(w, "top_rpm")


def top_rpm_max(w: Window) -> float:
    """Largest top-drive speed [RPM]."""
    return _max(w, "top_rpm")


def top_rpm_min(w: Window) -> float:
    """Smallest top-drive speed [RPM]."""
    return _min(w, "top_rpm")


@per_window
def stick_slip_severity(w: Window) -> float:
    """Bit-speed swing relative to its long-run mean, (max − min) / (2 mean) [-].

    NaN if the mean is ≤ 0. A stalled bit has a small mean, so a small swing
    reads as a large severity; ``stalled`` flags such runs.
    """
    mean = bit_rpm_mean(w)
    if not mean > 0:
        return math.nan
    return (bit_rpm_max(w) - bit_rpm_min(w)) / (2.0 * mean)


@per_window
def stick_time_fraction(w: Window) -> float:
    """Share of the window's duration with the bit slower than ``metrics.stick_threshold_rpm`` [-].

    The bit speed is taken as linear between samples, so the time spent below
    the threshold in an interval that crosses it is interpolated rather than
    rounded to whole samples. NaN for a window shorter than two samples.
    """
    threshold = w.params.metrics.stick_threshold_rpm
    return time_fraction_below(w, w.bit_rpm, threshold, bit_rpm_range(w))


@per_window
def oscillation_period_s(w: Window) -> float:
    """Period of the dominant visible oscillation of the bit speed [s]; NaN for smooth runs.

    See :func:`pipeline.metrics.oscillation.visible_period_s` for the method. A
    run is smooth here when it neither sticks nor reaches
    ``metrics.severity_threshold``.
    """
    if is_smooth(w):
        return math.nan
    return w.period_s


@per_window
def is_smooth(w: Window) -> bool:
    """True when the bit neither sticks nor swings by ``metrics.severity_threshold``."""
    severity = stick_slip_severity(w)
    stuck = stick_time_fraction(w)
    threshold = w.params.metrics.severity_threshold
    return not stuck > 0 and not severity >= threshold


def excitation_period_s(w: Window) -> float:
    """The excitation period 2π/ω_ex [s] of the window's run; NaN without excitation."""
    ex = w.params.excitation
    if ex.amplitude_kn == 0 or ex.frequency_rad_s <= 0:
        return math.nan
    return 2.0 * math.pi / ex.frequency_rad_s


@per_window
def locking_ratio(w: Window) -> float:
    """Excitation periods after which the bit speed repeats [-]: 1 (locked 1:1), n ≥ 2
    (a sub-harmonic), NaN when not locked or without excitation.

    The bit speed repeats after a lag when ``mean (x(t + lag) − x(t))²`` over the
    window is at most :data:`pipeline.metrics.cycles.LOCK_THRESHOLD` of ``2 var x``;
    ``n`` goes up to :data:`~pipeline.metrics.names.MAX_SUBHARMONIC`.
    """
    period_ex_s = excitation_period_s(w)
    if not math.isfinite(period_ex_s) or w.n_samples < 2:
        return math.nan
    return _locking_ratio(w.t_s, w.bit_rpm, period_ex_s, MAX_SUBHARMONIC, MIN_OVERLAP)


def excitation_locking(w: Window) -> str | None:
    """How the bit speed follows the excitation: ``"1:n"`` (locked, see :func:`locking_ratio`),
    ``"unlocked"``, or ``"off"`` without excitation; None for an empty window."""
    if w.n_samples < 2:
        return None
    if not math.isfinite(excitation_period_s(w)):
        return LOCKING_OFF
    n = locking_ratio(w)
    return f"1:{int(n)}" if math.isfinite(n) else LOCKING_UNLOCKED


def tob_max_knm(w: Window) -> float:
    """Largest torque on bit [kN m]."""
    return _max(w, "tob_knm")


def tob_mean_knm(w: Window) -> float:
    """Mean torque on bit [kN m]."""
    return _mean(w, "tob_knm")


def torque_top_max_knm(w: Window) -> float:
    """Largest top-drive torque [kN m]."""
    return _max(w, "torque_top_knm")


def torque_top_mean_knm(w: Window) -> float:
    """Mean top-drive torque [kN m]."""
    return _mean(w, "torque_top_knm")


def wob_mean_kn(w: Window) -> float:
    """Mean weight on bit [kN]."""
    return w.moments("wob_kn")[0]


def wob_min_kn(w: Window) -> float:
    """Smallest weight on bit [kN]."""
    return wob_range(w)[0]


def wob_max_kn(w: Window) -> float:
    """Largest weight on bit [kN]."""
    return wob_range(w)[1]


def wob_std_kn(w: Window) -> float:
    """Standard deviation of the weight on bit [kN]."""
    return math.sqrt(w.moments("wob_kn")[1])


@per_window
def _bit_power(w: Window) -> tuple[float, bool, float]:
    """The power the bit gives the rock, rotary plus axial, reduced over the window: the
    least power [W] (NaN if a sample is NaN), whether some sample is negative, and the
    energy delivered [J], ``∫ max(power, 0) dt`` by the trapezoidal rule."""
    series = (w.half_steps_s, w.tob_knm, w.bit_rpm, w.wob_kn, w.rop_m_h)
    lowest_w, negative, energy_j = reductions().bit_power(
        *(readonly_floats(x) for x in series),
        1e3 * RPM_TO_RAD_S,  # kN m x RPM -> W
        1e3 / SECONDS_PER_HOUR,  # kN x m/h -> W
    )  # fmt: skip
    return float(lowest_w), bool(negative), float(energy_j)


def mse_mpa(w: Window) -> float:
    """Mechanical specific energy: energy delivered to the rock per volume drilled [MPa].

    ``∫ max(T_bit ω_bit + WOB · ROP, 0) dt / (π/4 · d² · penetration)`` over the
    window, by the trapezoidal rule, with ``d = bit.diameter_m``; for constant
    inputs it is Teale's ``WOB/A + T ω / (A · ROP)``. Only energy delivered to
    the rock counts: where the rock drives the bit (negative power, e.g. with a
    negative WOB) nothing is delivered, and :func:`rock_drives_bit` flags the run
    rather than let its negative power lower the MSE. NaN if the penetration is ≤ 0.
    """
    depth_m = penetration_m(w)
    if not depth_m > 0:
        return math.nan
    energy_j = _bit_power(w)[2]
    area_m2 = 0.25 * math.pi * w.params.bit.diameter_m**2
    return energy_j / (area_m2 * depth_m) / 1e6


def rock_drives_bit(w: Window) -> bool:
    """True if at some sample the rock does work on the bit (power to the rock < 0)."""
    return _bit_power(w)[1]
