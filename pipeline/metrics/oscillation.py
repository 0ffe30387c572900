"""Periods of a sampled signal: the repeat period (YIN) and the visible oscillation.

Two periods answer two questions. :func:`dominant_period_s` is the *repeat*
period, after which the whole signal repeats; for an excited run it is often a
multiple of the oscillation one sees (a 48-s repeat of a 3.2-s swing).
:func:`visible_period_s` is the period of the *dominant visible* oscillation:
the largest peak of the power spectrum, refined to the nearest dip of the
difference function below.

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
cumulative sums, O(n log n); :func:`visible_period_s` needs it only at the lags
near its spectral guess, and computes just those (the same values to round-off).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from pipeline.metrics.integrals import readonly_floats, reductions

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
    left, mid, right = d[k - 1 : k + 2].tolist()
    return k + _vertex_shift(left, mid, right)


def _vertex_shift(left: float, mid: float, right: float) -> float:
    """Where the parabola through three equally spaced values is least, from the middle one
    [samples], within ±0.5; 0 if it is not convex."""
    curvature = left - 2.0 * mid + right
    if curvature <= 0.0:
        return 0.0
    shift = 0.5 * (left - right) / curvature
    return min(max(shift, -0.5), 0.5)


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


#: The spectral peak is sought at frequencies above this many cycles per window
#: (lower bins hold the trend of a transient, not an oscillation).
MIN_SPECTRAL_CYCLES = 1.5
#: Zero padding of the spectrum, for a finer grid of candidate frequencies.
_PAD = 8
#: The dip of ``d`` that refines a spectral period lies within this relative
#: distance of it, and within this share of the spectral resolution.
_REFINE_SPAN = 0.3
_REFINE_RESOLUTION = 0.25


#: The spectral search samples the signal about this often [s] (block means).
_SPECTRAL_DT_S = 0.04
#: ... and keeps at least this many samples of the window.
_MIN_SPECTRAL_SAMPLES = 512


@lru_cache(maxsize=8)
def _hann(n: int) -> np.ndarray:
    """``np.hanning(n)``, read-only: a study's runs share a handful of window lengths."""
    taper = np.hanning(n)
    taper.flags.writeable = False
    return taper


