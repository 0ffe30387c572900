"""Unilateral bit–rock contact (``bit.contact = "unilateral"``): lift-off, flight and impacts.

Invariants first: energy through lift-offs and impacts, the loss per impact, the axial
momentum over a flight, then agreement with the locked model while the bit stays on
the rock, convergence of the event times, and the signs every unilateral run keeps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.metrics.contact import BOUNCE_REGIME_SHARE
from pipeline.metrics.registry import compute_metrics
from pipeline.model.contact import REST_SPEED_M_S, impact_energy_loss_j
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import build_params
from pipeline.model.result import LIFT_OFF, TOUCH_DOWN
from pipeline.model.simulate import simulate

#: No friction (T_bit ≡ 0 and no cutting), no control, no excitation, no damping.
CONSERVATIVE = {f"rock.{name}": 0.0 for name in ("a1_m_s", "a2_m_n_s", "a3_m_rad", "a4_n_rad")}
CONSERVATIVE |= {"rock.a5_n_m": 0.0, "top_drive.kp": 0.0, "top_drive.ki": 0.0}
CONSERVATIVE |= {"top_drive.kd": 0.0, "excitation.amplitude_kn": 0.0, "bit.contact": "unilateral"}
TIGHT = {"simulation.rtol": 1e-10, "simulation.atol": 1e-12}
#: Excitation near the first axial mode: the bit bounces within a few seconds.
BOUNCING = {
    "bit.contact": "unilateral",
    "excitation.amplitude_kn": 40.0,
    "excitation.frequency_rad_s": 1.7,
    "simulation.duration_s": 20.0,
}
METHODS = ("DOP853", "fast-rk", "fast-rosenbrock", "fast-ros34pw2")


def _lifted_start(ode: DrillStringODE, speed_m_s: float = 1.0) -> np.ndarray:
    """The static configuration with the whole string moving up at ``speed_m_s`` while the
    bit is at rest on the rock: the last element stretches and the bit is pulled off."""
    y0 = ode.initial_state()
    y0[ode.layout.axial_rate] = -speed_m_s
    return y0


def _run_to(params_overrides: dict, t_end: float, y0: np.ndarray | None = None):
    """A run whose final state is at ``t_end`` exactly (one output step)."""
    params = build_params(
        {**params_overrides, "simulation.duration_s": t_end, "simulation.output_dt_s": t_end}
    )
    result = simulate(params, initial_state=y0)
    assert result.final_state is not None
    return result


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.slow
def test_energy_is_conserved_through_flights_and_elastic_impacts(method: str) -> None:
    """ζ = 0, no friction, no control, e = 1: from a start that pulls the bit off the rock,
    E = ½u̇ᵀMu̇ + ½uᵀKu − WOB·u_b (full axial block) + torsion stays constant through every
    lift-off and impact (rtol 1e-7 at rtol 1e-10; several impacts in 12 s)."""
    overrides = {**CONSERVATIVE, **TIGHT, "bit.restitution": 1.0, "simulation.method": method}
    ode = DrillStringODE(build_params(overrides))
    y0 = _lifted_start(ode)
    result = _run_to(overrides, 12.0, y0)
    kinds = result.contact_events[:, 1]
    assert np.sum(kinds == TOUCH_DOWN) >= 2 and np.sum(kinds == LIFT_OFF) >= 1
    assert ode.energy_j(result.final_state) == pytest.approx(ode.energy_j(y0), rel=1e-7)


@pytest.mark.parametrize("restitution", [0.0, 0.5])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.slow
def test_energy_lost_at_each_impact(method: str, restitution: float) -> None:
    """Same system with e < 1: energy is conserved in flight and on bottom and each impact
    removes ½ P² (e_bᵀM⁻¹e_b)(1 − e)/(1 + e), P its logged impulse, so the final energy is
    the initial one minus the sum (rtol 1e-7 of the loss). P itself is −(1 + e) u̇_b⁻ times
    the bit's effective mass 1/(e_bᵀM⁻¹e_b)."""
    overrides = {
        **CONSERVATIVE,
        **TIGHT,
        "bit.restitution": restitution,
        "simulation.method": method,
    }
    ode = DrillStringODE(build_params(overrides))
    y0 = _lifted_start(ode)
    result = _run_to(overrides, 12.0, y0)
    events = result.contact_events
    impacts = events[events[:, 1] == TOUCH_DOWN]
    assert impacts.shape[0] >= 2
    compliance = float(ode.impact_response()[-1])
    e = np.where(restitution * impacts[:, 2] >= REST_SPEED_M_S, restitution, 0.0)
    np.testing.assert_allclose(impacts[:, 3], -(1 + e) * impacts[:, 2] / compliance, rtol=1e-12)
    lost = sum(
        impact_energy_loss_j(p, compliance, ek) for p, ek in zip(impacts[:, 3], e, strict=True)
    )
    assert lost > 0.0
    drop = ode.energy_j(y0) - ode.energy_j(result.final_state)
    assert drop == pytest.approx(lost, rel=1e-7)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.slow
