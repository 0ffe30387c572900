"""Metrics on synthetic histories with closed-form answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.metrics import (
    METRIC_NAMES,
    METRICS,
    REGIMES,
    Window,
    compute_metrics,
    dominant_period_s,
    failed_metrics,
)
from pipeline.model.parameters import build_params
from pipeline.model.result import TIMESERIES_NAMES, SimulationResult

DT_S = 0.01
#: The brief asks for 0.5 % on the period; the tests hold the estimator to a fifth of that.
PERIOD_RTOL = 1e-3

EXPECTED_NAMES = (
    "rop_mean_m_h, rop_window_mean_m_h, rop_std_m_h, rop_var_m2_h2, rop_cv, penetration_m, "
    "bit_rpm_mean, bit_rpm_window_mean, bit_rpm_max, bit_rpm_min, top_rpm_mean, top_rpm_max, "
    "top_rpm_min, stick_slip_severity, stick_time_fraction, oscillation_period_s, "
    "excitation_locking, locking_ratio, tob_max_knm, tob_mean_knm, torque_top_max_knm, "
    "torque_top_mean_knm, wob_mean_kn, wob_min_kn, wob_max_kn, wob_std_kn, mse_mpa, "
    "rock_drives_bit, bit_bounce, wob_negative_fraction, off_bottom_fraction, bit_lift_max_mm, "
    "impact_count, impact_speed_max_m_s, utr, depth_of_cut_mm, axial_stick_fraction, "
    "friction_torque_knm, off_bottom_torque_max_knm, off_bottom_torque_min_knm, "
    "backward_rotation_fraction, "
    "bit_speed_ratio, stalled, analysis_start_s, cycles_in_window, settle_drift, settled, valid, "
    "regime"
).split(", ")
FLAGS = ("rock_drives_bit", "bit_bounce", "stalled", "settled", "valid")
LABELS = ("excitation_locking", "regime")


def times(duration_s: float = 100.0, dt_s: float = DT_S) -> np.ndarray:
    """Sample times 0, dt, ..., duration (inclusive)."""
    return np.arange(round(duration_s / dt_s) + 1) * dt_s


def make_result(
    t_s: np.ndarray, overrides: dict | None = None, status: str = "ok", **series: np.ndarray
) -> SimulationResult:
    """A result with the given histories; those not given are 100 RPM, a WOB of 120 kN, or zero.

    The window starts at ``metrics.window_start_s`` (0 unless overridden): the
    default start at 30 % of the run is switched off, so the formulas are tested
    over the whole signal; the default window has tests of its own.
    """
    duration_s = float(t_s[-1]) if t_s.size else 1.0
    params = build_params(
        {
            "simulation.duration_s": duration_s,
            "simulation.output_dt_s": DT_S,
            "metrics.window_start_fraction": 0.0,
            **(overrides or {}),
        }
    )
    ts = {name: np.zeros_like(t_s) for name in TIMESERIES_NAMES}
    ts["t_s"] = t_s
    ts["bit_rpm"] = np.full_like(t_s, 100.0)
    ts["top_rpm"] = np.full_like(t_s, 100.0)
    ts["wob_kn"] = np.full_like(t_s, 120.0)
    ts.update(series)
    return SimulationResult(params=params, timeseries=ts, status=status)


def sawtooth_stick_slip(t_s: np.ndarray, period_s: float, stuck: float = 0.4) -> np.ndarray:
    """Stuck at 0 for ``stuck`` of each cycle, then a jump to 220 RPM and a linear fall to 0."""
    u = np.mod(t_s / period_s, 1.0)
    return np.where(u < stuck, 0.0, 220.0 * (1.0 - (u - stuck) / (1.0 - stuck)))


def rippled_stick_slip(t_s: np.ndarray, period_s: float, stuck: float = 0.35) -> np.ndarray:
    """Stuck phase, then a skewed slip pulse carrying a 9th-harmonic ripple."""
    u = np.mod(t_s / period_s, 1.0)
    v = np.clip((u - stuck) / (1.0 - stuck), 0.0, 1.0)
    slip = 200.0 * np.sqrt(np.sin(np.pi * v)) * (1.0 - v) + 20.0 * np.sin(
        18.0 * np.pi * v
    ) * np.sin(np.pi * v)
    return np.where(u < stuck, 0.0, slip)


# --------------------------------------------------------------------------- registry


def test_registry_names_are_the_table_columns():
    """METRICS, METRIC_NAMES and compute_metrics keys are the issues' 39 names, in order."""
    t = times(10.0)
    assert list(METRIC_NAMES) == EXPECTED_NAMES
    assert list(METRICS) == EXPECTED_NAMES
    assert list(compute_metrics(make_result(t))) == EXPECTED_NAMES
    assert list(failed_metrics()) == EXPECTED_NAMES
    assert REGIMES == ("smooth", "oscillating", "stick-slip", "stalled", "bit-bounce")


