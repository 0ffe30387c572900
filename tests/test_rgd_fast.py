"""The compiled RGD path (``bit.law = rgd`` on ``simulation.method = default``).

Its rock surface against the reference's :class:`~pipeline.model.rgd.RockSurface` on
the same knots; the accuracy gate against scipy's Radau (the reference path) at a
steady drilling point and at a stick-slip point, metric by metric as the Tucker–Wang
gate (tests/test_fast_accuracy.py) and history by history; the convergence order in the
tolerance at a stick-slip point; the knot buffer's growth. The closed form of steady
drilling on both paths: tests/test_rgd.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.metrics.registry import compute_metrics
from pipeline.model.fast import layout as lo
from pipeline.model.fast import rgd_surface
from pipeline.model.parameters import build_params
from pipeline.model.rgd import RockSurface
from pipeline.model.simulate import simulate

#: The reference string under RGD at its default WOB: the bit sticks within 3 s.
STICK_SLIP = {"bit.law": "rgd", "simulation.duration_s": 3.0, "simulation.output_dt_s": 0.01}

#: A stiff, well damped short string under prescribed rotation and feed, started 40 RPM
#: below its target: it settles into steady drilling (its UTR in the window below 0.001).
STEADY = {
    "bit.law": "rgd",
    "top_drive.controller": "prescribed",
    "top_drive.axial": "feed",
    "string.length_m": 200.0,
    "string.n_elements": 4,
    "string.damping_model": "stiffness",
    "string.damping_ratio": 0.6,
    "simulation.initial_rpm": 60.0,
    "simulation.duration_s": 5.0,
    "simulation.output_dt_s": 0.01,
    "metrics.window_start_s": 3.0,
}

#: The reference path at the gate's tolerance (as the Tucker–Wang gate's references).
RADAU_REFERENCE = {"simulation.method": "Radau", "simulation.rtol": 1e-8, "simulation.atol": 1e-10}


def _trajectory_surface() -> tuple[RockSurface, np.ndarray]:
    """A reference surface recorded along a bit that turns, stops, backs off and lifts: its
    knots mix cut and uncut passes, so lookups go back several passes."""
    blades, depth0 = 4, 2e-3
    t = np.linspace(0.0, 6.0, 700)
    angle = 12.0 * t + 3.0 * np.sin(2.1 * t)  # never backwards here …
    rate = 12.0 + 6.3 * np.cos(2.1 * t)
    acceleration = -13.23 * np.sin(2.1 * t)
    position = 1e-3 * t + 4e-4 * np.sin(5.3 * t)  # … but the bit rises and falls
    velocity = 1e-3 + 2.12e-3 * np.cos(5.3 * t)
    axial_acceleration = -1.1236e-2 * np.sin(5.3 * t)
    rows = np.c_[t, angle, rate, acceleration, position, velocity, axial_acceleration]
    surface = RockSurface(blades, tuple(rows[0]), depth0)
    for row in rows[1:]:
        surface.record(*row)
    return surface, surface.knots()


def test_compiled_surface_is_the_reference_surface() -> None:
    """On the knots of a trajectory with uncut passes, the compiled surface (galloping
    search, no recursion) gives the reference's height at every angle to round-off, and
    its slope is the derivative of that height (central differences)."""
    surface, knots = _trajectory_surface()
    assert 0.1 < 1.0 - knots[:, 7].mean() < 0.9  # both kinds of knot
    spacing, slope0 = surface.spacing, 2e-3 / (2.0 * math.pi)
    angles = np.linspace(knots[0, 1] - 1.0, knots[-1, 1] + 0.5, 2001)
    for psi in angles:
        got, _ = rgd_surface.surface_height(knots, knots.shape[0], psi, spacing, slope0)
        assert got == pytest.approx(surface.height(psi), abs=1e-15), psi
    step = 1e-6
    for psi in angles[100:1900:50]:
        _, slope = rgd_surface.surface_height(knots, knots.shape[0], psi, spacing, slope0)
        above = rgd_surface.surface_height(knots, knots.shape[0], psi + step, spacing, slope0)
        below = rgd_surface.surface_height(knots, knots.shape[0], psi - step, spacing, slope0)
        assert slope == pytest.approx((above[0] - below[0]) / (2 * step), rel=1e-4, abs=1e-9)


def _gate(params_settings: dict[str, object]) -> tuple[dict[str, object], dict[str, object]]:
    """Both paths' metrics (the compiled one at its default tolerances, rtol 1e-6, atol
    1e-8), after checking which path ran and that every history is within 1e-3 of its
    scale (range or largest value) of the reference's."""
    params = build_params(params_settings)
    fast = simulate(params)
    ref = simulate(params.with_overrides(RADAU_REFERENCE))
    assert fast.method == "fast-rosenbrock" and ref.method == "Radau"
    for name, want in ref.timeseries.items():
        got = fast.timeseries[name]
        scale = max(float(np.ptp(want)), float(np.max(np.abs(want))), 1e-12)
        assert np.max(np.abs(got - want)) <= 1e-3 * scale, name
    return compute_metrics(fast), compute_metrics(ref)