def _spectral_period(x: np.ndarray, dt_s: float) -> float:
    """Period [s] of the largest power-spectrum peak of ``x`` (Hann window), or NaN.

    NaN also when the largest admissible power lies on the low-frequency edge of
    the band with more power below it: the signal is dominated by a slow trend.
    The spectrum is that of block means about ``_SPECTRAL_DT_S`` apart: a quarter
    of the FFT at 0.01-s samples. On stick-slip signals the peak moves by under
    0.1 % of a padded frequency bin, and :func:`visible_period_s` refines it on
    every sample anyway.
    """
    window_s = x.size * dt_s
    # Periods of interest span hundreds of samples: average blocks of samples first
    # (a far smaller FFT on the same frequency grid; the spectrum differs only
    # above the new Nyquist frequency and by the blocks' gentle low-pass).
    block = max(1, min(int(_SPECTRAL_DT_S / dt_s + 1e-6), x.size // _MIN_SPECTRAL_SAMPLES))
    n = x.size // block
    dt_s *= block
    n_fft = _PAD * (1 << (n - 1).bit_length())
    compiled = reductions()
    spectrum = np.fft.rfft(compiled.spectral_input(readonly_floats(x), block, n, _hann(n)), n_fft)
    # Bin i is at the frequency i * bin_hz, as np.fft.rfftfreq(n_fft, dt_s) has it.
    bin_hz = 1.0 / (n_fft * dt_s)
    first = _first_bin(MIN_SPECTRAL_CYCLES / window_s, bin_hz, spectrum.size)
    i, left, mid, right = compiled.spectral_peak(spectrum, first)
    if i < 0 or not mid > 0:
        return math.nan
    if i > 0 and left > mid:
        return math.nan  # the power still rises towards zero frequency: a trend, not a swing
    if 0 < i < spectrum.size - 1:
        # Parabola through the log power of the peak's neighbours: a sub-bin frequency.
        left, mid, right = np.log(np.array([left, mid, right]) + 1e-300).tolist()
        curvature = left - 2.0 * mid + right
        shift = 0.5 * (left - right) / curvature if curvature < 0 else 0.0
        freq = i * bin_hz + min(max(shift, -0.5), 0.5) * bin_hz
    else:
        freq = i * bin_hz
    return 1.0 / freq if freq > 0 else math.nan


def _first_bin(freq_hz: float, bin_hz: float, n_bins: int) -> int:
    """The first of ``n_bins`` bins ``i`` with ``i * bin_hz >= freq_hz``, or ``n_bins``.

    (``np.searchsorted(np.fft.rfftfreq(...), freq_hz)``, without the grid.)
    """
    i = min(n_bins, max(0, math.ceil(freq_hz / bin_hz)))
    while i > 0 and (i - 1) * bin_hz >= freq_hz:
        i -= 1
    while i < n_bins and i * bin_hz < freq_hz:
        i += 1
    return i


#: Up to this many lags, ``d`` is summed directly rather than by FFT correlation.
_DIRECT_LAGS = 48


@lru_cache(maxsize=64)
def _fft_size(n: int) -> int:
    """Smallest ``2^a 3^b 5^c >= n``: a length numpy's FFT transforms fast."""
    best = 1 << max(0, (n - 1).bit_length())
    five = 1
    while five < best:
        three = five
        while three < best:
            two = three
            while two < n:
                two *= 2
            best = min(best, two)
            three *= 3
        five *= 5
    return best


def _difference_band(x: np.ndarray, lo: int, hi: int, mean: float | None = None) -> np.ndarray:
    """:func:`difference_function` of ``x`` at the lags ``lo..hi`` alone: ``d[lo : hi + 1]``.

    Only the correlations at those lags are computed, as :func:`difference_function`
    combines them with running energies: a handful as dot products, O(n) each; a wider
    band as one FFT cross-correlation of ``x[lo:]`` with ``x[:n − lo]`` zero-padded to
    ``n − lo + (hi − lo)`` samples (no wrap-around at the lags kept), rather than the
    autocorrelation of every lag on ``2n`` samples. Either agrees with
    :func:`difference_function` to round-off. ``mean``: ``x.mean()`` if known.
    """
    x = x - (x.mean() if mean is None else mean)  # as difference_function, to limit round-off
    n = x.size
    n_lags = hi - lo + 1
    if n_lags <= _DIRECT_LAGS:
        acf = np.array([x[k:].dot(x[:-k]) for k in range(lo, hi + 1)])
    else:
        m = n - lo
        size = _fft_size(m + n_lags - 1)
        late = np.fft.rfft(x[lo:], size)
        early = np.fft.rfft(x[:m], size)
        # acf[j] = sum_i x[i] x[i + lo + j] over the overlap of lag lo + j
        acf = np.fft.irfft(late * np.conj(early), size)[:n_lags]
    # with sum_{i<n-k} x_i² + sum_{i>=k} x_i² from partial sums of x² at the band's lags
    # alone (a cumulative sum over every sample is a slow sequential pass)
    d: np.ndarray = reductions().band_difference(x, lo, hi, acf)
    return d


def visible_period_s(
    x: np.ndarray,
    dt_s: float,
    *,
    extremes: tuple[float, float] | None = None,
    mean: float | None = None,
) -> float:
    """Period of the dominant visible oscillation of a uniformly sampled signal [s].

    The largest peak of the Hann-windowed power spectrum (above
    :data:`MIN_SPECTRAL_CYCLES` cycles per window) gives the oscillation; its
    period is then refined to the minimum of the difference function ``d`` near
    it (within a quarter of the spectral resolution, ``T / window``, and 30 %),
    which is exact for a periodic signal of any shape. Without such a dip (two
    beating components pull the dip away) the spectral period is returned. NaN
    when the signal is not finite, too short or flat (as
    :func:`dominant_period_s`), or holds less than 4/3 cycles of that oscillation.

    Parameters
    ----------
    x : (n,) array
        Signal (e.g. bit speed [RPM]) sampled every ``dt_s``.
    dt_s : float
        Sample spacing [s].
    extremes, mean : optional
        ``(x.min(), x.max())`` and ``x.mean()``, if the caller has them.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 8 or not math.isfinite(dt_s) or dt_s <= 0:
        return math.nan
    # Every sample is finite exactly when the extremes are (NaN propagates to them).
    lowest, highest = (float(x.min()), float(x.max())) if extremes is None else extremes
    if not (math.isfinite(lowest) and math.isfinite(highest)):
        return math.nan
    mean = float(np.mean(x)) if mean is None else mean
    if highest - lowest <= PTP_REL_TOL * abs(mean) + PTP_ABS_TOL:  # np.ptp(x)
        return math.nan
    guess_s = _spectral_period(x, dt_s)
    k_max = int((1.0 - MIN_OVERLAP) * (x.size - 1))
    if not math.isfinite(guess_s) or guess_s / dt_s > k_max:
        return math.nan
    # The spectral peak is good to a fraction of its resolution, 1/window in frequency;
    # a dip of d further away is pulled by another component (two beating swings).
    span = min(_REFINE_SPAN, _REFINE_RESOLUTION * guess_s / (dt_s * (x.size - 1)))
    lo = max(2, int((1.0 - span) * guess_s / dt_s))
    hi = min(k_max, int(math.ceil((1.0 + span) * guess_s / dt_s)))
    if hi - lo < 2:
        return guess_s
    d = _difference_band(x, lo, hi, mean)  # d[j] is the lag lo + j
    j, left, mid, right = reductions().deepest_dip(d)
    if j < 0:
        return guess_s
    # As _refine: a minimum of d in the band's interior, so the parabola through its
    # neighbours (all in the band) places it between samples.
    return (lo + j + _vertex_shift(left, mid, right)) * dt_s
