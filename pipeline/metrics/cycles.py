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

Excited runs
------------
Under axial excitation the ROP and the bit speed carry two periods, the bit
speed's and the excitation's. A run locked onto the excitation (``1:n``) repeats
after ``n`` excitation periods, and its long-run means are taken over the window's
last whole repeat periods, exactly as above. A run that is not locked is
quasi-periodic: no span is a whole number of both periods, and a mean over whole
bit-speed cycles keeps a fraction of an excitation period. With slow excitation
that fraction is most of the answer (``freq_sweep`` at 0.05 rad/s and 40 kN: 17.74
m/h over 31 bit-speed cycles of the window, 17.34 m/h over its last five whole
excitation periods, as without excitation). Such a run's means are weighted by the
4-term Blackman–Harris window over the window (:func:`tapered_weights`): its
spectral side lobes lie 92 dB down, so a component with at least
:data:`MIN_TAPERED_PERIODS` periods in the window moves the mean by less than 1e-4
of its amplitude (on that run: 17.3434 m/h), and the settled test fails an unlocked
run whose window holds fewer excitation periods than that.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.metrics.integrals import IntervalIntegrals, half_steps, readonly_floats, reductions

#: A window short of a whole number of periods by less than this share of a
#: period counts as holding it (the period estimate's own error is ~1e-5).
_COUNT_SLACK = 1e-3


def whole_cycles(t_s: np.ndarray, period_s: float) -> int:
    """How many whole periods fit between the first and last sample (0 without a period)."""
    if t_s.size < 2 or not math.isfinite(period_s) or period_s <= 0:
        return 0
    return int(math.floor((t_s[-1] - t_s[0]) / period_s + _COUNT_SLACK))


def cycle_mean(
    t_s: np.ndarray, x: np.ndarray, period_s: float, integrals: IntervalIntegrals | None = None
) -> float:
    """Mean of ``x`` over the last whole number of periods of the window.

    Without a period, or when the window is shorter than one period, it is the
    plain sample mean of the window. NaN for an empty window. ``integrals``: the
    :class:`~pipeline.metrics.integrals.IntervalIntegrals` of ``x`` over ``t_s`` if the
    caller has them.
    """
    if x.size == 0:
        return math.nan
    n = whole_cycles(t_s, period_s)
    if n == 0:
        return float(np.mean(x))
    if integrals is None:
        integrals = IntervalIntegrals(t_s, x)
    return integrals.mean(_span_start(t_s, n, period_s), float(t_s[-1]))


#: Excitation periods an unlocked run's window must hold for its tapered means to
#: stand (the Blackman–Harris window's main lobe spans 4 periods of the window).
MIN_TAPERED_PERIODS = 4.0
#: Coefficients of the 4-term Blackman–Harris window (Harris 1978, the −92 dB window).
_BLACKMAN_HARRIS = (0.35875, 0.48829, 0.14128, 0.01168)


def tapered_weights(t_s: np.ndarray) -> np.ndarray:
    """Weights of the tapered long-run mean over the samples ``t_s`` (module notes): the
    4-term Blackman–Harris window at each sample's window fraction times its
    trapezoidal weight, summing to 1; the plain mean's weights for fewer than 3 samples
    or a window of no length."""
    n = t_s.size
    if n < 3 or not t_s[-1] > t_s[0]:
        return np.full(n, 1.0 / n) if n else np.zeros(0)
    phase = 2.0 * np.pi * (t_s - t_s[0]) / (t_s[-1] - t_s[0])
    a0, a1, a2, a3 = _BLACKMAN_HARRIS
    taper = a0 - a1 * np.cos(phase) + a2 * np.cos(2.0 * phase) - a3 * np.cos(3.0 * phase)
    half = half_steps(t_s)
    trapezoid = np.zeros(n)
    trapezoid[:-1] += half
    trapezoid[1:] += half
    weights = taper * trapezoid
    return weights / float(weights.sum())


def _span_start(t_s: np.ndarray, n: int, period_s: float) -> float:
    """Start of the last ``n`` periods of the window, never before its first sample."""
    return max(float(t_s[0]), float(t_s[-1]) - n * period_s)


def settle_drift(
    t_s: np.ndarray,
    bit_rpm: np.ndarray,
    period_s: float,
    target_rpm: float,
    integrals: IntervalIntegrals | None = None,
) -> float:
    """The settled test's drift between the window's halves [-] (see the module docstring).

    NaN when the window has fewer than two whole cycles of an oscillation, or fewer
    than two samples. ``integrals``: the
    :class:`~pipeline.metrics.integrals.IntervalIntegrals` of ``bit_rpm``
    if the caller has them.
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
        integrals = integrals if integrals is not None else IntervalIntegrals(t_s, bit_rpm)
        mean_a, std_a = integrals.moments(start_s, start_s + half * period_s)
        mean_b, std_b = integrals.moments(end_s - half * period_s, end_s)
        swing_scale = max(std_a, std_b)
    else:
        middle = 0.5 * (float(t_s[0]) + end_s)
        integrals = integrals if integrals is not None else IntervalIntegrals(t_s, bit_rpm)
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
    past; ``x(t + lag)`` is interpolated linearly between the uniformly spaced
    samples. ``variance``: ``var x`` if already known (a caller trying many lags).
    Compiled: :func:`pipeline.model.fast.reductions.repeat_error`.
    """
    if variance is None:
        variance = float(np.var(x)) if np.size(x) else 0.0
    return float(
        reductions().repeat_error(readonly_floats(t_s), readonly_floats(x), lag_s, variance)
    )


def locking_ratio(
    t_s: np.ndarray, x: np.ndarray, excitation_period_s: float, max_ratio: int, min_overlap: float
) -> float:
    """Smallest ``n`` with ``x`` repeating after ``n`` excitation periods, or NaN (not locked):
    :func:`repeat_error` at most :data:`LOCK_THRESHOLD`.

    Only lags leaving at least ``min_overlap`` of the window to compare are tried. The
    lags are tried in one compiled call (:func:`pipeline.model.fast.reductions.locking_ratio`).
    """
    return float(
        reductions().locking_ratio(
            readonly_floats(t_s),
            readonly_floats(x),
            excitation_period_s,
            max_ratio,
            min_overlap,
            LOCK_THRESHOLD,
        )
    )