def test_momentum_change_over_a_flight_is_the_external_impulse(method: str) -> None:
    """In flight, with ζ = 0 and k_d = 0, the total axial momentum 1ᵀM u̇ (bit included)
    changes only by the impulse of gravity and hook load, ∫ (W − F_hook) dt =
    WOB·Δt + (A/ω)(cos ωt₂ − cos ωt₁) (the string's stiffness is internal, 1ᵀK = 0).
    Checked between 1 ms after the first lift-off and 1 ms before the next touch-down."""
    overrides = {**BOUNCING, **TIGHT, "simulation.method": method}
    events = simulate(build_params(overrides)).contact_events
    first = int(np.nonzero(events[:, 1] == LIFT_OFF)[0][0])
    assert events[first + 1, 1] == TOUCH_DOWN
    t1, t2 = events[first, 0] + 1e-3, events[first + 1, 0] - 1e-3
    ode = DrillStringODE(build_params(overrides))
    lay, mass = ode.layout, ode.assembly.axial_full.mass

    def momentum(t: float) -> float:
        y = _run_to(overrides, t).final_state
        rates = np.r_[y[lay.axial_rate], y[lay.bit_axial_rate]]
        return float(np.sum(mass.matvec(rates)))

    amplitude, omega = 40e3, 1.7
    impulse = ode.params.rock.wob_n * (t2 - t1) + amplitude / omega * (
        math.cos(omega * t2) - math.cos(omega * t1)
    )
    assert momentum(t2) - momentum(t1) == pytest.approx(impulse, rel=1e-6)


@pytest.mark.parametrize("experiment", [1, 2, 3])
@pytest.mark.slow
def test_unilateral_equals_locked_while_the_bit_stays_on_the_rock(experiment: int) -> None:
    """The reference study's experiments keep WOB > 0: under unilateral contact no event
    happens and every history equals the locked model's to the solver's tolerance
    (1e-4 of each history's range at rtol 1e-6 on the fast path, DOP853 at rtol 1e-9)."""
    settings = {
        1: {},
        2: {"excitation.amplitude_kn": 25.0, "excitation.frequency_rad_s": 0.9},
        3: {
            "excitation.amplitude_kn": 25.0,
            "excitation.frequency_rad_s": 0.9,
            "top_drive.kd": 1e4,
        },
    }[experiment]
    for extra in ({}, {"simulation.method": "DOP853", "simulation.rtol": 1e-9}):
        locked = simulate(build_params({**settings, **extra, "simulation.duration_s": 60.0}))
        free = simulate(
            build_params(
                {**settings, **extra, "simulation.duration_s": 60.0, "bit.contact": "unilateral"}
            )
        )
        assert locked.timeseries["wob_kn"].min() > 0.0
        assert free.contact_events.shape[0] == 0
        for name, history in locked.timeseries.items():
            scale = max(float(np.ptp(history)), 1e-12)
            np.testing.assert_allclose(free.timeseries[name], history, atol=1e-4 * scale, rtol=0)


