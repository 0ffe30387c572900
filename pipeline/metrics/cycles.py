"""Whole cycles of an oscillation: long-run means, the settled test and excitation locking.

A mean over a window that holds a fraction of a cycle depends on where the
window starts (±1.5 % for experiment 1's limit cycle over 50–75 s windows); a
mean over a whole number of periods does not, and equals the long-run mean of a
periodic signal up to the sampling error. The span used is the last whole
number of periods of the window, which is the part furthest from the start-up
transient. Integrals are trapezoidal, with the span's start interpolated
between samples, so the span is exactly ``n`` periods long.

The settled test
----------------
A run is *settled* when its window shows its long-run behaviour:

- an oscillating run (finite visible period) holds at least
  ``metrics.min_cycles`` whole cycles, and its first and its last ``⌊n/2⌋``
  whole cycles (``n`` whole cycles in the window; the first ones start at the
  window's start, the last ones end at its end) agree: their mean bit speeds differ by at
  most ``metrics.settle_tolerance`` of the target speed, and their bit-speed
  standard deviations (the swing) by at most that share of the larger one;
- a smooth run (no oscillation period) has halves whose mean bit speeds and
  standard deviations differ by at most ``metrics.settle_tolerance`` of the
  target speed.

The larger of the two relative differences is the run's ``settle_drift``. An
oscillation that is still growing into a limit cycle or decaying towards smooth
rotation changes its swing between the halves and fails; so does a window too
short for its period. Quasi-periodic runs whose swing wanders fail too, which is
right: their window does not pin down a long-run value.
"""

from __future__ import annotations

import math

import numpy as np

#: A window short of a whole number of periods by less than this share of a
#: period counts as holding it (the period estimate's own error is ~1e-5).
_COUNT_SLACK = 1e-3


def whole_cycles(t_s: np.ndarray, period_s: float) -> int:
    """How many whole periods fit between the first and last sample (0 without a period)."""
    if t_s.size < 2 or not math.isfinite(period_s) or period_s <= 0:
        return 0
    return int(math.floor((t_s[-1] - t_s[0]) / period_s + _COUNT_SLACK))