def test_registry_functions_agree_with_compute_metrics():
    """METRICS[name](Window.from_result(r)) == compute_metrics(r)[name]; numbers are floats,
    flags bools."""
    t = times(50.0)
    result = make_result(t, rop_m_h=20 + 3 * np.sin(t), penetration_m=20 * t / 3600)
    row = compute_metrics(result)
    window = Window.from_result(result)
    for name, metric in METRICS.items():
        value = metric(window)
        assert value == row[name] or (math.isnan(value) and math.isnan(row[name])), name
        if name in FLAGS:
            assert type(row[name]) is bool, name
        elif name not in LABELS:
            assert type(row[name]) is float, name


# --------------------------------------------------------------------------- statistics


def test_constant_signals():
    """Constant ROP 20 m/h, bit 100 RPM, TOB 5, drive torque 6, WOB 120 over 0..60 s.

    Means = values, std = var = cv = 0, severity = stick fraction = 0, penetration
    = 20 · 60 / 3600 = 1/3 m, no period (NaN), regime smooth.
    """
    t = times(60.0)
    result = make_result(
        t,
        rop_m_h=np.full_like(t, 20.0),
        penetration_m=20.0 * t / 3600.0,
        tob_knm=np.full_like(t, 5.0),
        torque_top_knm=np.full_like(t, 6.0),
        wob_kn=np.full_like(t, 120.0),
    )
    row = compute_metrics(result)
    assert row["rop_mean_m_h"] == pytest.approx(20.0, rel=1e-12)
    assert row["rop_std_m_h"] == pytest.approx(0.0, abs=1e-12)
    assert row["rop_var_m2_h2"] == pytest.approx(0.0, abs=1e-12)
    assert row["rop_cv"] == pytest.approx(0.0, abs=1e-12)
    assert row["penetration_m"] == pytest.approx(1.0 / 3.0, rel=1e-12)
    for name in ("bit_rpm_mean", "bit_rpm_max", "bit_rpm_min", "top_rpm_mean", "top_rpm_max"):
        assert row[name] == pytest.approx(100.0, rel=1e-12), name
    assert row["tob_max_knm"] == row["tob_mean_knm"] == pytest.approx(5.0)
    assert row["torque_top_max_knm"] == row["torque_top_mean_knm"] == pytest.approx(6.0)
    assert row["wob_mean_kn"] == row["wob_min_kn"] == row["wob_max_kn"] == pytest.approx(120.0)
    assert row["wob_std_kn"] == pytest.approx(0.0, abs=1e-12)
    assert row["stick_slip_severity"] == pytest.approx(0.0, abs=1e-12)
    assert row["stick_time_fraction"] == 0.0
    assert math.isnan(row["oscillation_period_s"])
    assert row["regime"] == "smooth"