def _assert_metric_gate(fast: dict[str, object], ref: dict[str, object], target_rpm: float) -> None:
    """The Tucker–Wang gate's limits, and the RGD metrics' within the same shares."""
    rop_fast, rop_ref = float(fast["rop_mean_m_h"]), float(ref["rop_mean_m_h"])  # type: ignore[arg-type]
    assert abs(rop_fast - rop_ref) <= 1e-3 * rop_ref, (rop_fast, rop_ref)
    for name in ("bit_rpm_max", "bit_rpm_min"):
        got, want = float(fast[name]), float(ref[name])  # type: ignore[arg-type]
        assert abs(got - want) <= 5e-3 * target_rpm, (name, got, want)
    got, want = float(fast["depth_of_cut_mm"]), float(ref["depth_of_cut_mm"])  # type: ignore[arg-type]
    assert abs(got - want) <= 1e-3 * want, (got, want)
    assert abs(float(fast["utr"]) - float(ref["utr"])) <= 5e-3  # type: ignore[arg-type]
    period_fast, period_ref = (
        float(fast["oscillation_period_s"]),
        float(ref["oscillation_period_s"]),
    )  # type: ignore[arg-type]
    if math.isnan(period_ref):
        assert math.isnan(period_fast)
    else:
        assert abs(period_fast - period_ref) <= 1e-2 * period_ref


@pytest.mark.slow
def test_gate_at_a_steady_drilling_point() -> None:
    """From 40 RPM below its target to steady drilling: every history within 1e-3 of its
    scale of Radau's at rtol 1e-8, the metrics within the Tucker–Wang gate, and in the
    window the closed form, depth of cut per revolution 2πV/Ω, to the 1e-3 the transient
    leaves (measured 4e-4; started in the steady state both paths hold it to their
    tolerance: tests/test_rgd.py)."""
    fast, ref = _gate(STEADY)
    params = build_params(STEADY)
    drive = params.top_drive
    _assert_metric_gate(fast, ref, drive.target_rpm)
    assert float(fast["utr"]) < 0.01  # type: ignore[arg-type]
    d_mm = 2 * math.pi * drive.feed_rate_m_s / drive.target_rad_s * 1e3
    assert float(fast["depth_of_cut_mm"]) == pytest.approx(d_mm, rel=1e-3)  # type: ignore[arg-type]


@pytest.mark.slow
def test_gate_at_a_stick_slip_point() -> None:
    """The reference string under RGD through its first stick-slip cycles (10 s, window from
    3 s): histories within 1e-3 of their scales of Radau's at rtol 1e-8 (measured: 1.4e-4,
    the ROP; over the first 3 s, both at rtol 1e-8, the bit speeds agree to 5e-8 RPM), the
    metrics within the Tucker–Wang gate, and the bit stuck (UTR ≥ 0.95) on both."""
    settings = {**STICK_SLIP, "simulation.duration_s": 10.0, "metrics.window_start_s": 3.0}
    fast, ref = _gate(settings)
    _assert_metric_gate(fast, ref, build_params(settings).top_drive.target_rpm)
    assert float(fast["utr"]) >= 0.95 and float(ref["utr"]) >= 0.95  # type: ignore[arg-type]