@pytest.mark.slow
def test_event_times_converge_as_the_tolerance_tightens() -> None:
    """The first six event times of a bouncing run on the fast path approach DOP853's at
    rtol 1e-11: the error falls with the tolerance and is below 1e-6 s at rtol 1e-9."""
    reference = simulate(
        build_params(
            {
                **BOUNCING,
                "simulation.method": "DOP853",
                "simulation.rtol": 1e-11,
                "simulation.atol": 1e-13,
            }
        )
    ).contact_events[:6, 0]
    errors = []
    for rtol in (1e-5, 1e-7, 1e-9):
        run = simulate(
            build_params({**BOUNCING, "simulation.rtol": rtol, "simulation.atol": rtol * 1e-2})
        )
        errors.append(float(np.max(np.abs(run.contact_events[:6, 0] - reference))))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-6


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.slow
def test_wob_never_negative_and_penetration_never_decreases(method: str) -> None:
    """A strongly bouncing run (40 kN near the first axial mode): WOB ≥ 0 and torque on
    bit and ROP are 0 whenever the bit is off bottom, the lift is ≥ 0 and non-zero only
    there, penetration never decreases (to the solver's tolerance: where the ROP law clips
    to 0 on bottom the interpolant of a step may dip by ~1e-8 m; flat in flight to
    round-off; DOP853 at the reference tolerance, its coarse-tolerance interpolant
    overshooting by microns at that kink),
    and the run bounces many times."""
    reference = {"simulation.rtol": 1e-9, "simulation.atol": 1e-11} if method == "DOP853" else {}
    result = simulate(build_params({**BOUNCING, **reference, "simulation.method": method}))
    ts = result.timeseries
    assert np.all(ts["wob_kn"] >= 0.0)
    step = np.diff(ts["penetration_m"])
    assert np.all(step >= -1e-7)  # 0.1 µm
    lifted = ts["bit_lift_mm"] > 0.0
    assert np.all(np.abs(step[lifted[:-1] & lifted[1:]]) <= 1e-15)  # no cutting in flight
    assert lifted.sum() > 100 and np.all(ts["bit_lift_mm"] >= 0.0)
    assert np.all(ts["wob_kn"][lifted] == 0.0) and np.all(ts["rop_m_h"][lifted] == 0.0)
    assert np.all(ts["tob_knm"][lifted] == 0.0)
    assert np.sum(result.contact_events[:, 1] == TOUCH_DOWN) >= 5


def test_bounce_metrics_and_flags() -> None:
    """Bouncing run: bit_bounce, still valid-eligible (bit_bounce does not void it under
    unilateral), off-bottom share from the event times (equal to the sampled share to
    an output step per flight), regime bit-bounce above BOUNCE_REGIME_SHARE, and the
    impact metrics from the logged touch-downs in the window."""
    params = build_params({**BOUNCING, "simulation.duration_s": 40.0})
    result = simulate(params)
    row = compute_metrics(result)
    assert row["bit_bounce"] is True
    assert row["off_bottom_fraction"] > BOUNCE_REGIME_SHARE
    assert row["regime"] == "bit-bounce"
    start = row["analysis_start_s"]
    ts = result.timeseries
    inside = ts["t_s"] >= start - 1e-9
    sampled_share = float(np.mean(ts["bit_lift_mm"][inside] > 0.0))
    events = result.contact_events
    impacts = events[(events[:, 1] == TOUCH_DOWN) & (events[:, 0] >= start)]
    assert row["off_bottom_fraction"] == pytest.approx(sampled_share, abs=0.01)
    assert row["impact_count"] == impacts.shape[0]
    assert row["impact_speed_max_m_s"] == pytest.approx(float(impacts[:, 2].max()))
    assert row["bit_lift_max_mm"] == pytest.approx(float(ts["bit_lift_mm"][inside].max()))
    locked = compute_metrics(simulate(params.with_overrides({"bit.contact": "locked"})))
    assert locked["bit_bounce"] is True and locked["valid"] is False
    assert locked["off_bottom_fraction"] == 0.0 and locked["impact_count"] == 0.0


