"""The metrics' cheaper algorithms against the direct ones they replace, to round-off.

Each shortcut (the difference function at the refinement's lags alone, the repeat
error by a fixed fractional shift, the spectral grid without its frequency array,
the shared running integrals and moments, the time-below shortcut) is compared with
the direct computation written out here, on closed-form signals: sines of known
period, sawtooth stick-slip, a noisy sine.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.metrics import cycles, integrals, oscillation, visible_period_s
from pipeline.metrics.window import Window
from pipeline.model.fast import reductions
from tests.test_metrics import DT_S, make_result, sawtooth_stick_slip, times

#: Relative agreement asked of two computations that differ only by round-off.
ROUND_OFF = 1e-12


def _signals() -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
    """name → (t [s], x [RPM], period [s]) over a 70-s window sampled every 0.01 s."""
    t = times(70.0)
    rng = np.random.default_rng(7)
    return {
        "sine 4.3 s": (t, 100.0 + 60.0 * np.sin(2 * np.pi * t / 4.3), 4.3),
        "sine 22 s": (t, 100.0 + 60.0 * np.sin(2 * np.pi * t / 22.0), 22.0),
        "sawtooth 6.1 s": (t, sawtooth_stick_slip(t, 6.1), 6.1),
        "sawtooth 21.97 s": (t, sawtooth_stick_slip(t, 21.97), 21.97),
        "noisy sine 9.5 s": (
            t,
            100.0 + 50.0 * np.sin(2 * np.pi * t / 9.5) + rng.normal(0.0, 5.0, t.size),
            9.5,
        ),
    }


SIGNALS = _signals()


# --------------------------------------------------------------------------- periods


@pytest.mark.parametrize("name", list(SIGNALS))
@pytest.mark.parametrize("width", [3, 20, 48, 49, 400])
def test_difference_band_is_the_difference_function_at_those_lags(name, width):
    """d at lags lo..hi alone (dot products up to 48 lags, a band FFT beyond) equals the
    full FFT difference function there, to round-off of its largest value."""
    _, x, period_s = SIGNALS[name]
    lo = int(0.9 * period_s / DT_S)
    hi = lo + width - 1
    full = oscillation.difference_function(x)[lo : hi + 1]
    band = oscillation._difference_band(x, lo, hi)
    assert band.shape == full.shape
    np.testing.assert_allclose(band, full, rtol=0, atol=ROUND_OFF * float(full.max()))


@pytest.mark.parametrize("name", list(SIGNALS))
def test_visible_period_same_as_with_the_full_difference_function(name, monkeypatch):
    """The period refined on d at the band's lags alone is the one refined on the full FFT
    difference function, to round-off, and the signal's own period to 0.1 %."""
    _, x, period_s = SIGNALS[name]
    windowed = visible_period_s(x, DT_S)

    def full_band(x, lo, hi, mean=None):
        return oscillation.difference_function(x)[lo : hi + 1]

    monkeypatch.setattr(oscillation, "_difference_band", full_band)
    full = visible_period_s(x, DT_S)
    assert windowed == pytest.approx(full, rel=ROUND_OFF)
    assert windowed == pytest.approx(period_s, rel=1e-3)


@pytest.mark.parametrize("n", [1, 2, 7, 8, 97, 1000, 5322, 16385])
def test_fft_size_is_the_next_5_smooth_length(n):
    """The FFT length is the least m >= n whose only prime factors are 2, 3 and 5."""

    def smooth(m: int) -> bool:
        for p in (2, 3, 5):
            while m % p == 0:
                m //= p
        return m == 1

    size = oscillation._fft_size(n)
    assert size >= n and smooth(size)
    assert not any(smooth(m) for m in range(n, size))


@pytest.mark.parametrize("block", [1, 2, 3, 4, 7, 8, 16, 40])
def test_spectral_input_is_numpy_s_tapered_block_means(block):
    """The spectral search's compiled input equals, bit for bit, numpy's block means
    x.reshape(n, block).mean(axis=1) less their mean, times the Hann taper."""
    x = SIGNALS["noisy sine 9.5 s"][1]
    n = x.size // block
    means = x[: n * block].reshape(n, block).mean(axis=1)
    expected = (means - means.mean()) * np.hanning(n)
    window = integrals.readonly_floats(x)
    actual = reductions.spectral_input(window, block, n, oscillation._hann(n))
    np.testing.assert_array_equal(actual, expected)


