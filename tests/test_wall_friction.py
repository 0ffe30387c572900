"""Well path, soft-string wall friction and rotating off bottom (docs/model.md, wall friction)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.errors import ParameterError
from pipeline.model.assembly import assemble
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate
from pipeline.model.stability import analyze, steady_drilling_state, torsional_system
from pipeline.model.wall_friction import (
    friction_coefficient,
    friction_law,
    friction_law_derivatives,
    friction_law_derivatives_scalar,
    friction_law_scalar,
)
from pipeline.model.well_path import (
    build_and_hold,
    minimum_curvature,
    normal_force_per_length,
    path_at,
)

MU_S, MU_K, V_S, V_ST = 0.3, 0.2, 0.01, 0.05

#: A straight hole inclined 30° from the surface down (the build is 1 mm long).
STRAIGHT_30 = {
    "well.kickoff_depth_m": 0.0,
    "well.build_rate_deg_30m": 1e6,
    "well.hold_inclination_deg": 30.0,
    "well.friction_static": MU_S,
    "well.friction_kinetic": MU_K,
}
OFF_BOTTOM = {**STRAIGHT_30, "bit.on_bottom": False, "string.n_elements": 20}


# ------------------------------------------------------------------ well path
def test_minimum_curvature_against_a_hand_computed_station_pair():
    """Two stations 1000 m apart, (0°, 0°) to (30°, 45°): one circular arc.

    Exact answer (by hand): dogleg β = 30° (cos β = cos 30°), ratio factor
    RF = (2/β) tan(β/2) = 1.0234890; ΔTVD = 500 (1 + cos 30°) RF = 954.9297 m,
    Δnorth = Δeast = 500 sin 30° cos 45° RF = 180.9293 m; and the chord of an arc of
    length 1000 m turning β is 2 (1000/β) sin(β/2) = 988.6159 m.
    """
    pos = minimum_curvature([0.0, 1000.0], [0.0, 30.0], [0.0, 45.0])
    np.testing.assert_allclose(pos[1], [180.9293, 180.9293, 954.9297], atol=1e-3)
    assert np.linalg.norm(pos[1]) == pytest.approx(988.6159, abs=1e-3)


def test_a_build_section_has_inclination_linear_in_measured_depth():
    """Minimum curvature at constant azimuth: θ grows linearly, θ' is the build rate.

    Exact answer: kick-off 500 m, 3°/30 m to 60° (end of build 1100 m): θ(800 m) = 30°,
    θ' = 0.1°/m inside the build, 0 above and below, α' = 0.
    """
    stations = build_and_hold(500.0, 3.0, 60.0, azimuth_deg=20.0)
    pts = path_at(stations, np.array([100.0, 500.0, 800.0, 1099.0, 1500.0]))
    np.testing.assert_allclose(np.degrees(pts.inclination_rad), [0, 0, 30, 59.9, 60], atol=1e-9)
    rate = math.radians(0.1)
    np.testing.assert_allclose(pts.inclination_rate_rad_m, [0, rate, rate, rate, 0], atol=1e-12)
    np.testing.assert_allclose(pts.azimuth_rate_rad_m, 0.0, atol=1e-12)


def test_a_turn_at_constant_inclination_has_the_dogleg_rate_as_azimuth_rate_times_sin():
    """A 90° hole turning in azimuth from 0° to 90° over 300 m (a horizontal circle).

    Exact answer: θ = 90° throughout, α linear in measured depth, α' sin θ = (π/2)/300 per m.
    """
    pts = path_at(np.array([[0.0, 90.0, 0.0], [300.0, 90.0, 90.0]]), np.array([75.0, 150.0]))
    np.testing.assert_allclose(np.degrees(pts.inclination_rad), 90.0, atol=1e-9)
    np.testing.assert_allclose(np.degrees(pts.azimuth_rad), [22.5, 45.0], atol=1e-9)
    np.testing.assert_allclose(pts.azimuth_rate_rad_m, math.pi / 2 / 300.0, rtol=1e-9)


def test_normal_force_in_a_build_section_is_johancsiks():
    """The assembly's nodal normal forces against Johancsik's element form
    ``ΔF_n = sqrt((F_t Δα sin θ̄)² + (F_t Δθ + W sin θ̄)²)`` (W = w Δs), Δθ counted from an
    element's lower to its upper end (negative in a build), over a 3000 m string that
    builds at 2°/30 m from 600 m to 40° and holds.

    Exact answer: with F_t the tension at the element's middle the sums agree to round-off
    in θ̄ (1e-4); Johancsik take the lower end's tension, which differs by ``w cos θ Δs``
    (1.3 % at 30-m elements); and the tension wins in the build, the pipe lies high there.
    """
    p = build_params(
        {
            "well.kickoff_depth_m": 600.0,
            "well.build_rate_deg_30m": 2.0,
            "well.hold_inclination_deg": 40.0,
            "well.friction_static": 0.3,
            "well.friction_kinetic": 0.3,
            "string.n_elements": 100,
        }
    )
    a = assemble(p)
    depth, tension = a.node_depth_m, a.static_tension_n
    theta = path_at(build_and_hold(600.0, 2.0, 40.0), depth).inclination_rad
    weight = a.element_buoyed_weight_n_m * np.diff(depth)
    d_theta = theta[:-1] - theta[1:]  # lower end to upper end: negative in a build
    mean_theta = 0.5 * (theta[:-1] + theta[1:])
    middle = 0.5 * (tension[:-1] + tension[1:])

    def johancsik(f_t):
        return np.sum(np.abs(f_t * d_theta + weight * np.sin(mean_theta)))

    assert np.sum(a.wall_normal_n) == pytest.approx(johancsik(middle), rel=1e-4)
    assert np.sum(a.wall_normal_n) == pytest.approx(johancsik(tension[1:]), rel=0.02)
    build = d_theta < 0
    assert np.all(-middle[build] * d_theta[build] > weight[build] * np.sin(mean_theta[build]))
    single = normal_force_per_length(1.0, 2.0, 0.5, 0.1, 0.3)
    assert float(single) == pytest.approx(math.hypot(math.sin(0.5) - 0.2, 0.6 * math.sin(0.5)))


def test_inclination_loads_the_bar_with_the_axial_weight_only():
    """Straight hole at 30°: hook load and tension carry ``w cos θ`` per metre.

    Exact answer: hook load = (ρ A g L + M_bit g) cos 30° − WOB; tension at the top the same.
    """
    vertical = assemble(build_params())
    inclined = assemble(build_params(STRAIGHT_30))
    c = math.cos(math.radians(30.0))
    wob = build_params().rock.wob_n
    assert inclined.static_hook_load_n == pytest.approx(c * vertical.suspended_weight_n - wob)
    assert inclined.static_tension_n[0] == pytest.approx(inclined.static_hook_load_n)
    np.testing.assert_allclose(vertical.static_tension_n[0], vertical.static_hook_load_n)


# ------------------------------------------------------------- friction law
def test_resting_pipe_holds_up_to_the_static_coefficient():
    """The regularized law peaks at exactly μ_s (at v = v_s), tends to μ_k, and is C¹.

    Exact answer: max μ(v) = μ_s at v_s; μ(10 m/s) = μ_k to 1e-12; dμ/dv continuous at v_s.
    """
    v = np.linspace(0.0, 1.0, 100_001)
    mu, per_speed, slope = friction_coefficient(v, MU_S, MU_K, V_S, V_ST)
    assert mu.max() == pytest.approx(MU_S, abs=1e-12)
    assert v[np.argmax(mu)] == pytest.approx(V_S, abs=1e-5)
    assert float(friction_coefficient(10.0, MU_S, MU_K, V_S, V_ST)[0]) == pytest.approx(MU_K)
    np.testing.assert_allclose(per_speed[1:], mu[1:] / v[1:], rtol=1e-12)
    left, right = (friction_coefficient(V_S + d, MU_S, MU_K, V_S, V_ST)[2] for d in (-1e-9, 1e-9))
    assert left == pytest.approx(right, abs=1e-5)


def test_combined_sliding_splits_one_friction_force_between_drag_and_torque():
    """Axial speed u̇ and surface speed r φ̇ together: the wall force μ_k N points against
    the sliding velocity, so drag = μ_k N u̇ / v and torque = μ_k N r (r φ̇) / v.

    Exact answer (N = 1000 N, r = 0.1 m, u̇ = 0.3 m/s, φ̇ = 4 rad/s: v = 0.5 m/s): drag
    120 N, torque 16 N m; pure axial sliding: drag 200 N (rotation cuts it by 40 %).
    """
    force, torque = friction_law(0.3, 4.0, 1000.0, 0.1, 0.2, 0.2, 0.01, 0.05, 0.0)
    assert float(force) == pytest.approx(-120.0, rel=1e-12)
    assert float(torque) == pytest.approx(-16.0, rel=1e-12)
    drag_alone, _ = friction_law(0.3, 0.0, 1000.0, 0.1, 0.2, 0.2, 0.01, 0.05, 0.0)
    assert float(drag_alone) == pytest.approx(-200.0, rel=1e-12)


def test_the_static_plateau_holds_mu_s_up_to_the_threshold_speed_then_falls_to_kinetic():
    """With a plateau ω_p (Aarsnes & Shor's threshold), μ = μ_s from v_s up to ω_p r_o
    with zero slope, and the Stribeck fall starts there.

    Exact answer (r = 0.08 m, ω_p = 1.5 rad/s: v_p = 0.12 m/s): μ(0.05) = μ(0.12) = μ_s,
    slope 0 on the plateau; μ(v_p + v_st) = μ_k + (μ_s − μ_k)/e; ω_p = 0 is the law without
    a plateau; the torque at 1 rad/s is μ_s N r_o.
    """
    v_p = 1.5 * 0.08
    mu, _, slope = friction_coefficient(np.array([0.05, v_p]), MU_S, MU_K, V_S, V_ST, v_p)
    np.testing.assert_allclose(mu, MU_S, rtol=1e-14)
    np.testing.assert_allclose(slope, 0.0, atol=1e-12)
    beyond = float(friction_coefficient(v_p + V_ST, MU_S, MU_K, V_S, V_ST, v_p)[0])
    assert beyond == pytest.approx(MU_K + (MU_S - MU_K) / math.e, rel=1e-12)
    plain = friction_coefficient(0.3, MU_S, MU_K, V_S, V_ST)
    assert friction_coefficient(0.3, MU_S, MU_K, V_S, V_ST, 0.0) == plain
    _, torque = friction_law(0.0, 1.0, 800.0, 0.08, MU_S, MU_K, V_S, V_ST, 1.5)
    assert float(torque) == pytest.approx(-MU_S * 800.0 * 0.08, rel=1e-12)
    _, fast = friction_law(0.0, 6.0, 800.0, 0.08, MU_S, MU_K, V_S, V_ST, 1.5)
    assert float(fast) == pytest.approx(-MU_K * 800.0 * 0.08, rel=1e-12)


@pytest.mark.parametrize("omega_p", [0.0, 1.5])
def test_the_kernels_scalar_law_is_the_array_law(omega_p):
    """The compiled kernels' one-node forms (force and Jacobian) agree with the array forms
    to round-off in every branch: at rest, regularized, plateau, Stribeck fall, kinetic,
    both signs."""
    rates = np.concatenate([[0.0], np.geomspace(1e-6, 30.0, 400)])
    for ud in (0.0, 1e-4, -0.02, 0.3):
        for wd in np.concatenate([rates, -rates]):
            args = (ud, float(wd), 800.0, 0.08, MU_S, MU_K, V_S, V_ST, omega_p)
            force, torque = friction_law(*args)
            scalar = friction_law_scalar(*args)
            assert scalar[0] == pytest.approx(float(force), rel=1e-13, abs=1e-12)
            assert scalar[1] == pytest.approx(float(torque), rel=1e-13, abs=1e-12)
            exact = friction_law_derivatives(*args)
            one = friction_law_derivatives_scalar(*args)
            for got, want in zip(one, exact, strict=True):
                assert got == pytest.approx(float(want), rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("omega_p", [0.0, 1.5])
@pytest.mark.parametrize("ud, wd", [(0.0, 0.0), (1e-3, 0.02), (0.2, -3.0), (-0.004, 0.5)])
def test_friction_derivatives_match_finite_differences(ud, wd, omega_p):
    """∂(F, T)/∂(u̇, φ̇) against central differences (regularized zone, plateau, Stribeck,
    kinetic)."""
    args = (800.0, 0.08, MU_S, MU_K, V_S, V_ST, omega_p)
    exact = friction_law_derivatives(ud, wd, *args)
    d = 1e-7
    up_u, down_u = friction_law(ud + d, wd, *args), friction_law(ud - d, wd, *args)
    up_w, down_w = friction_law(ud, wd + d, *args), friction_law(ud, wd - d, *args)
    fu = [(a - b) / (2 * d) for a, b in zip(up_u, down_u, strict=True)]
    fw = [(a - b) / (2 * d) for a, b in zip(up_w, down_w, strict=True)]
    np.testing.assert_allclose(exact, [fu[0], fw[0], fu[1], fw[1]], rtol=1e-5, atol=1e-3)


def test_the_jacobian_with_wall_friction_matches_finite_differences():
    """``DrillStringODE.jacobian`` with friction, axial motion and the bit on bottom, against
    central differences of ``rhs`` (the friction's 2 × 2 per node and its share in the WOB)."""
    excited = {"excitation.amplitude_kn": 40.0, "excitation.frequency_rad_s": 3.0}
    p = build_params({**STRAIGHT_30, "string.n_elements": 12, **excited})
    ode = DrillStringODE(p)
    lay = ode.layout
    rng = np.random.default_rng(3)
    y = ode.initial_state() + rng.normal(size=lay.size) * 1e-4
    y[lay.axial_rate] = rng.normal(size=lay.n_axial) * 0.01
    y[lay.twist_rate] = rng.normal(size=lay.n_torsion) * 0.1
    exact = ode.jacobian(0.4, y).toarray()
    numeric = np.empty_like(exact)
    for j in range(lay.size):
        step = np.zeros(lay.size)
        step[j] = 1e-7 * max(1.0, abs(y[j]))
        numeric[:, j] = (ode.rhs(0.4, y + step) - ode.rhs(0.4, y - step)) / (2 * step[j])
    assert np.max(np.abs(exact - numeric)) < 1e-6 * np.max(np.abs(numeric))


# ---------------------------------------------------------------- off bottom
def _kinetic_torque_n_m(p) -> float:
    s = p.string
    w = s.density_kg_m3 * s.area_m2 * s.gravity_m_s2
    return MU_K * w * s.outer_radius_m * math.sin(math.radians(30.0)) * s.length_m


@pytest.mark.parametrize("method", ["default", pytest.param("DOP853", marks=pytest.mark.slow)])
def test_straight_inclined_well_off_bottom_surface_torque_is_the_wall_torque(method):
    """A straight 30° hole, no tension terms, the string turning off bottom at 100 RPM.

    Exact answer: mean surface torque = μ_k w r_o sin θ L (here 5.0966 kN m), within 1 %;
    the friction history equals it; no WOB, bit torque or ROP.
    """
    p = build_params({**OFF_BOTTOM, "simulation.duration_s": 5.0, "simulation.method": method})
    result = simulate(p, initial_state=steady_drilling_state(p))
    ts = result.timeseries
    expected = _kinetic_torque_n_m(p) / 1e3
    assert ts["torque_top_knm"].mean() == pytest.approx(expected, rel=0.01)
    assert ts["friction_torque_knm"].mean() == pytest.approx(expected, rel=1e-3)
    assert np.all(ts["wob_kn"] == 0.0) and np.all(ts["tob_knm"] == 0.0)
    assert np.all(ts["rop_m_h"] == 0.0)
    assert ts["hook_kn"][0] == pytest.approx(assemble(p).suspended_weight_n / 1e3)


def test_a_string_turning_off_bottom_is_not_bit_bounce():
    """Off bottom the WOB is 0 by design: the run is valid and its regime is the bit
    speed's (here smooth, on the kinetic plateau), not bit bounce."""
    from pipeline.metrics import compute_metrics

    p = build_params({**OFF_BOTTOM, "simulation.duration_s": 20.0,
                      "metrics.window_start_s": 5.0})  # fmt: skip
    metrics = compute_metrics(simulate(p, initial_state=steady_drilling_state(p)))
    assert metrics["bit_bounce"] is False
    assert metrics["regime"] != "bit-bounce"
    assert metrics["wob_max_kn"] == 0.0


def test_off_bottom_and_on_bottom_differ_only_by_the_bit():
    """Off bottom the static state carries no WOB: the hook load is the whole buoyed weight."""
    on, off = assemble(build_params()), assemble(build_params({"bit.on_bottom": False}))
    assert off.static_hook_load_n == pytest.approx(on.suspended_weight_n)
    assert on.static_hook_load_n == pytest.approx(on.suspended_weight_n - 120e3)


@pytest.mark.slow
def test_compiled_and_reference_paths_agree_through_wall_stick_slip():
    """Off-bottom stick-slip driven by the wall alone (slow rotation, μ_s > μ_k): the compiled
    path (default tolerances) against DOP853 at rtol 1e-8, on the accuracy gate's terms:
    bit-speed extremes within 0.5 % of the target speed, mean surface torque within 0.1 %."""
    base = {**OFF_BOTTOM, "string.n_elements": 5, "top_drive.target_rpm": 20.0,
            "top_drive.kp": 5000.0, "top_drive.ki": 2000.0, "simulation.initial_rpm": 0.0,
            "simulation.duration_s": 9.0, "well.friction_stribeck_m_s": 0.2}  # fmt: skip
    fast = simulate(build_params(base)).timeseries
    ref = simulate(build_params({**base, "simulation.method": "DOP853", "simulation.rtol": 1e-8,
                                 "simulation.atol": 1e-10})).timeseries  # fmt: skip
    late = fast["t_s"] >= 4.5
    assert np.ptp(ref["bit_rpm"][late]) > 10.0  # it does stick and slip
    for stat in (np.max, np.min):
        assert abs(stat(fast["bit_rpm"][late]) - stat(ref["bit_rpm"][late])) < 0.005 * 20.0
    assert fast["torque_top_knm"][late].mean() == pytest.approx(
        ref["torque_top_knm"][late].mean(), rel=1e-3
    )


# ------------------------------------------------------------- linearization
def test_steady_rotation_with_friction_is_a_fixed_point_and_its_slope_is_in_the_damping():
    """The steady state of the linearization balances the wall torque (ẏ = 0 at it), and the
    friction adds its slope N r² μ'(r Ω) to the damping: 0 on the kinetic plateau, negative on
    the Stribeck branch (a destabilizing, velocity-weakening term)."""
    p = build_params(OFF_BOTTOM)
    y0 = steady_drilling_state(p)
    ode = DrillStringODE(p)
    lay = ode.layout
    assert np.max(np.abs(ode.rhs(0.0, y0)[lay.twist_rate])) < 1e-8
    plateau = torsional_system(p).friction_slope
    assert plateau is not None and np.max(np.abs(plateau)) < 1e-6
    slow = build_params({**OFF_BOTTOM, "top_drive.target_rpm": 5.0})
    slopes = torsional_system(slow).friction_slope
    assert slopes is not None and np.all(slopes[1:-1] < 0.0)
    assert not analyze(slow).stable


def test_vertical_well_with_friction_coefficients_has_no_wall_force():
    """No inclination, no curvature: no normal force, so friction changes nothing."""
    a = assemble(build_params({"well.friction_static": 0.3, "well.friction_kinetic": 0.2}))
    assert np.all(a.wall_normal_n == 0.0)


@pytest.mark.parametrize(
    "override",
    [
        {"well.friction_kinetic": 0.4, "well.friction_static": 0.3},
        {"well.hold_inclination_deg": 95.0, "well.build_rate_deg_30m": 3.0},
        {"well.hold_inclination_deg": 30.0},
        {"well.friction_speed_m_s": 0.0},
        {"well.normal_force": "stiff"},
        {"bit.on_bottom": "perhaps"},
        {"bit.on_bottom": False, "bit.contact": "unilateral"},
        {"well.friction_static": 0.3, "bit.contact": "unilateral"},
    ],
)
def test_bad_well_parameters_name_the_key(override):
    with pytest.raises(ParameterError, match=r"`(well|bit)\."):
        build_params(override)


def test_friction_metrics_are_the_closed_form_wall_torques():
    """The static metrics of a straight 30° hole off bottom.

    Exact answer: friction_torque_knm = μ_k w r_o sin θ L; τ_max = μ_s w r_o sin θ L;
    τ_min = τ_max (1 − 2 (1 − μ_k/μ_s)) = τ_max / 3 at μ_k/μ_s = 2/3; on bottom the bounds
    are NaN, without friction the torque is 0.
    """
    from pipeline.metrics import compute_metrics

    p = build_params({**OFF_BOTTOM, "simulation.duration_s": 1.0})
    row = compute_metrics(simulate(p, initial_state=steady_drilling_state(p)))
    kinetic = _kinetic_torque_n_m(p) / 1e3
    assert row["friction_torque_knm"] == pytest.approx(kinetic, rel=1e-9)
    assert row["off_bottom_torque_max_knm"] == pytest.approx(kinetic * MU_S / MU_K, rel=1e-9)
    assert row["off_bottom_torque_min_knm"] == pytest.approx(kinetic * MU_S / MU_K / 3.0)
    on = compute_metrics(simulate(build_params({**STRAIGHT_30, "simulation.duration_s": 1.0})))
    assert math.isnan(on["off_bottom_torque_max_knm"]) and on["friction_torque_knm"] > 0
    plain = compute_metrics(simulate(build_params({"simulation.duration_s": 1.0})))
    assert plain["friction_torque_knm"] == 0.0
