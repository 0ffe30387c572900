"""Compiled one-pass reductions of a sampled history, for the metrics of a run.

A run's row of metrics makes a few dozen reductions of its histories (extremes,
sums, spreads, the repeat errors of excitation locking, interval integrals, the bit's
power, the steps of the visible period around its FFTs). Through numpy each is a call
that costs microseconds before it reads a sample; at 7 elements the row cost a fifth
of the run's integration. Compiled here, they are built with the kernels (``make
venv``) into the same ahead-of-time module (:mod:`~pipeline.model.fast.aot`), so a
worker loads them without numba.

Sums are numpy's pairwise sums, term for term (:func:`pairwise_sum`), so a mean or a
spread is the value ``np.mean`` or ``np.var`` gives, bit for bit; the sums numpy makes
as BLAS dot products (the repeat error's, the integrals', the energy's) agree to
round-off. Every function takes C-contiguous float64 arrays without checking (the
module does not), read-only ones where the metrics' window passes them:
:func:`pipeline.metrics.integrals.readonly_floats` makes them so.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: numpy's pairwise summation: runs shorter than this are summed by 8 accumulators.
_PAIRWISE_BLOCK = 128


@njit(cache=True, error_model="numpy")
def _block_sum(x, start, n):
    """numpy's sum of a run of at most 128 samples: 8 interleaved accumulators (in
    sequence below 8 samples)."""
    if n < 8:
        total = 0.0
        for i in range(start, start + n):
            total += x[i]
        return total
    r0, r1, r2, r3 = x[start], x[start + 1], x[start + 2], x[start + 3]
    r4, r5, r6, r7 = x[start + 4], x[start + 5], x[start + 6], x[start + 7]
    stop = start + n - n % 8
    i = start + 8
    while i < stop:
        r0 += x[i]
        r1 += x[i + 1]
        r2 += x[i + 2]
        r3 += x[i + 3]
        r4 += x[i + 4]
        r5 += x[i + 5]
        r6 += x[i + 6]
        r7 += x[i + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for k in range(stop, start + n):
        total += x[k]
    return total


@njit(cache=True, error_model="numpy")
def _pairwise(x, start, n):
    """``np.add.reduce(x[start : start + n])``, the same additions in the same order.

    numpy halves a run longer than 128 samples (the first half a multiple of 8 long)
    and adds the sums of the halves; walked here with a stack, not by recursion,
    which the ahead-of-time module cannot link.
    """
    if n <= _PAIRWISE_BLOCK:
        return _block_sum(x, start, n)
    depth = 64  # halving: far more levels than any array has
    starts = np.empty(depth, np.int64)
    sizes = np.empty(depth, np.int64)
    left_sums = np.empty(depth)
    right_pending = np.zeros(depth, np.bool_)  # the left half's sum is in left_sums
    top = 0
    starts[0], sizes[0] = start, n
    while True:
        size = sizes[top]
        if size > _PAIRWISE_BLOCK:  # descend into the left half first
            half = size // 2
            half -= half % 8
            starts[top + 1], sizes[top + 1] = starts[top], half
            right_pending[top + 1] = False
            top += 1
            continue
        value = _block_sum(x, starts[top], size)
        while True:  # hand the value up to the first node still missing its right half
            if top == 0:
                return value
            top -= 1
            if right_pending[top]:
                value = left_sums[top] + value
                continue
            left_sums[top] = value
            right_pending[top] = True
            size = sizes[top]
            half = size // 2
            half -= half % 8
            starts[top + 1], sizes[top + 1] = starts[top] + half, size - half
            right_pending[top + 1] = False
            top += 1
            break


@njit(cache=True, error_model="numpy")
def pairwise_sum(x):
    """``np.add.reduce(x)`` of a 1-D array, bit for bit (0 for an empty one)."""
    return _pairwise(x, 0, x.size)


# Vectorised only if the compiler may ignore NaNs and the sign of zero; range_and_sum
# settles NaN samples itself.
@njit(cache=True, error_model="numpy", fastmath={"nnan", "nsz"})
def _extremes(x):
    lowest = highest = x[0]
    for i in range(1, x.size):
        v = x[i]
        lowest = v if v < lowest else lowest
        highest = v if v > highest else highest
    return lowest, highest


@njit(cache=True, error_model="numpy")
def range_and_sum(x):
    """``(x.min(), x.max(), x.sum())``: NaN extremes if a sample is NaN (as numpy's),
    NaN for all three of an empty array."""
    n = x.size
    if n == 0:
        return math.nan, math.nan, math.nan
    lowest, highest = _extremes(x)
    total = _pairwise(x, 0, n)
    if math.isnan(total):  # a NaN sample makes numpy's extremes NaN (inf − inf does not)
        for i in range(n):
            if math.isnan(x[i]):
                return math.nan, math.nan, total
    return lowest, highest, total


@njit(cache=True, error_model="numpy")
def squared_deviations(x, mean):
    """``np.add.reduce((x - mean) ** 2)``, bit for bit: the spread's sum of squares."""
    deviation = np.empty(x.size)
    for i in range(x.size):
        d = x[i] - mean
        deviation[i] = d * d
    return _pairwise(deviation, 0, x.size)


@njit(cache=True, error_model="numpy")
def _overlap(t, lag_s):
    """How many samples ``t_i`` have ``t_i + lag_s <= t[-1]`` (a prefix: ``t`` increases)."""
    n = t.size
    end_s = t[n - 1]
    k = np.searchsorted(t, end_s - lag_s, side="right")
    while k < n and t[k] + lag_s <= end_s:
        k += 1
    while k > 0 and not t[k - 1] + lag_s <= end_s:
        k -= 1
    return k


@njit(cache=True, error_model="numpy")
def _squared_change(x, m, count, inner, frac):
    """``sum_i c_i²`` over ``i < count``, ``c_i = x[m + i] − x[i]`` plus, for ``i < inner``,
    ``frac · (x[m + i + 1] − x[m + i])``: four interleaved sums (as a BLAS dot product:
    not one long chain of dependent additions; the same to round-off)."""
    later, early, next_ = x[m : m + count], x[:count], x[m + 1 : m + 1 + inner]
    s0 = s1 = s2 = s3 = 0.0
    stop = inner - inner % 4
    for i in range(0, stop, 4):
        c0 = later[i] - early[i] + frac * (next_[i] - later[i])
        c1 = later[i + 1] - early[i + 1] + frac * (next_[i + 1] - later[i + 1])
        c2 = later[i + 2] - early[i + 2] + frac * (next_[i + 2] - later[i + 2])
        c3 = later[i + 3] - early[i + 3] + frac * (next_[i + 3] - later[i + 3])
        s0 += c0 * c0
        s1 += c1 * c1
        s2 += c2 * c2
        s3 += c3 * c3
    total = (s0 + s1) + (s2 + s3)
    for i in range(stop, inner):
        c = later[i] - early[i] + frac * (next_[i] - later[i])
        total += c * c
    for i in range(inner, count):
        c = later[i] - early[i]
        total += c * c
    return total


@njit(cache=True, error_model="numpy")
def repeat_error(t, x, lag_s, variance):
    """``mean (x(t + lag) − x(t))² / (2 var x)`` over the overlap, ``x(t + lag)``
    linear between the uniform samples; NaN if fewer than two samples overlap or the
    variance is not positive."""
    n = x.size
    count = _overlap(t, lag_s) if n else 0
    if count < 2 or not variance > 0:
        return math.nan
    position = lag_s * (n - 1) / (t[n - 1] - t[0])
    m = int(math.floor(position))
    frac = position - m
    if m < 0 or m + count > n:  # round-off at the window's end: interpolate each sample
        shifted = np.interp(t[:count] + lag_s, t, x)
        total = 0.0
        for i in range(count):
            change = shifted[i] - x[i]
            total += change * change
        return total / count / (2.0 * variance)
    # x(t_i + lag) lies the same ``frac`` of the way from x[i + m] to x[i + m + 1] for
    # every i; the last sample may sit on the window's end, with no rise after it.
    inner = min(count, n - 1 - m)
    return _squared_change(x, m, count, inner, frac) / count / (2.0 * variance)


@njit(cache=True, error_model="numpy")
def locking_ratio(t, x, excitation_period_s, max_ratio, min_overlap, threshold):
    """Smallest ``n <= max_ratio`` with :func:`repeat_error` at ``n`` excitation periods
    at most ``threshold``, or NaN; lags leaving less than ``min_overlap`` of the window
    to compare are not tried."""
    n_samples = x.size
    if n_samples == 0:
        return math.nan
    duration_s = t[n_samples - 1] - t[0] if n_samples > 1 else 0.0
    mean = _pairwise(x, 0, n_samples) / n_samples
    variance = squared_deviations(x, mean) / n_samples
    for n in range(1, max_ratio + 1):
        lag_s = n * excitation_period_s
        if lag_s > (1.0 - min_overlap) * duration_s:
            break
        if repeat_error(t, x, lag_s, variance) <= threshold:
            return float(n)
    return math.nan


@njit(cache=True, error_model="numpy")
def spectral_input(x, block, n, taper):
    """The spectral search's tapered signal: ``(m - m.mean()) * taper`` with ``m`` the means
    of the ``n`` consecutive blocks of ``block`` samples of ``x`` (``x[:n]`` for 1).

    The block means are numpy's ``reshape(n, block).mean(axis=1)``, bit for bit: from 8
    samples on a pairwise sum per block, below that the samples added in sequence.
    """
    means = np.empty(n)
    for row in range(n):
        first = row * block
        if block >= 8:
            means[row] = _pairwise(x, first, block) / block
        elif block == 1:
            means[row] = x[first]
        else:
            total = x[first]
            for k in range(1, block):
                total += x[first + k]
            means[row] = total / block
    mean = _pairwise(means, 0, n) / n
    for row in range(n):
        means[row] = (means[row] - mean) * taper[row]
    return means


@njit(cache=True, error_model="numpy")
def spectral_peak(spectrum, first):
    """The largest power ``|s|²`` of ``spectrum`` from bin ``first`` on, as ``np.argmax``
    picks it (the first of equal values; the first NaN if there is one):
    ``(i, power[i - 1], power[i], power[i + 1])``, a neighbour outside the spectrum NaN;
    ``(-1, NaN, NaN, NaN)`` when no bin is left."""
    size = spectrum.size
    if first >= size:
        return -1, math.nan, math.nan, math.nan
    best = first
    best_power = spectrum[first].real ** 2 + spectrum[first].imag ** 2
    if not math.isnan(best_power):
        for i in range(first + 1, size):
            power = spectrum[i].real ** 2 + spectrum[i].imag ** 2
            if power > best_power or math.isnan(power):
                best, best_power = i, power
                if math.isnan(power):
                    break
    left = right = math.nan
    if best > 0:
        left = spectrum[best - 1].real ** 2 + spectrum[best - 1].imag ** 2
    if best < size - 1:
        right = spectrum[best + 1].real ** 2 + spectrum[best + 1].imag ** 2
    return best, left, best_power, right


@njit(cache=True, error_model="numpy")
def _running_sums(square, lo, hi, out):
    """``sum(square[:k])`` for ``k = lo..hi`` into ``out``: numpy's sum up to ``lo``, then a
    running sum of the rest from 0, offset by it (as ``np.cumsum`` and ``+=`` make it)."""
    base = _pairwise(square, 0, lo)
    out[0] = base
    running = 0.0
    for j in range(1, hi - lo + 1):
        running += square[lo + j - 1]
        out[j] = running + base


@njit(cache=True, error_model="numpy")
def band_difference(z, lo, hi, acf):
    """The difference function ``d[k] = mean_i (z[i + k] − z[i])²`` at the lags ``lo..hi``.

    ``z``: the signal less its mean; ``acf[j] = sum_i z[i] z[i + lo + j]``, its
    correlations at those lags. ``d`` combines them with running energies as the full
    difference function does, to round-off.
    """
    n = z.size
    n_lags = hi - lo + 1
    square = np.empty(n)
    for i in range(n):
        square[i] = z[i] * z[i]
    energy = _pairwise(square, 0, n)
    head = np.empty(n_lags)  # sum_{i < n - k} z_i², for k = hi..lo
    _running_sums(square, n - hi, n - lo, head)
    before = np.empty(n_lags)  # sum_{i < k} z_i², for k = lo..hi
    _running_sums(square, lo, hi, before)
    d = np.empty(n_lags)
    for j in range(n_lags):
        total = head[n_lags - 1 - j] + (energy - before[j]) - 2.0 * acf[j]
        d[j] = (total if total > 0.0 else 0.0) / (n - lo - j)
    return d


@njit(cache=True, error_model="numpy")
def deepest_dip(d):
    """The least interior local minimum of ``d`` (below its left, not above its right
    neighbour; the first of equal ones): ``(j, d[j - 1], d[j], d[j + 1])``, or
    ``(-1, NaN, NaN, NaN)`` without one."""
    best = -1
    for j in range(1, d.size - 1):
        if d[j] < d[j - 1] and d[j] <= d[j + 1] and (best < 0 or d[j] < d[best]):
            best = j
    if best < 0:
        return -1, math.nan, math.nan, math.nan
    return best, d[best - 1], d[best], d[best + 1]


@njit(cache=True, error_model="numpy")
def _place(t, time_s):
    """``(j, f)`` with the running integral at ``time_s`` ``F[j] + f · (trapezoid j)``,
    as ``np.interp`` places it between the samples ``t``."""
    n = t.size
    if not time_s > t[0]:
        return 0, 0.0
    if not time_s < t[n - 1]:
        return n - 1, 0.0
    j = np.searchsorted(t, time_s, side="right") - 1  # t[j] <= time_s < t[j + 1]
    if time_s == t[j]:
        return j, 0.0
    return j, (time_s - t[j]) / (t[j + 1] - t[j])


@njit(cache=True, error_model="numpy")
def interval_integral(t, half, x, start_s, end_s):
    """Trapezoidal integral of ``x`` from ``start_s`` to ``end_s``, the ends linear between
    samples: ``F(end_s) − F(start_s)`` of the running integral ``F``; ``half`` is
    ``0.5 * np.diff(t)``. The whole trapezoids are summed directly."""
    j0, f0 = _place(t, start_s)
    j1, f1 = _place(t, end_s)
    total = 0.0
    for j in range(j0, j1):
        total += (x[j] + x[j + 1]) * half[j]
    if f1:
        total += f1 * ((x[j1] + x[j1 + 1]) * half[j1])
    if f0:
        total -= f0 * ((x[j0] + x[j0 + 1]) * half[j0])
    return total


@njit(cache=True, error_model="numpy")
def bit_power(half, tob_knm, bit_rpm, wob_kn, rop_m_h, rotary_scale, axial_scale):
    """The power the bit gives the rock, ``T ω · rotary_scale + WOB · ROP · axial_scale``
    at each sample [W] (numpy's operations in numpy's order), reduced to ``(least power
    [W], a sample negative, energy delivered [J])``: the energy by the trapezoidal rule
    over the positive part of the power. The least power is NaN if a sample is."""
    n = tob_knm.size
    if n == 0:
        return math.nan, False, 0.0
    power = np.empty(n)
    lowest = math.inf
    negative = False
    nan = False
    for i in range(n):
        p = tob_knm[i] * bit_rpm[i] * rotary_scale + wob_kn[i] * rop_m_h[i] * axial_scale
        power[i] = p
        if p < lowest:
            lowest = p
        if p < 0.0:
            negative = True
        if math.isnan(p):
            nan = True
    if negative:  # only the energy delivered counts (np.maximum(p, 0): NaN stays NaN)
        for i in range(n):
            if power[i] < 0.0:
                power[i] = 0.0
    energy = 0.0
    for i in range(n - 1):
        energy += half[i] * (power[i + 1] + power[i])
    return (math.nan if nan else lowest), negative, energy


def warm() -> None:
    """Compile each exported reduction once, for the read-only windows the metrics pass."""
    t = np.linspace(0.0, 1.0, 64)
    x = np.sin(7.0 * t)
    t.flags.writeable = x.flags.writeable = False
    range_and_sum(x)
    squared_deviations(x, 0.0)
    repeat_error(t, x, 0.2, 0.5)
    locking_ratio(t, x, 0.2, 3, 0.25, 0.01)
    taper = np.hanning(16)
    taper.flags.writeable = False
    spectral_peak(np.fft.rfft(spectral_input(x, 4, 16, taper), 128), 2)
    deepest_dip(band_difference(x - 0.0, 4, 12, np.zeros(9)))
    half = 0.5 * (t[1:] - t[:-1])
    half.flags.writeable = False
    interval_integral(t, half, x, 0.1, 0.9)
    bit_power(half, x, x, x, x, 1.0, 1.0)