def test_sinusoid_statistics():
    """x = m + A sin(2π t/T), m = 100, A = 30, T = 10 s, 10 whole cycles, 1000 samples a cycle.

    The M + 1 = 10001 samples hold every peak: max = 130, min = 70, mean = 100,
    variance = A²/2 · M/(M+1) exactly (the closing sample is 0), severity = A/m = 0.3,
    period = 10 s; the same for ROP, WOB and the drive speed. The whole-cycle means of ROP
    and bit speed use the estimated period (error ~1e-5), so they hold to 1e-8.
    """
    t = times(100.0)
    m, a, period = 100.0, 30.0, 10.0
    x = m + a * np.sin(2 * np.pi * t / period)
    row = compute_metrics(make_result(t, bit_rpm=x, top_rpm=x, rop_m_h=x, wob_kn=x))
    n_intervals = t.size - 1
    var = a**2 / 2 * n_intervals / (n_intervals + 1)
    for name in ("bit_rpm_window_mean", "top_rpm_mean", "rop_window_mean_m_h", "wob_mean_kn"):
        assert row[name] == pytest.approx(m, rel=1e-12), name
    for name in ("bit_rpm_mean", "rop_mean_m_h"):
        assert row[name] == pytest.approx(m, rel=1e-8), name
    for name in ("bit_rpm_max", "top_rpm_max", "wob_max_kn"):
        assert row[name] == pytest.approx(m + a, rel=1e-12), name
    for name in ("bit_rpm_min", "top_rpm_min", "wob_min_kn"):
        assert row[name] == pytest.approx(m - a, rel=1e-12), name
    assert row["rop_var_m2_h2"] == pytest.approx(var, rel=1e-10)
    assert row["rop_std_m_h"] == pytest.approx(math.sqrt(var), rel=1e-10)
    assert row["wob_std_kn"] == pytest.approx(math.sqrt(var), rel=1e-10)
    assert row["rop_cv"] == pytest.approx(math.sqrt(var) / m, rel=1e-10)
    assert row["stick_slip_severity"] == pytest.approx(a / m, rel=1e-12)
    assert row["oscillation_period_s"] == pytest.approx(period, rel=PERIOD_RTOL)
    assert row["regime"] == "oscillating"


# --------------------------------------------------------------------------- sticking


@pytest.mark.parametrize("mean_rpm, amplitude_rpm", [(50.0, 100.0), (0.0, 80.0), (95.0, 100.0)])
def test_stick_fraction_of_clipped_sinusoid(mean_rpm, amplitude_rpm):
    """x = max(0, m + A sin ωt) over 8 whole cycles, threshold 1 RPM.

    x < 1 exactly where sin ωt < (1 − m)/A, a share arccos((m − 1)/A)/π of the time
    (m = 50, A = 100: 0.33700; m = 0, A = 80: 0.50398; m = 95, A = 100: 0.11082).
    Linear interpolation between samples errs by about curvature · dt² / (8 · slope) per
    crossing: under 1e-5 of the window here (4e-6 for the shallow crossings of m = 95).
    """
    t = times(80.0)
    x = np.maximum(0.0, mean_rpm + amplitude_rpm * np.sin(2 * np.pi * t / 10.0))
    # A 40-RPM target keeps the m = 0 case (mean 80/π RPM) from counting as stalled.
    row = compute_metrics(make_result(t, {"top_drive.target_rpm": 40.0}, bit_rpm=x))
    expected = math.acos((mean_rpm - 1.0) / amplitude_rpm) / math.pi
    assert row["stick_time_fraction"] == pytest.approx(expected, abs=1e-5)
    assert row["regime"] == "stick-slip"


def test_stick_threshold_is_a_parameter():
    """Bit 100 ± 30 RPM never drops below 1 RPM, but with a threshold of 85 RPM it is
    'stuck' where sin < −0.5: a share arccos(0.5)/π = 1/3, and the regime becomes stick-slip."""
    t = times(100.0)
    x = 100.0 + 30.0 * np.sin(2 * np.pi * t / 10.0)
    assert compute_metrics(make_result(t, bit_rpm=x))["stick_time_fraction"] == 0.0
    row = compute_metrics(make_result(t, {"metrics.stick_threshold_rpm": 85.0}, bit_rpm=x))
    assert row["stick_time_fraction"] == pytest.approx(1.0 / 3.0, abs=1e-6)
    assert row["regime"] == "stick-slip"


