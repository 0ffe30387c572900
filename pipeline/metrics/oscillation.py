"""Fundamental period of a sampled signal, by the YIN difference function.

Choice of method
----------------
Stick-slip bit speeds are far from sinusoidal: a stuck phase at zero, a sudden
slip, a slow deceleration. Their spectrum holds strong harmonics, and a
harmonic may even outweigh the fundamental, so the largest FFT peak is not a
safe estimate of the period. We use instead the difference function of the YIN
estimator (de Cheveigné & Kawahara, J. Acoust. Soc. Am. 111:1917, 2002),

    d(τ) = mean over the overlap of (x(t + τ) − x(t))²,

which is exactly zero at every multiple of the period of a periodic signal,
whatever its shape, its mean level or the number of cycles in the window (no
window taper, no detrending, hence no edge bias). Normalized by its running
mean, ``d'(τ) = d(τ) τ / ∫₀^τ d``, it starts at 1 and dips towards 0 at the
period; a harmonic ``T/n`` dips only as deep as the share of the signal's power
that is not periodic in ``T/n``, so the *first* dip below an absolute threshold
is the fundamental (YIN's rule; without such a dip, the deepest dip is taken if
it is clearly below 1). The minimum is refined between samples by a parabola
through three values of ``d``; on a clean signal sampled at a few hundred points
a period the error is far below 0.1 %. The decision is a smooth function of the
samples except at the threshold, so two slightly different runs give periods
that differ as little as their signals do.

Every pair of samples a lag apart counts, so a start-up transient inside the
window weakens the dips and can pull the estimate towards the transient's own
rhythm: to measure a limit cycle, start the analysis window after it has set in
(``metrics.window_start_s``).

The difference function of every lag comes from one FFT autocorrelation and
cumulative sums, O(n log n).
"""

from __future__ import annotations

import math

import numpy as np

#: Peak-to-peak below ``PTP_REL_TOL * |mean| + PTP_ABS_TOL`` is "no oscillation".
PTP_REL_TOL = 1e-3
PTP_ABS_TOL = 1e-9
#: The overlap of a lag is at least this share of the window, so the longest
#: period found is ``(1 - MIN_OVERLAP)`` of the window (at least 4/3 cycles held).
MIN_OVERLAP = 0.25
#: YIN's absolute threshold on ``d'``: the first dip below it is the period.
DIP_THRESHOLD = 0.1
#: Without a dip below DIP_THRESHOLD, the deepest dip counts only if below this;
#: ``d'`` stays near or above 1 for noise and for monotone transients.
REJECT_THRESHOLD = 0.5


def difference_function(x: np.ndarray) -> np.ndarray:
    """YIN difference function ``d[k] = mean_i (x[i + k] − x[i])²`` for every lag.

    Parameters
    ----------
    x : (n,) array
        Uniformly sampled signal.

    Returns
    -------
    (n,) array
        ``d[k]`` averaged over the ``n − k`` overlapping pairs; ``d[0] = 0``.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if n == 0:
        return np.zeros(0)
    x = x - x.mean()  # d does not depend on the mean; removing it limits round-off
    n_fft = 1 << (2 * n - 1).bit_length()
    spectrum = np.fft.rfft(x, n_fft)
    acf = np.fft.irfft(spectrum * np.conj(spectrum), n_fft)[:n]
    energy = np.concatenate(([0.0], np.cumsum(x * x)))
    lags = np.arange(n)
    overlap = n - lags
    # sum_{i<n-k} x_i² + sum_{i>=k} x_i² − 2 sum_i x_i x_{i+k}
    total = energy[overlap] + (energy[n] - energy[lags]) - 2.0 * acf
    return np.maximum(total, 0.0) / overlap


def _normalized(d: np.ndarray) -> np.ndarray:
    """Cumulative-mean-normalized difference ``d'[k] = d[k] k / sum_{j=1..k} d[j]``."""
    out = np.ones_like(d)
    running = np.cumsum(d[1:])
    k = np.arange(1, d.size)
    np.divide(d[1:] * k, running, out=out[1:], where=running > 0)
    return out


def _first_dip(dn: np.ndarray, k_max: int) -> int | None:
    """Bottom of the first dip of ``dn`` below DIP_THRESHOLD within lags ``2..k_max``."""
    below = np.flatnonzero(dn[2 : k_max + 1] < DIP_THRESHOLD)
    if below.size == 0:
        return None
    k = int(below[0]) + 2
    while k < k_max and dn[k + 1] < dn[k]:
        k += 1
    # A dip still falling at the last admissible lag is not a full dip.
    return None if k >= k_max else k


def _deepest_dip(dn: np.ndarray, k_max: int) -> int | None:
    """Interior local minimum of ``dn`` of least value within ``2..k_max − 1``, if deep enough."""
    inner = dn[2:k_max]
    is_min = (inner < dn[1 : k_max - 1]) & (inner <= dn[3 : k_max + 1])
    candidates = np.flatnonzero(is_min) + 2
    if candidates.size == 0:
        return None
    k = int(candidates[np.argmin(dn[candidates])])
    return k if dn[k] < REJECT_THRESHOLD else None


def _refine(d: np.ndarray, k: int) -> float:
    """Sub-sample position of the minimum of ``d`` next to lag ``k``."""
    # d' and d are minimal at nearly the same lag; settle on a minimum of d itself.
    while 1 < k < d.size - 2 and (d[k - 1] < d[k] or d[k + 1] < d[k]):
        k = k - 1 if d[k - 1] < d[k + 1] else k + 1
    if not 1 <= k <= d.size - 2:
        return float(k)
    left, mid, right = d[k - 1], d[k], d[k + 1]
    curvature = left - 2.0 * mid + right
    if curvature <= 0.0:
        return float(k)
    shift = 0.5 * (left - right) / curvature
    return k + float(np.clip(shift, -0.5, 0.5))


def dominant_period_s(x: np.ndarray, dt_s: float) -> float:
    """Fundamental period of a uniformly sampled signal [s], or NaN without oscillation.

    Parameters
    ----------
    x : (n,) array
        Signal (e.g. bit speed [RPM]) sampled every ``dt_s``.
    dt_s : float
        Sample spacing [s].

    Returns
    -------
    float
        The period [s]; NaN when the signal is not finite, too short, flat
        (peak-to-peak at most ``PTP_REL_TOL · |mean|``), not periodic (no dip of
        the normalized difference function, e.g. a monotone transient), or when
        its period exceeds ``1 − MIN_OVERLAP`` of the window (under 4/3 cycles).
    """
    x = np.asarray(x, dtype=float)
    if x.size < 8 or not math.isfinite(dt_s) or dt_s <= 0 or not np.all(np.isfinite(x)):
        return math.nan
    if np.ptp(x) <= PTP_REL_TOL * abs(float(np.mean(x))) + PTP_ABS_TOL:
        return math.nan
    k_max = int((1.0 - MIN_OVERLAP) * (x.size - 1))
    if k_max < 4:
        return math.nan
    d = difference_function(x)
    dn = _normalized(d)
    k = _first_dip(dn, k_max)
    if k is None:
        k = _deepest_dip(dn, k_max)
    if k is None:
        return math.nan
    return _refine(d, k) * dt_s