@pytest.mark.parametrize("first", [0, 5, 100, 8192, 8193])
def test_spectral_peak_is_numpy_s_argmax_of_the_power(first):
    """The largest power |s|² from bin ``first`` on and its neighbours are np.argmax's and
    the power's own values, bit for bit (a spectrum with two equal peaks: the first wins);
    a NaN bin is picked as np.argmax picks it; no bin left gives -1."""
    x = SIGNALS["sawtooth 6.1 s"][1][:1750]
    spectrum = np.fft.rfft((x - x.mean()) * np.hanning(x.size), 16384)
    spectrum[3000] = spectrum[4000] = spectrum[8192] = 1e6
    power = spectrum.real**2 + spectrum.imag**2
    i, left, mid, right = reductions.spectral_peak(spectrum, first)
    if first >= power.size:
        assert i == -1
        return
    expected = first + int(np.argmax(power[first:]))
    assert i == expected
    assert mid == power[i]
    assert left == power[i - 1]  # (bin 0 is below every ``first`` here but 0)
    assert right == power[i + 1] if i < power.size - 1 else math.isnan(right)
    spectrum[6000] = np.nan
    assert reductions.spectral_peak(spectrum, first)[0] == first + int(
        np.argmax((spectrum.real**2 + spectrum.imag**2)[first:])
    )


def test_deepest_dip_is_the_least_interior_local_minimum():
    """Of a cosine over three periods' lags, the deepest interior dip is the least local
    minimum (strictly below its left, not above its right neighbour); a monotone band
    has none."""
    d = 1.0 + np.cos(np.linspace(0.0, 6 * np.pi, 301)) + np.linspace(0.0, 0.1, 301)
    inner = d[1:-1]
    candidates = np.flatnonzero((inner < d[:-2]) & (inner <= d[2:]))
    j = int(candidates[np.argmin(inner[candidates])]) + 1
    assert reductions.deepest_dip(d) == (j, d[j - 1], d[j], d[j + 1])
    assert reductions.deepest_dip(np.linspace(0.0, 1.0, 50))[0] == -1


@pytest.mark.parametrize("n_fft, dt_s", [(16384, 0.04), (4096, 0.01), (8000, 0.03)])
def test_first_bin_is_searchsorted_on_rfftfreq(n_fft, dt_s):
    """The first bin at or above a frequency is np.searchsorted on np.fft.rfftfreq, including
    frequencies that fall exactly on a bin."""
    freqs = np.fft.rfftfreq(n_fft, dt_s)
    bin_hz = 1.0 / (n_fft * dt_s)
    for f in [0.0, 1e-6, *freqs[[1, 2, 17, 300]], freqs[17] * (1 + 1e-15), 1.5 / 70.0, 1e6]:
        expected = int(np.searchsorted(freqs, f, side="left"))
        assert oscillation._first_bin(float(f), bin_hz, freqs.size) == expected


# --------------------------------------------------------------------------- repeat error


def _repeat_error_by_interp(t: np.ndarray, x: np.ndarray, lag_s: float) -> float:
    """The direct definition: x(t + lag) by np.interp at every sample inside the overlap."""
    inside = t + lag_s <= t[-1]
    if np.count_nonzero(inside) < 2 or not np.var(x) > 0:
        return math.nan
    shifted = np.interp(t[inside] + lag_s, t, x)
    return float(np.mean((shifted - x[inside]) ** 2) / (2.0 * np.var(x)))


@pytest.mark.parametrize("name", list(SIGNALS))
def test_repeat_error_is_the_interpolated_definition(name):
    """At whole-sample lags (the overlap ending on the last sample), fractional ones and the
    signal's own period, the shifted-sample repeat error equals np.interp's, to round-off."""
    t, x, period_s = SIGNALS[name]
    for lag_s in (0.01, 0.5, 3.0, 3.004, period_s, 2 * period_s, 48.0, 52.5, 69.98, 70.0):
        expected = _repeat_error_by_interp(t, x, lag_s)
        actual = cycles.repeat_error(t, x, lag_s)
        if math.isnan(expected):
            assert math.isnan(actual), lag_s
        else:
            assert actual == pytest.approx(expected, rel=1e-10, abs=1e-14), lag_s


def test_overlap_counts_as_the_mask_does():
    """The overlap's length is np.count_nonzero(t + lag <= t[-1]), also where t + lag lands
    on t[-1] up to rounding (whole multiples of the sample step)."""
    t = np.arange(7001) * 0.01 + 30.0
    for k in range(0, 7001, 7):
        for lag_s in (k * 0.01, k * 0.01 * (1 + 1e-15), k * 0.01 * (1 - 1e-15), k * 0.01 + 0.005):
            assert reductions._overlap(t, lag_s) == np.count_nonzero(t + lag_s <= t[-1])