def test_stick_fraction_interpolates_within_a_sample_interval():
    """Bit speed falls linearly 2 → 0 RPM over one 1 s interval and stays at 2 after:
    samples (0, 1, 2 s) = (2, 0, 2) RPM are below 1 RPM from 0.5 s to 1.5 s, a share 1/2."""
    t = np.array([0.0, 1.0, 2.0])
    result = make_result(t, {"simulation.output_dt_s": 1.0}, bit_rpm=np.array([2.0, 0.0, 2.0]))
    assert compute_metrics(result)["stick_time_fraction"] == pytest.approx(0.5, abs=1e-12)


# --------------------------------------------------------------------------- period


@pytest.mark.parametrize("period_s", [12.345, 7.77, 23.3, 3.1415])
def test_period_of_sinusoid(period_s):
    """100 + 80 sin(2π t/T + 0.3) over 100 s (4 to 32 cycles, not whole): period T to 0.1 %."""
    t = times(100.0)
    x = 100.0 + 80.0 * np.sin(2 * np.pi * t / period_s + 0.3)
    assert dominant_period_s(x, DT_S) == pytest.approx(period_s, rel=PERIOD_RTOL)


@pytest.mark.parametrize("period_s", [12.345, 23.3, 40.0])
@pytest.mark.parametrize("signal", [sawtooth_stick_slip, rippled_stick_slip])
def test_period_of_stick_slip_with_harmonics(signal, period_s):
    """A stuck-then-slip cycle of period T (strong harmonics, a 9th-harmonic ripple in one
    variant) repeated over 100 s (2.5 to 8 cycles): the fundamental T to 0.1 %."""
    t = times(100.0)
    row = compute_metrics(make_result(t, bit_rpm=signal(t, period_s)))
    assert row["oscillation_period_s"] == pytest.approx(period_s, rel=PERIOD_RTOL)


def test_period_is_the_fundamental_when_a_harmonic_dominates_the_spectrum():
    """x = 100 + 10 sin(ωt) + 25 sin(2ωt + 1), T = 2π/ω = 9 s: the largest FFT peak is at
    2/T (the trap), the metric still returns the fundamental period 9 s."""
    t = times(90.0)
    period_s = 9.0
    x = 100 + 10 * np.sin(2 * np.pi * t / period_s) + 25 * np.sin(4 * np.pi * t / period_s + 1)
    spectrum = np.abs(np.fft.rfft(x - x.mean()))
    peak_hz = np.fft.rfftfreq(t.size, DT_S)[np.argmax(spectrum)]
    assert peak_hz == pytest.approx(2 / period_s, rel=0.02)
    assert dominant_period_s(x, DT_S) == pytest.approx(period_s, rel=PERIOD_RTOL)


def test_period_is_stable_under_small_changes():
    """Two rippled stick-slip signals with periods 17 s and 17 s · (1 + 1e-4), one with a
    1e-6 RPM perturbation: their estimated periods differ by 1e-4 relative (to 2e-5)."""
    t = times(100.0)
    base = dominant_period_s(rippled_stick_slip(t, 17.0), DT_S)
    other = rippled_stick_slip(t, 17.0 * (1 + 1e-4)) + 1e-6 * np.sin(3.7 * t)
    ratio = dominant_period_s(other, DT_S) / base
    assert ratio - 1 == pytest.approx(1e-4, abs=2e-5)


def test_period_nan_without_oscillation():
    """NaN for: a constant; a ripple of 1e-4 of the mean (flat); a monotone approach
    100 − 30 e^(−t/5); white noise; and a sinusoid with 0.6 cycle in the window."""
    t = times(100.0)
    rng = np.random.default_rng(0)
    cases = {
        "constant": np.full_like(t, 100.0),
        "flat": 100.0 + 1e-2 * np.sin(2 * np.pi * t / 10),
        "monotone": 100.0 - 30.0 * np.exp(-t / 5.0),
        "noise": 100.0 + rng.normal(size=t.size),
        "part cycle": 100.0 + 30.0 * np.sin(2 * np.pi * t / (100.0 / 0.6)),
    }
    for name, x in cases.items():
        assert math.isnan(dominant_period_s(x, DT_S)), name
    assert math.isnan(dominant_period_s(np.array([1.0, 2.0, 1.0]), DT_S))
    assert math.isnan(dominant_period_s(np.where(t < 50, np.nan, 1.0) + np.sin(t), DT_S))