def _cumulative(t_s: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Trapezoidal running integral of ``x`` over ``t_s``, starting at 0."""
    steps = 0.5 * (x[1:] + x[:-1]) * np.diff(t_s)
    return np.concatenate(([0.0], np.cumsum(steps)))


class RunningIntegrals:
    """Trapezoidal running integrals of ``x`` and ``x²`` over ``t_s``, computed once.

    Means and spreads over many intervals of one signal (the settled test's halves,
    the transient search's blocks) then cost two interpolations each, not two
    passes over the whole signal.
    """

    def __init__(self, t_s: np.ndarray, x: np.ndarray) -> None:
        self.t_s = t_s
        self.first = _cumulative(t_s, x)
        self.second = _cumulative(t_s, x * x)

    def moments(self, start_s: float, end_s: float) -> tuple[float, float]:
        """Time mean and standard deviation over ``[start_s, end_s]``; NaN if empty."""
        length = end_s - start_s
        if self.t_s.size < 2 or not length > 0:
            return math.nan, math.nan
        first = np.interp([start_s, end_s], self.t_s, self.first)
        second = np.interp([start_s, end_s], self.t_s, self.second)
        mean = float(first[1] - first[0]) / length
        variance = float(second[1] - second[0]) / length - mean * mean
        return mean, math.sqrt(max(variance, 0.0))


def interval_moments(
    t_s: np.ndarray, x: np.ndarray, start_s: float, end_s: float
) -> tuple[float, float]:
    """Time mean and standard deviation of ``x`` over ``[start_s, end_s]`` (trapezoidal).

    The ends may fall between samples; the running integrals are interpolated there.
    """
    if t_s.size < 2 or not end_s - start_s > 0:
        return math.nan, math.nan
    return RunningIntegrals(t_s, x).moments(start_s, end_s)


def interval_mean(t_s: np.ndarray, x: np.ndarray, start_s: float, end_s: float) -> float:
    """The mean of :func:`interval_moments` alone (without the running integral of ``x²``)."""
    length = end_s - start_s
    if t_s.size < 2 or not length > 0:
        return math.nan
    first = np.interp([start_s, end_s], t_s, _cumulative(t_s, x))
    return float(first[1] - first[0]) / length


def cycle_mean(t_s: np.ndarray, x: np.ndarray, period_s: float) -> float:
    """Mean of ``x`` over the last whole number of periods of the window.

    Without a period, or when the window is shorter than one period, it is the
    plain sample mean of the window. NaN for an empty window.
    """
    if x.size == 0:
        return math.nan
    n = whole_cycles(t_s, period_s)
    if n == 0:
        return float(np.mean(x))
    end_s = float(t_s[-1])
    return interval_mean(t_s, x, _span_start(t_s, n, period_s), end_s)


def _span_start(t_s: np.ndarray, n: int, period_s: float) -> float:
    """Start of the last ``n`` periods of the window, never before its first sample."""
    return max(float(t_s[0]), float(t_s[-1]) - n * period_s)


def settle_drift(t_s: np.ndarray, bit_rpm: np.ndarray, period_s: float, target_rpm: float) -> float:
    """The settled test's drift between the window's halves [-] (see the module docstring).

    NaN when the window has fewer than two whole cycles of an oscillation, or fewer
    than two samples.
    """
    if t_s.size < 2:
        return math.nan
    end_s = float(t_s[-1])
    if math.isfinite(period_s):
        n = whole_cycles(t_s, period_s)
        half = n // 2
        if half == 0:
            return math.nan
        start_s = float(t_s[0])
        integrals = RunningIntegrals(t_s, bit_rpm)
        mean_a, std_a = integrals.moments(start_s, start_s + half * period_s)
        mean_b, std_b = integrals.moments(end_s - half * period_s, end_s)
        swing_scale = max(std_a, std_b)
    else:
        middle = 0.5 * (float(t_s[0]) + end_s)
        integrals = RunningIntegrals(t_s, bit_rpm)
        mean_a, std_a = integrals.moments(float(t_s[0]), middle)
        mean_b, std_b = integrals.moments(middle, end_s)
        swing_scale = target_rpm
    mean_drift = abs(mean_a - mean_b) / target_rpm
    swing_drift = abs(std_a - std_b) / swing_scale if swing_scale > 0 else 0.0
    return max(mean_drift, swing_drift)


#: A signal repeats after a lag when the mean square change over the lag is below
#: this share of twice its variance (the value for uncorrelated samples).
LOCK_THRESHOLD = 0.01


def repeat_error(
    t_s: np.ndarray, x: np.ndarray, lag_s: float, variance: float | None = None
) -> float:
    """``mean (x(t + lag) − x(t))² / (2 var x)`` over the overlap [-]; NaN if undefined.

    0 for a signal that repeats after ``lag_s``, about 1 for one unrelated to its
    past; ``x(t + lag)`` is interpolated between samples. ``variance``: ``var x`` if
    already known (a caller trying many lags).
    """
    inside = t_s + lag_s <= t_s[-1] if t_s.size else np.zeros(0, dtype=bool)
    if variance is None:
        variance = float(np.var(x)) if x.size else 0.0
    if np.count_nonzero(inside) < 2 or not variance > 0:
        return math.nan
    shifted = np.interp(t_s[inside] + lag_s, t_s, x)
    return float(np.mean((shifted - x[inside]) ** 2) / (2.0 * variance))


def locking_ratio(
    t_s: np.ndarray, x: np.ndarray, excitation_period_s: float, max_ratio: int, min_overlap: float
) -> float:
    """Smallest ``n`` with ``x`` repeating after ``n`` excitation periods, or NaN (not locked).

    Only lags leaving at least ``min_overlap`` of the window to compare are tried.
    """
    duration_s = float(t_s[-1] - t_s[0]) if t_s.size > 1 else 0.0
    variance = float(np.var(x)) if x.size else 0.0
    for n in range(1, max_ratio + 1):
        lag_s = n * excitation_period_s
        if lag_s > (1.0 - min_overlap) * duration_s:
            break
        if repeat_error(t_s, x, lag_s, variance) <= LOCK_THRESHOLD:
            return float(n)
    return math.nan
