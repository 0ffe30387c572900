"""Validity flags, settled test, locking and whole-cycle means on synthetic histories.

Each test builds histories with a known answer (see tests/test_metrics.py for the
helpers) and checks the metric against it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.metrics import Window, compute_metrics
from pipeline.metrics.cycles import LOCK_THRESHOLD, repeat_error
from tests.test_metrics import make_result, sawtooth_stick_slip, times


def sine(t: np.ndarray, mean: float, amplitude: float, period_s: float, phase: float = 0.3):
    return mean + amplitude * np.sin(2 * np.pi * t / period_s + phase)


# --------------------------------------------------------------------------- bounce, backward


def test_bit_bounce_and_negative_wob_fraction():
    """WOB = 120 + 150 sin(2π t/10) kN over 10 whole cycles: negative where sin < −0.8, a
    share arccos(0.8)/π = 0.20483; bit_bounce, regime bit-bounce, not valid."""
    t = times(100.0)
    row = compute_metrics(make_result(t, wob_kn=sine(t, 120.0, 150.0, 10.0)))
    assert row["bit_bounce"] is True
    assert row["wob_negative_fraction"] == pytest.approx(math.acos(0.8) / math.pi, abs=1e-5)
    assert row["regime"] == "bit-bounce"
    assert row["valid"] is False
    assert row["settled"] is True  # the bit speed is constant: the window is settled


def test_wob_touching_zero_is_bounce_but_not_negative():
    """WOB = 60 (1 + sin) kN reaches 0 at the troughs: bounce (WOB ≤ 0), negative share 0."""
    t = times(100.0)
    wob = 60.0 * (1.0 + np.sin(2 * np.pi * t / 10.0 - np.pi / 2))  # exactly 0 at t = 0, 10, …
    row = compute_metrics(make_result(t, wob_kn=wob))
    assert row["bit_bounce"] is True
    assert row["wob_negative_fraction"] == pytest.approx(0.0, abs=1e-12)


def test_positive_wob_is_not_bounce():
    t = times(100.0)
    row = compute_metrics(make_result(t, wob_kn=sine(t, 120.0, 100.0, 10.0)))
    assert row["bit_bounce"] is False
    assert row["wob_negative_fraction"] == 0.0
    assert row["valid"] is True


def test_backward_rotation_fraction():
    """Bit 60 + 100 sin(2π t/10) RPM, threshold 1 RPM: below −1 RPM where sin < −0.61, a share
    arccos(0.61)/π = 0.29116 of the time; stuck (below +1) where sin < −0.59."""
    t = times(100.0)
    row = compute_metrics(make_result(t, bit_rpm=sine(t, 60.0, 100.0, 10.0)))
    assert row["backward_rotation_fraction"] == pytest.approx(math.acos(0.61) / math.pi, abs=1e-5)
    assert row["stick_time_fraction"] == pytest.approx(math.acos(0.59) / math.pi, abs=1e-5)


# --------------------------------------------------------------------------- stalled


def test_stalled_run_takes_precedence_over_stick_slip():
    """Bit 30 + 40 sin RPM at a 100-RPM target: mean 30 (ratio 0.3 < 0.5), sticks; regime
    stalled. A stall ratio of 0.2 lifts the flag and the regime is stick-slip again."""
    t = times(100.0)
    x = np.maximum(0.0, sine(t, 30.0, 40.0, 10.0))
    mean = float(np.mean(x))  # 10 whole cycles: the cycle mean is the window mean
    row = compute_metrics(make_result(t, bit_rpm=x))
    assert row["bit_speed_ratio"] == pytest.approx(mean / 100.0, rel=1e-3)
    assert row["stalled"] is True
    assert row["regime"] == "stalled"
    relaxed = compute_metrics(make_result(t, {"metrics.stall_ratio": 0.2}, bit_rpm=x))
    assert relaxed["stalled"] is False
    assert relaxed["regime"] == "stick-slip"


def test_nearly_stopped_bit_with_small_swing_is_stalled_not_smooth():
    """Bit 4 ± 1.5 RPM at 40 RPM target (the false 'safe island' of the issue): severity
    0.375 reads 'oscillating'; ratio 0.1 flags it stalled."""
    t = times(100.0)
    row = compute_metrics(
        make_result(t, {"top_drive.target_rpm": 40.0}, bit_rpm=sine(t, 4.0, 1.5, 10.0))
    )
    assert row["stick_slip_severity"] == pytest.approx(0.375, rel=1e-3)
    assert row["bit_speed_ratio"] == pytest.approx(0.1, rel=1e-3)
    assert row["regime"] == "stalled"


def test_bit_bounce_takes_precedence_over_stalled():
    t = times(100.0)
    row = compute_metrics(
        make_result(t, bit_rpm=np.full_like(t, 10.0), wob_kn=sine(t, 10.0, 50.0, 10.0))
    )
    assert row["stalled"] is True and row["bit_bounce"] is True
    assert row["regime"] == "bit-bounce"


# --------------------------------------------------------------------------- settled


def test_periodic_run_is_settled():
    """A sinusoid of period 10 s over 100 s: 10 cycles, drift ~0, settled and valid."""
    t = times(100.0)
    row = compute_metrics(make_result(t, bit_rpm=sine(t, 100.0, 30.0, 10.0)))
    assert row["cycles_in_window"] == pytest.approx(10.0, rel=1e-3)
    assert row["settle_drift"] == pytest.approx(0.0, abs=1e-4)
    assert row["settled"] is True
    assert row["valid"] is True


def test_stick_slip_cycle_is_settled():
    t = times(100.0)
    row = compute_metrics(make_result(t, bit_rpm=sawtooth_stick_slip(t, 21.97)))
    assert row["cycles_in_window"] == pytest.approx(100.0 / 21.97, rel=1e-3)
    assert row["settled"] is True


@pytest.mark.parametrize(
    "name, signal",
    [
        # amplitude growing 30 → 60 RPM over the window: swing drift ~ 40 % between halves
        ("growing", lambda t: 100.0 + 30.0 * (1 + t / 100.0) * np.sin(2 * np.pi * t / 10.0)),
        # decaying towards smooth rotation with a 60-s time constant
        ("decaying", lambda t: 100.0 + 40.0 * np.exp(-t / 60.0) * np.sin(2 * np.pi * t / 10.0)),
        # too slow: 2.5 cycles of 40 s in the 100-s window
        ("few cycles", lambda t: 100.0 + 30.0 * np.sin(2 * np.pi * t / 40.0)),
        # smooth but the mean still falls 100 → 80 RPM
        ("drifting mean", lambda t: 100.0 - 0.2 * t),
    ],
)
def test_unsettled_runs(name, signal):
    """Runs that have not reached their long-run behaviour are not settled, hence not valid."""
    t = times(100.0)
    row = compute_metrics(make_result(t, bit_rpm=signal(t)))
    assert row["settled"] is False, name
    assert row["valid"] is False, name


def test_few_cycles_gives_cycle_count_and_nan_drift():
    """2.5 cycles: cycles_in_window = 2.5 < 3, settled false; one whole cycle per half."""
    t = times(100.0)
    row = compute_metrics(make_result(t, bit_rpm=sine(t, 100.0, 30.0, 40.0)))
    assert row["cycles_in_window"] == pytest.approx(2.5, rel=1e-3)
    assert row["settled"] is False


def test_smooth_run_is_settled_with_nan_cycles():
    """Constant bit speed: no period, cycles_in_window NaN, settled, valid."""
    t = times(100.0)
    row = compute_metrics(make_result(t))
    assert math.isnan(row["oscillation_period_s"])
    assert math.isnan(row["cycles_in_window"])
    assert row["settled"] is True
    assert row["valid"] is True


def test_min_cycles_and_tolerance_are_parameters():
    """2.5 cycles settle with metrics.min_cycles = 2; a 10 % drift settles with tolerance 0.2."""
    t = times(100.0)
    few = sine(t, 100.0, 30.0, 40.0)
    assert compute_metrics(make_result(t, {"metrics.min_cycles": 2.0}, bit_rpm=few))["settled"]
    drifting = 100.0 - 0.2 * t
    assert compute_metrics(make_result(t, {"metrics.settle_tolerance": 0.2}, bit_rpm=drifting))[
        "settled"
    ]


# --------------------------------------------------------------------------- periods


def test_visible_period_not_the_repeat_period():
    """A 3.2-s swing of 40 RPM beating with a 20-RPM one at 13/48 Hz (the issue's excited run):
    the signal repeats only every 48 s, but the visible oscillation, oscillation_period_s,
    is 3.2 s to 0.5 %."""
    t = times(150.0)
    x = 100.0 + 40.0 * np.sin(2 * np.pi * t / 3.2) + 20.0 * np.sin(2 * np.pi * t * 13 / 48)
    row = compute_metrics(make_result(t, bit_rpm=x))
    assert row["oscillation_period_s"] == pytest.approx(3.2, rel=5e-3)
    assert repeat_error(t, x, 48.0) < 1e-6 < LOCK_THRESHOLD < repeat_error(t, x, 3.2)


def test_smooth_run_has_no_period_even_with_a_ripple():
    """A 5 % ripple (severity 0.05 < 0.2) is smooth: oscillation_period_s NaN."""
    t = times(100.0)
    row = compute_metrics(make_result(t, bit_rpm=sine(t, 100.0, 5.0, 10.0)))
    assert row["regime"] == "smooth"
    assert math.isnan(row["oscillation_period_s"])


# --------------------------------------------------------------------------- locking

OMEGA = 2 * np.pi / 5.0  # excitation period 5 s
EXCITED = {"excitation.amplitude_kn": 25.0, "excitation.frequency_rad_s": OMEGA}


@pytest.mark.parametrize(
    "ratio, expected, n",
    [
        (1.0, "1:1", 1.0),
        (0.5, "1:2", 2.0),
        (1.0 / 3.0, "1:3", 3.0),
        (math.sqrt(2), "unlocked", None),
    ],
)
def test_excitation_locking(ratio, expected, n):
    """Bit speed 100 + 30 sin(r ω t), excitation period 5 s over 100 s: r = 1 repeats every
    excitation period (1:1), r = 1/2 every two (sub-harmonic 1:2), r = 1/3 every three;
    r = √2 never within 8 periods (unlocked, ratio NaN)."""
    t = times(100.0)
    row = compute_metrics(make_result(t, EXCITED, bit_rpm=100 + 30 * np.sin(ratio * OMEGA * t)))
    assert row["excitation_locking"] == expected
    if n is None:
        assert math.isnan(row["locking_ratio"])
    else:
        assert row["locking_ratio"] == n


def test_locking_off_without_excitation():
    t = times(100.0)
    row = compute_metrics(make_result(t, bit_rpm=sine(t, 100.0, 30.0, 5.0)))
    assert row["excitation_locking"] == "off"
    assert math.isnan(row["locking_ratio"])


# --------------------------------------------------------------------------- cycle means


@pytest.mark.parametrize("start_s", [25.0, 31.0, 37.5, 44.0, 50.0])
def test_cycle_mean_is_the_long_run_mean_whatever_the_window_start(start_s):
    """Stick-slip sawtooth of period 21.97 s, stuck 40 %, peak 220 RPM: the long-run mean is
    220 · 0.6 / 2 = 66 RPM. The whole-cycle mean over any window from 25–50 s to 100 s gives
    it to 0.05 %; the plain window mean misses it by percents for most starts."""
    t = times(100.0)
    x = sawtooth_stick_slip(t, 21.97)
    row = compute_metrics(make_result(t, {"metrics.window_start_s": start_s}, bit_rpm=x, rop_m_h=x))
    assert row["bit_rpm_mean"] == pytest.approx(66.0, rel=5e-4)
    assert row["rop_mean_m_h"] == pytest.approx(66.0, rel=5e-4)


@pytest.mark.parametrize("start_s", [300.0, 337.0, 362.5])
def test_unlocked_excited_long_run_mean_is_tapered(start_s):
    """An unlocked excited run, as ``freq_sweep`` at 0.05 rad/s: ROP 17.34 + 3 sin(2π t /
    22.43) (the bit-speed cycle) + 5.8 sin(0.05 t + φ) (slow WOB excitation), windows of
    5.1–5.6 excitation periods to 1000 s. Its long-run mean is 17.34. Over the phases φ
    of the window from 300 s, whole bit-speed cycles keep a fraction of an excitation
    period (off by more than 0.05 m/h at worst); the Blackman–Harris tapered mean is
    within 5e-4 at every phase and start,
    the bit speed's likewise, and the run is settled."""
    from pipeline.metrics.cycles import cycle_mean

    t = times(1000.0)
    cycle = np.sin(2 * np.pi * t / 22.43)
    excited = {"excitation.amplitude_kn": 40.0, "excitation.frequency_rad_s": 0.05}
    overrides = {"metrics.window_start_s": start_s, **excited}
    window = t >= start_s
    tapered, whole = [], []
    for phase in np.linspace(0.0, 2 * np.pi, 8, endpoint=False):
        slow = np.sin(0.05 * t + phase)
        rop, bit = 17.34 + 3.0 * cycle + 5.8 * slow, 100.0 + 80.0 * cycle + 10.0 * slow
        row = compute_metrics(make_result(t, overrides, bit_rpm=bit, rop_m_h=rop))
        assert row["excitation_locking"] == "unlocked" and row["settled"] is True
        assert row["bit_rpm_mean"] == pytest.approx(100.0, abs=5e-3)
        tapered.append(abs(row["rop_mean_m_h"] - 17.34))
        period = row["oscillation_period_s"]
        whole.append(abs(cycle_mean(t[window], rop[window], period) - 17.34))
    assert max(tapered) < 5e-4
    if start_s == 300.0:  # freq_sweep's window; 637.5 s (5.07 periods) happens to be near whole
        assert max(whole) > 0.05
    # Without excitation the same bit-speed cycle keeps the whole-cycle mean.
    plain = compute_metrics(
        make_result(t, {"metrics.window_start_s": start_s}, bit_rpm=100.0 + 80.0 * cycle,
                    rop_m_h=17.34 + 3.0 * cycle)
    )  # fmt: skip
    assert plain["rop_mean_m_h"] == pytest.approx(17.34, abs=1e-4)


def test_unlocked_run_with_few_excitation_periods_is_not_settled():
    """The same run with the window from 700 s: 2.4 excitation periods, too few for a
    tapered mean to pin down the long-run value, so the run is not settled."""
    t = times(1000.0)
    cycle = np.sin(2 * np.pi * t / 22.43)
    bit = 100.0 + 80.0 * cycle + 10.0 * np.sin(0.05 * t + 0.7)
    overrides = {"metrics.window_start_s": 700.0, "excitation.amplitude_kn": 40.0,
                 "excitation.frequency_rad_s": 0.05}  # fmt: skip
    row = compute_metrics(make_result(t, overrides, bit_rpm=bit))
    assert row["excitation_locking"] == "unlocked" and row["settled"] is False


def test_locked_excited_long_run_mean_spans_whole_repeat_periods():
    """Locked 1:2 (the bit speed repeats after two excitation periods of 5 s) with a strong
    swing at the excitation period itself: the long-run mean over the last whole 10-s
    repeat periods of a window starting anywhere is 66 RPM to 1e-6."""
    t = times(101.3)
    x = 66.0 + 30.0 * np.sin(OMEGA * t) + 20.0 * np.sin(0.5 * OMEGA * t + 0.4)
    for start_s in (3.1, 7.7, 12.0):
        overrides = {"metrics.window_start_s": start_s, **EXCITED}
        row = compute_metrics(make_result(t, overrides, bit_rpm=x, rop_m_h=x))
        assert row["excitation_locking"] == "1:2"
        assert row["bit_rpm_mean"] == pytest.approx(66.0, abs=1e-6)
        assert row["rop_mean_m_h"] == pytest.approx(66.0, abs=1e-6)


def test_tapered_weights_sum_to_one_and_vanish_at_the_window_ends():
    from pipeline.metrics.cycles import tapered_weights

    t = np.linspace(10.0, 20.0, 1001)
    weights = tapered_weights(t)
    assert weights.sum() == pytest.approx(1.0) and abs(weights[0]) < 1e-7
    assert np.argmax(weights) == 500
    assert tapered_weights(np.array([1.0, 2.0])).tolist() == [0.5, 0.5]
    assert tapered_weights(np.zeros(0)).size == 0


def test_window_mean_depends_on_the_phase():
    """The same sawtooth over 50–100 s: the window mean is off by more than 2 %."""
    t = times(100.0)
    x = sawtooth_stick_slip(t, 21.97)
    row = compute_metrics(make_result(t, {"metrics.window_start_s": 50.0}, bit_rpm=x))
    assert abs(row["bit_rpm_window_mean"] / 66.0 - 1) > 0.02


# --------------------------------------------------------------------------- MSE


def test_mse_counts_only_energy_delivered_when_the_rock_drives_the_bit():
    """T = 5 kN m at 100 RPM (52.36 kW), ROP 17.3 m/h, WOB +120 kN for the first half of
    every 10 s and −12 000 kN for the second (axial −57.7 kW: the rock drives the bit). Only
    the first halves deliver energy: MSE = ½ (Tω + 120 kN · ROP) / (A · ROP), and the run is
    flagged rock_drives_bit."""
    t = times(100.0)
    rop_m_h = 17.3
    wob = np.where(np.mod(t, 10.0) < 5.0, 120.0, -12000.0)
    result = make_result(
        t,
        tob_knm=np.full_like(t, 5.0),
        wob_kn=wob,
        rop_m_h=np.full_like(t, rop_m_h),
        penetration_m=rop_m_h * t / 3600.0,
    )
    row = compute_metrics(result)
    area = math.pi * 0.2159**2 / 4
    rop_m_s = rop_m_h / 3600
    power_on = 5e3 * 100 * math.pi / 30 + 120e3 * rop_m_s
    w = Window.from_result(result)
    delivered = np.trapezoid(np.where(np.mod(w.t_s, 10.0) < 5.0, power_on, 0.0), w.t_s)
    expected = delivered / (area * rop_m_s * w.duration_s) / 1e6
    assert row["rock_drives_bit"] is True
    assert row["mse_mpa"] == pytest.approx(expected, rel=1e-9)
    assert row["mse_mpa"] == pytest.approx(0.5 * power_on / (area * rop_m_s) / 1e6, rel=2e-3)


# --------------------------------------------------------------------------- windows


def test_default_window_starts_at_30_percent_of_the_run():
    """Without overrides the window starts at 0.3 × duration (30 s of 100 s), or at
    metrics.window_start_s when that is later."""
    t = times(100.0)
    assert compute_metrics(make_result(t, {"metrics.window_start_fraction": 0.3}))[
        "analysis_start_s"
    ] == pytest.approx(30.0)
    later = {"metrics.window_start_fraction": 0.3, "metrics.window_start_s": 45.0}
    assert compute_metrics(make_result(t, later))["analysis_start_s"] == pytest.approx(45.0)


def test_auto_window_starts_where_the_transient_ends():
    """Bit speed growing from 100 RPM into a 10-s limit cycle of ±60 RPM that is reached at
    40 s (linear ramp of the amplitude), periodic after: the auto window starts within a
    period of 40 s, and the run is settled over it."""
    t = times(150.0)
    amplitude = 60.0 * np.minimum(t / 40.0, 1.0)
    x = 100.0 + amplitude * np.sin(2 * np.pi * t / 10.0)
    row = compute_metrics(make_result(t, {"metrics.window": "auto"}, bit_rpm=x))
    assert 40.0 - 1e-6 <= row["analysis_start_s"] <= 50.0 + 1e-6
    assert row["settled"] is True
    fixed = compute_metrics(make_result(t, bit_rpm=x))  # whole run: unsettled
    assert fixed["settled"] is False


def test_auto_window_of_a_run_that_never_settles_fails_the_settled_test():
    """A swing that grows to the end: the auto window is the last block, too few cycles."""
    t = times(100.0)
    x = 100.0 + 30.0 * (1 + t / 50.0) * np.sin(2 * np.pi * t / 10.0)
    row = compute_metrics(make_result(t, {"metrics.window": "auto"}, bit_rpm=x))
    assert row["analysis_start_s"] >= 80.0
    assert row["settled"] is False


def test_a_slow_trend_has_no_visible_period():
    """A bit speed creeping up as 100 (1 − e^(−t/150)) over 100 s (a slow controller) has its
    spectral power at the lowest frequencies: no oscillation, period NaN; it is not smooth
    (severity ≥ 0.2), so without cycles it cannot be settled."""
    from pipeline.metrics import visible_period_s

    t = times(100.0)
    x = 100.0 * (1.0 - np.exp(-t / 150.0)) + 20.0
    assert math.isnan(visible_period_s(x, 0.01))
    row = compute_metrics(make_result(t, bit_rpm=x))
    assert math.isnan(row["oscillation_period_s"])
    assert row["settled"] is False