def _stick_slip_bit_rpm(tol: float, method: str) -> np.ndarray:
    settings = {
        **STICK_SLIP,
        "simulation.method": method,
        "simulation.rtol": tol,
        "simulation.atol": tol * 1e-2,
    }
    return simulate(build_params(settings)).timeseries["bit_rpm"]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("method", "low", "high"), [("fast-rosenbrock", 0.9, 1.35), ("fast-ros34pw2", 0.75, 1.15)]
)
def test_the_compiled_path_converges_at_its_order_in_the_tolerance(
    method: str, low: float, high: float
) -> None:
    """At a stick-slip point (the bit stops within its 3 s) the RMS error of the bit-speed
    history against a run at rtol 1e-11 falls like tol^(p/(q+1)), p the method's order and
    q its error estimate's: tol^1 for RODAS4 (4, 3) and ROS34PW2 (3, 2), each halving of
    the tolerance halving the error. Measured over four halvings from 1e-4: slope 1.12
    for RODAS4 (ratios 2.6, 2.2, 2.0, 2.0), 0.94 for ROS34PW2 (1.9, 1.8, 2.0, 1.9); a
    surface interpolated below the integrator's order (linear in angle: error ∝ h²)
    would give about 1/2."""
    reference = _stick_slip_bit_rpm(1e-11, method)
    assert reference.min() < 1.0  # it sticks
    tols = np.array([1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6])
    errors = [np.sqrt(np.mean((_stick_slip_bit_rpm(t, method) - reference) ** 2)) for t in tols]
    slope = np.polyfit(np.log(tols), np.log(errors), 1)[0]
    assert low < slope < high, (errors, slope)


def test_the_knot_buffer_grows_without_changing_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """A knot buffer started at 16 rows, doubled each time the kernel finds it full, gives
    the run of the default buffer bit for bit."""
    params = build_params({**STICK_SLIP, "simulation.duration_s": 1.0})
    default = simulate(params)
    monkeypatch.setattr(lo, "KNOTS_START", 16)
    small = simulate(params)
    assert default.n_steps > 64
    for name, values in default.timeseries.items():
        assert np.array_equal(values, small.timeseries[name]), name


def test_the_explicit_method_fails_a_run_it_is_given_anyway() -> None:
    """``fast-rk`` named past the parameter check (``simulate_rgd`` called directly) ends
    the run as failed, saying why, rather than crawling through stiff steps."""
    from pipeline.model.fast import simulate_rgd

    result = simulate_rgd(
        build_params({**STICK_SLIP, "simulation.duration_s": 0.1}), method="fast-rk"
    )
    assert result.status == "failed" and "stiff" in result.message


def test_a_wall_clock_limit_stops_the_run_keeping_its_histories() -> None:
    """``time_limit_s`` on the compiled RGD path, as on the Tucker–Wang one: a 1 000-s run
    given 0.2 s fails saying so, within about a compiled call (0.25 s) of its limit, with
    the histories sampled until then."""
    params = build_params({"bit.law": "rgd", "simulation.duration_s": 1000.0})
    result = simulate(params, throw=False, time_limit_s=0.2)
    assert result.status == "failed" and "wall-time limit" in result.message, result.message
    assert result.wall_time_s < 2.0
    t = result.timeseries["t_s"]
    assert 0 < t.size and t[-1] < 1000.0
    assert np.all(np.diff(t) > 0)


@pytest.mark.parametrize(
    "case",
    [
        {"string.n_elements": 1, "top_drive.controller": "prescribed", "top_drive.axial": "feed"},
        {"string.n_elements": 2, "top_drive.axial": "feed"},
        {"string.n_elements": 3, "top_drive.controller": "prescribed"},
        {"excitation.amplitude_kn": 25.0, "excitation.frequency_rad_s": 3.0, "top_drive.kd": 1e4},
    ],
    ids=["1 element, prescribed and feed", "feed", "prescribed", "axial excitation"],
)
def test_every_top_boundary_agrees_with_the_reference_path(case: dict[str, object]) -> None:
    """Both paths at rtol 1e-8 for 2 s: a held top row (rotation, feed, both, on one
    element), the PI top with an axial excitation and velocity feedback (the time
    derivative of the Rosenbrock stages): every history within 1e-5 of its scale of
    Radau's (measured ≤ 4e-7)."""
    settings = {
        "bit.law": "rgd",
        "simulation.duration_s": 2.0,
        "simulation.rtol": 1e-8,
        "simulation.atol": 1e-10,
        **case,
    }
    params = build_params(settings)
    fast = simulate(params)
    ref = simulate(params.with_overrides({"simulation.method": "Radau"}))
    assert fast.method == "fast-rosenbrock"
    for name, want in ref.timeseries.items():
        scale = max(float(np.ptp(want)), float(np.max(np.abs(want))), 1e-12)
        assert np.max(np.abs(fast.timeseries[name] - want)) <= 1e-5 * scale, name