def test_restitution_must_be_between_zero_and_one() -> None:
    """`bit.restitution` outside [0, 1] and an unknown `bit.contact` are errors naming the key."""
    from pipeline.errors import ParameterError

    with pytest.raises(ParameterError, match="bit.restitution"):
        build_params({"bit.restitution": 1.5})
    with pytest.raises(ParameterError, match="bit.contact.*locked, unilateral"):
        build_params({"bit.contact": "sticky"})


def _hop_result(flight_s: float, restitution: float = 0.0):
    """A steady 100-s run (100 RPM, 120 kN) with one logged flight from 60 s on, the WOB 0
    and the lift 1 mm at the samples inside it; the window is the last 70 s."""
    from pipeline.model.result import TIMESERIES_NAMES as NAMES
    from pipeline.model.result import SimulationResult

    t = np.arange(0.0, 100.0 + 1e-9, 0.01)
    params = build_params(
        {
            "bit.contact": "unilateral",
            "bit.restitution": restitution,
            "metrics.window_start_s": 30.0,
        }
    )
    series = {name: np.zeros_like(t) for name in NAMES}
    series.update(t_s=t, bit_rpm=np.full_like(t, 100.0), top_rpm=np.full_like(t, 100.0))
    flying = (t > 60.0) & (t < 60.0 + flight_s)
    series["wob_kn"] = np.where(flying, 0.0, 120.0)
    series["bit_lift_mm"] = np.where(flying, 1.0, 0.0)
    events = np.array([[60.0, LIFT_OFF, 0.0, 0.0], [60.0 + flight_s, TOUCH_DOWN, 0.2, -1e3]])
    return SimulationResult(params=params, timeseries=series, contact_events=events)


@pytest.mark.parametrize(
    ("flight_s", "regime"), [(0.35, "smooth"), (0.71, "bit-bounce"), (5.0, "bit-bounce")]
)
def test_regime_bit_bounce_above_one_percent_off_bottom(flight_s: float, regime: str) -> None:
    """A 70-s window with one flight of 0.35 s (0.5 % off bottom) keeps its drilling regime
    (smooth) and stays valid while bit_bounce says the bit left the rock; 0.71 s (1.01 %)
    and 5 s (7.1 %) are bit-bounce. One impact at 0.2 m/s, lift 1 mm."""
    row = compute_metrics(_hop_result(flight_s))
    assert row["off_bottom_fraction"] == pytest.approx(flight_s / 70.0, rel=1e-9)
    assert row["bit_bounce"] is True and row["valid"] is True
    assert row["regime"] == regime
    assert (row["impact_count"], row["impact_speed_max_m_s"], row["bit_lift_max_mm"]) == (
        1.0,
        0.2,
        1.0,
    )


def test_a_rebound_at_the_end_of_the_run_counts_as_off_bottom() -> None:
    """With e = 0.5 the last touch-down at 0.2 m/s rebounds (0.1 m/s ≥ 1 mm/s) and no event
    follows: the bit is in flight from 60 s to the end of the run, 40 s of the 70-s window."""
    row = compute_metrics(_hop_result(0.5, restitution=0.5))
    assert row["off_bottom_fraction"] == pytest.approx(40.0 / 70.0, rel=1e-9)


def test_report_hatches_bit_bounce_only_for_a_held_bit() -> None:
    """Maps hatch a bounced run as not valid only when its bit is locked; the findings count
    bit bounce among the reasons for invalid runs only for locked runs too."""
    import pandas as pd

    from pipeline.report.data.map_grid import doubts_of
    from pipeline.report.words.findings import _flag_count, _locked

    rows = pd.DataFrame(
        {
            "bit.contact": ["locked", "unilateral", "unilateral"],
            "bit_bounce": [True, True, False],
            "settled": [True, True, False],
            "stalled": [False, False, False],
        }
    )
    got = doubts_of(rows)
    assert got[0] == 0 and np.isnan(got[1]) and got[2] == 1
    assert _flag_count(_locked(rows), "bit_bounce", True) == 1