# --------------------------------------------------------------------------- integrals


def test_running_integral_is_the_trapezoidal_rule():
    """The running integral with shared half steps is, bit for bit, the cumulative sum of
    0.5 (x[i] + x[i+1]) dt, and a sine's integral over whole periods is 0 to round-off."""
    t, x, _ = SIGNALS["noisy sine 9.5 s"]
    expected = np.concatenate(([0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * np.diff(t))))
    np.testing.assert_array_equal(integrals._cumulative(t, x), expected)
    running = integrals.RunningIntegrals(t, x, integrals.half_steps(t))
    np.testing.assert_array_equal(running.first, expected)
    s = np.sin(2 * np.pi * t / 7.0)
    assert integrals.IntervalIntegrals(t, s).mean(0.0, 63.0) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("name", list(SIGNALS))
def test_interval_sums_are_the_interpolated_running_integrals(name):
    """Means and spreads summed over each interval equal np.interp of the running integrals,
    with ends on samples, between them, before the first and after the last: the integrals
    to round-off of the window's (the running ones lose that much on a short interval);
    a sine's spread over whole periods is its amplitude / √2."""
    t, x, period_s = SIGNALS[name]
    direct = integrals.IntervalIntegrals(t, x)
    running = integrals.RunningIntegrals(t, x)
    scale = float(np.sum(np.abs(x))) * DT_S  # the size of the running integral
    spans = [(0.0, 70.0), (3.0, 47.0), (0.005, 69.995), (12.3456, 12.3457), (12.341, 12.349),
             (-5.0, 20.0), (40.0, 90.0), (70.0 - 3 * period_s, 70.0)]  # fmt: skip
    for start_s, end_s in spans:
        length = min(end_s, 70.0) - max(start_s, 0.0)
        difference = direct.mean(start_s, end_s) - running.mean(start_s, end_s)
        assert abs(difference) * length <= ROUND_OFF * scale, (start_s, end_s)
        if length > 1.0:
            mean, std = direct.moments(start_s, end_s)
            assert (mean, std) == pytest.approx(running.moments(start_s, end_s), rel=1e-10)
    assert all(math.isnan(v) for v in (direct.mean(5.0, 5.0), *direct.moments(6.0, 5.0)))
    s = 3.0 * np.sin(2 * np.pi * t / 7.0)
    std = integrals.IntervalIntegrals(t, s).moments(0.0, 63.0)[1]
    assert std == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-5)


@pytest.mark.parametrize("n_samples", [0, 1, 7, 8, 127, 128, 129, 1001, 7001, 20001])
def test_window_summaries_are_numpys(n_samples):
    """The window's compiled extremes, mean and variance of a history equal np.min, np.max,
    np.mean and np.var exactly, at lengths around numpy's pairwise blocks (8, 128 samples);
    NaN for an empty window."""
    t = (1 + np.arange(n_samples)) * DT_S  # (a run of at least one step)
    x = 100.0 + 50.0 * np.sin(2.0 * np.pi * t / 9.5)
    x += np.random.default_rng(n_samples).normal(0.0, 5.0, n_samples)
    w = Window.from_result(make_result(t, bit_rpm=x, top_rpm=x * 1e-3))
    for name in ("bit_rpm", "top_rpm"):
        values = getattr(w, name)
        if n_samples == 0:
            assert all(math.isnan(v) for v in (*w.summary(name), *w.moments(name)))
            continue
        assert w.summary(name) == (
            float(np.min(values)),
            float(np.max(values)),
            float(np.mean(values)),
        )
        assert w.moments(name) == (float(np.mean(values)), float(np.var(values)))


def test_a_nan_sample_makes_the_extremes_nan():
    """One NaN bit speed: the window's extremes and mean are NaN, as numpy's; an infinite
    one is an extreme."""
    t = times(10.0)
    x = np.full_like(t, 60.0)
    x[300] = np.nan
    assert all(
        math.isnan(v) for v in Window.from_result(make_result(t, bit_rpm=x)).summary("bit_rpm")
    )
    x[300] = np.inf
    lowest, highest, mean = Window.from_result(make_result(t, bit_rpm=x)).summary("bit_rpm")
    assert (lowest, highest, mean) == (60.0, math.inf, math.inf)


# --------------------------------------------------------------------------- shortcuts