# --------------------------------------------------------------------------- window


def test_window_start_is_respected():
    """Before 40 s: ROP 1000 m/h, bit stuck at 0, torques 99; from 40 s on: ROP 20 m/h,
    bit at 100 RPM, TOB 5. With metrics.window_start_s = 40 only the second part counts:
    ROP mean 20, stick fraction 0, regime smooth, penetration = 20 · 60 / 3600 = 1/3 m,
    the sample at exactly 40 s is the window's first."""
    t = times(100.0)
    late = t >= 40.0 - 1e-9
    rop = np.where(late, 20.0, 1000.0)
    penetration = np.where(late, 1000.0 * 40 / 3600 + 20.0 * (t - 40.0) / 3600, 1000.0 * t / 3600)
    result = make_result(
        t,
        {"metrics.window_start_s": 40.0},
        rop_m_h=rop,
        penetration_m=penetration,
        bit_rpm=np.where(late, 100.0, 0.0),
        tob_knm=np.where(late, 5.0, 99.0),
    )
    window = Window.from_result(result)
    assert window.t_s[0] == pytest.approx(40.0)
    assert window.n_samples == 6001
    assert window.duration_s == pytest.approx(60.0)
    row = compute_metrics(result)
    assert row["rop_mean_m_h"] == pytest.approx(20.0)
    assert row["penetration_m"] == pytest.approx(1.0 / 3.0, rel=1e-9)
    assert row["stick_time_fraction"] == 0.0
    assert row["tob_max_knm"] == pytest.approx(5.0)
    assert row["regime"] == "smooth"
    whole = compute_metrics(make_result(t, rop_m_h=rop, bit_rpm=np.where(late, 100.0, 0.0)))
    assert whole["regime"] == "stick-slip"


def test_window_is_read_only_and_leaves_result_untouched():
    """Window arrays refuse writes; the result's own arrays stay writable and unchanged."""
    t = times(10.0)
    result = make_result(t)
    window = Window.from_result(result)
    with pytest.raises(ValueError):
        window.bit_rpm[0] = -1.0
    assert result.timeseries["bit_rpm"].flags.writeable
    assert result.timeseries["bit_rpm"][0] == 100.0


def test_broken_history_raises():
    """A result lacking a history, or with one of another length, raises ValueError naming it."""
    t = times(10.0)
    result = make_result(t)
    del result.timeseries["wob_kn"]
    with pytest.raises(ValueError, match="wob_kn"):
        Window.from_result(result)
    with pytest.raises(ValueError, match="tob_knm"):
        Window.from_result(make_result(t, tob_knm=np.zeros(3)))


# --------------------------------------------------------------------------- MSE


def test_mse_for_constant_drilling_is_teale():
    """T = 5 kN m, 100 RPM, WOB = 120 kN, ROP = 17.3 m/h, d = 0.2159 m, window 20..100 s:
    MSE = WOB/A + T ω / (A · ROP) with A = π d²/4, ≈ 3.278 + 297.6 = 300.9 MPa."""
    t = times(100.0)
    rop_m_h = 17.3
    result = make_result(
        t,
        {"metrics.window_start_s": 20.0},
        tob_knm=np.full_like(t, 5.0),
        bit_rpm=np.full_like(t, 100.0),
        wob_kn=np.full_like(t, 120.0),
        rop_m_h=np.full_like(t, rop_m_h),
        penetration_m=rop_m_h * t / 3600.0,
    )
    area = math.pi * 0.2159**2 / 4
    rop_m_s = rop_m_h / 3600
    expected = (120e3 / area + 5e3 * 100 * math.pi / 30 / (area * rop_m_s)) / 1e6
    assert expected == pytest.approx(300.9, abs=0.1)
    assert compute_metrics(result)["mse_mpa"] == pytest.approx(expected, rel=1e-9)