def _time_below(t: np.ndarray, x: np.ndarray, level: float) -> float:
    """The direct share of time below ``level``, linear between samples."""
    y = x - level
    a, b = y[:-1], y[1:]
    share = ((a < 0) & (b < 0)).astype(float)
    crossing = (a < 0) != (b < 0)
    zero_at = a[crossing] / (a[crossing] - b[crossing])
    share[crossing] = np.where(a[crossing] < 0, zero_at, 1.0 - zero_at)
    return float(np.sum(share * np.diff(t)) / (t[-1] - t[0]))


@pytest.mark.parametrize("low_rpm", [5.0, 1.0, 0.5, -3.0])
def test_time_fractions_are_the_direct_ones(low_rpm):
    """Bit speed 50 + (50 − low) cos: the stick and backward shares equal the direct
    computation, 0 exactly where the speed stays above the level (touching it included)."""
    t = times(50.0)
    x = 50.0 + (50.0 - low_rpm) * np.cos(2 * np.pi * t / 10.0)
    from pipeline.metrics import compute_metrics

    row = compute_metrics(make_result(t, bit_rpm=x))
    assert row["stick_time_fraction"] == pytest.approx(_time_below(t, x, 1.0), rel=ROUND_OFF)
    assert row["backward_rotation_fraction"] == _time_below(t, x, -1.0)
    if low_rpm >= 1.0:
        assert row["stick_time_fraction"] == 0.0


def test_a_nan_sample_still_lets_a_pull_count():
    """A WOB history with one NaN and one pulled sample: bit bounce, as np.any(wob <= 0) says;
    the NaN makes the negative-WOB share NaN, and the minimum NaN."""
    t = times(20.0)
    wob = np.full_like(t, 120.0)
    wob[100], wob[500] = np.nan, -5.0
    from pipeline.metrics import compute_metrics

    row = compute_metrics(make_result(t, wob_kn=wob))
    assert row["bit_bounce"] is True
    assert math.isnan(row["wob_negative_fraction"])
    assert math.isnan(row["wob_min_kn"])


@pytest.mark.parametrize("driven", [False, True])
def test_bit_power_reduction_is_the_direct_one(driven):
    """The compiled bit power over a stick-slip window: its least value is numpy's bit for
    bit, whether a sample is negative is np.any(p < 0), and the energy delivered is
    np.trapezoid of max(p, 0), to round-off; where the rock drives the bit (a stretch of
    negative torque and WOB) the negative power delivers nothing. A NaN sample makes the
    least power NaN."""
    t, bit_rpm, _ = SIGNALS["sawtooth 21.97 s"]
    tob_knm = 5.0 + 2.0 * np.sin(2 * np.pi * t / 21.97)
    wob_kn = 100.0 + 30.0 * np.cos(2 * np.pi * t / 3.0)
    if driven:
        tob_knm[1000:1200], wob_kn[1000:1200] = -3.0, -40.0
    rop_m_h = 17.0 + 5.0 * np.sin(2 * np.pi * t / 5.0)
    arrays = [integrals.readonly_floats(a) for a in (tob_knm, bit_rpm, wob_kn, rop_m_h)]
    half = integrals.readonly_floats(integrals.half_steps(t))
    rotary, axial = 1e3 * 2 * np.pi / 60, 1e3 / 3600
    power = tob_knm * bit_rpm * rotary + wob_kn * rop_m_h * axial
    lowest, negative, energy = reductions.bit_power(half, *arrays, rotary, axial)
    assert lowest == float(np.min(power))
    assert negative == bool(np.any(power < 0)) == driven
    expected = float(np.trapezoid(np.maximum(power, 0.0), t))
    assert energy == pytest.approx(expected, rel=ROUND_OFF)
    tob_knm[10] = np.nan
    arrays[0] = integrals.readonly_floats(tob_knm)
    assert math.isnan(reductions.bit_power(half, *arrays, rotary, axial)[0])


def test_a_window_built_by_hand_with_strided_histories_is_summarised_right():
    """The compiled reductions read contiguous arrays only: a Window given a strided or an
    integer history by hand still gets numpy's extremes, mean and variance of it."""
    import dataclasses

    t = times(10.0)
    w = Window.from_result(make_result(t))
    strided = np.arange(2.0 * t.size)[::2]
    w = dataclasses.replace(w, top_rpm=strided, wob_kn=np.arange(t.size))
    assert w.summary("top_rpm") == (0.0, float(strided.max()), float(strided.mean()))
    assert w.moments("wob_kn") == (
        float(np.mean(np.arange(t.size))),
        float(np.var(np.arange(t.size))),
    )