def test_mse_uses_bit_diameter():
    """MSE scales as 1/d²: doubling bit.diameter_m quarters it."""
    t = times(10.0)
    series = dict(
        tob_knm=np.full_like(t, 5.0),
        wob_kn=np.full_like(t, 100.0),
        rop_m_h=np.full_like(t, 10.0),
        penetration_m=10.0 * t / 3600,
    )
    small = compute_metrics(make_result(t, {"bit.diameter_m": 0.2}, **series))["mse_mpa"]
    large = compute_metrics(make_result(t, {"bit.diameter_m": 0.4}, **series))["mse_mpa"]
    assert large == pytest.approx(small / 4, rel=1e-12)


# --------------------------------------------------------------------------- NaN and regimes


def test_undefined_values_are_nan():
    """ROP mean 0 → rop_cv NaN; bit mean ≤ 0 → severity NaN; no penetration → mse NaN."""
    t = times(10.0)
    row = compute_metrics(make_result(t, bit_rpm=np.full_like(t, -5.0)))
    assert math.isnan(row["rop_cv"])
    assert math.isnan(row["stick_slip_severity"])
    assert math.isnan(row["mse_mpa"])
    assert row["penetration_m"] == 0.0
    assert row["regime"] == "stalled"  # -5 RPM: stuck, but stalled takes precedence


def test_failed_and_empty_runs_give_the_failed_row():
    """A failed run, and an 'ok' run with no samples, give NaN for every number and None
    for the labels and flags; failed_metrics() is that row."""
    expected = failed_metrics()
    assert all(expected[k] is None for k in (*LABELS, *FLAGS))
    assert all(math.isnan(v) for k, v in expected.items() if k not in (*LABELS, *FLAGS))
    t = times(10.0)
    failed = make_result(t, status="failed")
    empty = SimulationResult(
        params=build_params(), timeseries={name: np.zeros(0) for name in TIMESERIES_NAMES}
    )
    nothing = SimulationResult(params=build_params(), timeseries={}, status="failed")
    for result in (failed, empty, nothing):
        row = compute_metrics(result)
        assert all(row[k] is None for k in (*LABELS, *FLAGS))
        assert all(math.isnan(v) for k, v in row.items() if k not in (*LABELS, *FLAGS))


@pytest.mark.parametrize(
    "amplitude_rpm, overrides, expected",
    [
        (10.0, {}, "smooth"),  # severity 0.1 < 0.2
        (30.0, {}, "oscillating"),  # severity 0.3 >= 0.2
        (30.0, {"metrics.severity_threshold": 0.5}, "smooth"),  # 0.3 < 0.5
        (10.0, {"metrics.severity_threshold": 0.05}, "oscillating"),  # 0.1 >= 0.05
        (99.5, {}, "stick-slip"),  # min 0.5 RPM < 1 RPM
    ],
)
def test_regime(amplitude_rpm, overrides, expected):
    """Bit 100 + a sin(2π t/10) RPM: severity a/100, sticking below 1 RPM only if a > 99."""
    t = times(50.0)
    x = 100.0 + amplitude_rpm * np.sin(2 * np.pi * t / 10.0)
    assert compute_metrics(make_result(t, overrides, bit_rpm=x))["regime"] == expected


@pytest.mark.parametrize("period_s", [1.3, 3.2, 7.5, 17.0])
def test_spectral_search_on_block_means_matches_every_sample(period_s, monkeypatch):
    """Averaging blocks before the spectral search moves no period beyond round-off of d."""
    from pipeline.metrics import oscillation, visible_period_s

    t = np.arange(0.0, 70.0 + DT_S / 2, DT_S)
    x = rippled_stick_slip(t, period_s)
    blocked = oscillation._spectral_period(x, DT_S), visible_period_s(x, DT_S)
    monkeypatch.setattr(oscillation, "_SPECTRAL_DT_S", 0.0)
    every = oscillation._spectral_period(x, DT_S), visible_period_s(x, DT_S)
    # The spectral guess moves by a small share of a bin (1 / (8 window) in frequency).
    bin_share = abs(1.0 / blocked[0] - 1.0 / every[0]) * 8 * 70.0
    assert bin_share < 1e-3
    assert blocked[1] == pytest.approx(every[1], rel=1e-12)
