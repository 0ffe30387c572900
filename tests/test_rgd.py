"""The RGD bit–rock law (``bit.law = rgd``), its rock surface and the prescribed top.

Closed forms first: the regularized law against its unregularized values, the
rock surface's interpolation order, steady drilling against
``d = 2πV/Ω``, ``WOB = a ζ ε d + a l σ``, ``TOB = ½ a² ε d + ½ μ γ a² l σ``; then the
convergence of a stick-slip run in the tolerance and in the regularization speeds,
and the parameter checks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.errors import ParameterError
from pipeline.metrics.registry import compute_metrics
from pipeline.model import rgd
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import build_params
from pipeline.model.simulate import resolve_method, simulate

#: A stiff short string, damped on its flexible modes only (``stiffness``: no drag on the
#: rigid motions, which would change the steady torque at the top but not at the bit).
STIFF_SHORT = {
    "bit.law": "rgd",
    "top_drive.controller": "prescribed",
    "top_drive.axial": "feed",
    "string.length_m": 200.0,
    "string.n_elements": 4,
    "string.damping_model": "stiffness",
    "string.damping_ratio": 0.3,
    "simulation.initial_rpm": 100.0,
    "simulation.rtol": 1e-9,
    "simulation.atol": 1e-11,
    "simulation.duration_s": 1.0,
    "simulation.output_dt_s": 0.05,
}

#: The reference string under RGD at its default WOB: stick-slip within a few seconds.
STICK_SLIP = {"bit.law": "rgd", "simulation.duration_s": 3.0, "simulation.output_dt_s": 0.01}


def _steady_twist(ode: DrillStringODE, tob_nm: float) -> np.ndarray:
    """Twist of the torsional rows below a prescribed top carrying ``tob_nm`` at the bit."""
    k = ode.assembly.torsion.stiffness.to_dense()[1:, 1:]
    load = np.zeros(k.shape[0])
    load[-1] = -tob_nm
    return np.r_[0.0, np.linalg.solve(k, load)]


def test_law_is_the_unregularized_one_beyond_its_speed_scales() -> None:
    """Moving down at ``u̇ ≥ v_s`` and turning at ``w ≥ ω_s`` the law is RGD's own:
    ``W = a ζ ε d + a l σ``, ``T = ½ a² ε d + ½ μ γ a² l σ``; moving up the wear flats carry
    nothing; turning back only the friction torque acts, against the rotation; off bottom
    (``d ≤ 0``) nothing acts; at rest each set-valued term is the middle of its set."""
    a, zeta, eps, sigma, wear, mu, gamma = 0.1, 0.6, 60e6, 50e6, 0.01, 0.5, 1.2
    law = (a, zeta, eps, sigma, wear, mu, gamma, 1e-4, 0.1)
    d = 2e-3
    wob, tob = rgd.rgd_forces(d, 1e-3, 5.0, *law)
    assert wob == pytest.approx(a * zeta * eps * d + a * wear * sigma, rel=1e-15)
    assert tob == pytest.approx(0.5 * a * a * eps * d + 0.5 * mu * gamma * a * a * wear * sigma)
    assert rgd.rgd_forces(d, -1e-3, 5.0, *law) == pytest.approx(
        (a * zeta * eps * d, 0.5 * a * a * eps * d)
    )
    assert rgd.rgd_forces(d, 1e-3, -5.0, *law)[1] == pytest.approx(
        -0.5 * mu * gamma * a * a * wear * sigma
    )
    assert rgd.rgd_forces(-1e-6, 1e-3, 5.0, *law) == (0.0, 0.0)
    wob0, tob0 = rgd.rgd_forces(d, 0.0, 0.0, *law)
    assert wob0 == pytest.approx(a * zeta * eps * d + 0.5 * a * wear * sigma)
    assert tob0 == pytest.approx(0.25 * a * a * eps * d)


def test_saturation_is_odd_c1_and_exact_beyond_one() -> None:
    """``sat(x) = x(3 − x²)/2`` on ``|x| < 1``: odd, 1 at 1 with zero slope (C¹), ±1 beyond."""
    x = np.linspace(-2, 2, 401)
    s = np.array([rgd.saturation(v) for v in x])
    assert np.allclose(s, -s[::-1])
    assert rgd.saturation(1.0) == 1.0 and rgd.saturation(3.0) == 1.0
    h = 1e-6
    assert (rgd.saturation(1.0) - rgd.saturation(1.0 - h)) / h == pytest.approx(0.0, abs=1e-5)
    assert (rgd.saturation(h) - rgd.saturation(-h)) / (2 * h) == pytest.approx(1.5)


def _surface_error(n_knots: int) -> float:
    """Largest error of the surface of the trajectory ``φ = Ω t + A sin t``,
    ``u = V t + B cos 2t`` read back at the angles of a fine grid."""
    omega, amp, v, b = 3.0, 0.5, 0.01, 0.002
    angle = lambda t: omega * t + amp * np.sin(t)  # noqa: E731
    rate = lambda t: omega + amp * np.cos(t)  # noqa: E731
    acc = lambda t: -amp * np.sin(t)  # noqa: E731
    pos = lambda t: v * t + b * np.cos(2 * t)  # noqa: E731
    vel = lambda t: v - 2 * b * np.sin(2 * t)  # noqa: E731
    pacc = lambda t: -4 * b * np.cos(2 * t)  # noqa: E731
    t = np.linspace(0.0, 4.0, n_knots)
    surface = rgd.RockSurface(
        1, (0.0, 0.0, rate(0.0), acc(0.0), pos(0.0), vel(0.0), pacc(0.0)), 0.0
    )
    for tk in t[1:]:
        surface.record(tk, angle(tk), rate(tk), acc(tk), pos(tk), vel(tk), pacc(tk))
    fine = np.linspace(0.05, 3.95, 97)
    return float(max(abs(surface.height(angle(tf)) - pos(tf)) for tf in fine))


def test_surface_is_interpolated_to_sixth_order() -> None:
    """Knots of a smooth trajectory with values, rates and accelerations (quintic Hermite
    in time, the angle inverted on each step): the surface's error falls like ``h⁶``."""
    errors = [_surface_error(n) for n in (9, 17, 33)]
    orders = [math.log2(errors[k] / errors[k + 1]) for k in range(2)]
    assert all(5.3 < p < 6.7 for p in orders), (errors, orders)


def test_surface_keeps_the_deeper_cut_where_a_blade_did_not_cut() -> None:
    """One blade; steady drilling at 1 mm/rev before, then the bit rises 5 mm over one
    revolution: the blade cuts nothing, so the surface a revolution later is the old one."""
    surface = rgd.RockSurface(1, (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0), 1e-3)
    two_pi = 2 * math.pi
    for k in range(1, 65):
        psi = two_pi * k / 64
        surface.record(psi, psi, 1.0, 0.0, -5e-3 * k / 64, -5e-3 / two_pi, 0.0)
    assert surface.height(math.pi) == pytest.approx(-0.5e-3, abs=1e-12)
    assert surface.depth_of_cut(two_pi + math.pi, 0.0) == pytest.approx(0.5e-3, abs=1e-12)


@pytest.mark.parametrize("method", ["default", "Radau"], ids=["compiled", "scipy"])
def test_steady_drilling_matches_the_closed_form(method: str) -> None:
    """Prescribed rotation Ω and feed V on a stiff short string, started in the steady
    state: d = 2πV/Ω per revolution, WOB = a ζ ε d + a l σ, TOB = ½ a² ε d + ½ μ γ a² l σ,
    ROP = V, the bit turning at Ω, held to the solver's tolerance over the run, on the
    compiled path (``default``: RODAS4) and on scipy's Radau."""
    params = build_params({**STIFF_SHORT, "simulation.method": method})
    ode = DrillStringODE(params)
    bit, rock, drive = params.bit, params.rock, params.top_drive
    a, v, omega = bit.radius_m, drive.feed_rate_m_s, drive.target_rad_s
    d = 2 * math.pi * v / omega
    wob = a * rock.cutting_inclination * rock.intrinsic_energy_pa * d
    wob += a * bit.wear_flat_m * rock.contact_stress_pa
    tob = 0.5 * a * a * rock.intrinsic_energy_pa * d
    tob += 0.5 * bit.friction * bit.geometry * a * a * bit.wear_flat_m * rock.contact_stress_pa
    y0 = ode.initial_state()
    y0[ode.layout.twist] = _steady_twist(ode, tob)
    series = simulate(params, initial_state=y0).timeseries
    assert np.allclose(series["wob_kn"], wob / 1e3, rtol=1e-6)
    assert np.allclose(series["tob_knm"], tob / 1e3, rtol=1e-6)
    assert np.allclose(series["rop_m_h"], drive.feed_rate_m_h, rtol=1e-6)
    assert np.allclose(series["bit_rpm"], drive.target_rpm, rtol=1e-7)
    assert np.allclose(series["top_rpm"], drive.target_rpm, rtol=1e-12)
    assert np.allclose(series["torque_top_knm"], tob / 1e3, rtol=1e-5)
    assert np.all(series["bit_lift_mm"] == 0.0)
    row = compute_metrics(simulate(params, initial_state=y0))
    assert row["depth_of_cut_mm"] == pytest.approx(d * 1e3, rel=1e-6)
    assert row["utr"] == pytest.approx(0.0, abs=1e-6)
    assert row["axial_stick_fraction"] == 0.0
    assert row["off_bottom_fraction"] == 0.0


def test_feed_moves_the_top_at_the_feed_rate() -> None:
    """``top_drive.axial = feed``: the top's axial velocity is the feed rate throughout,
    and its displacement the feed rate times the time."""
    params = build_params({**STIFF_SHORT, "simulation.initial_rpm": 60.0})
    result = simulate(params)
    lay = DrillStringODE(params).layout
    y = result.final_state
    assert y is not None
    assert y[lay.axial_rate.start] == pytest.approx(params.top_drive.feed_rate_m_s, rel=1e-12)
    assert y[lay.axial.start] == pytest.approx(
        params.top_drive.feed_rate_m_s * params.simulation.duration_s, rel=1e-9
    )


def test_prescribed_rotation_under_tucker_wang_holds_the_top_speed() -> None:
    """``top_drive.controller = prescribed`` under the Tucker–Wang law: the top turns at the
    target speed exactly, and the run takes the scipy reference path by default."""
    params = build_params({"top_drive.controller": "prescribed", "simulation.duration_s": 2.0})
    assert resolve_method(params) == "Radau"
    series = simulate(params).timeseries
    assert np.allclose(series["top_rpm"], params.top_drive.target_rpm, rtol=1e-12)
    assert np.isfinite(series["torque_top_knm"]).all()


def _stick_slip_bit_rpm(tol: float, **overrides: object) -> np.ndarray:
    settings = {
        **STICK_SLIP,
        "simulation.method": "Radau",  # the reference path (the compiled one: test_rgd_fast)
        "simulation.rtol": tol,
        "simulation.atol": tol * 1e-2,
    }
    return simulate(build_params({**settings, **overrides})).timeseries["bit_rpm"]


@pytest.mark.slow
def test_the_delay_converges_with_the_tolerance_at_a_stick_slip_point() -> None:
    """A run that enters stick-slip (the bit stops within its 3 s): the RMS error of the
    bit-speed history against a run at rtol 1e-10 falls like tol^(5/4) (Radau IIA: order
    5, step control on an error estimate of order 3), i.e. by about 2.4 per halving.
    Fitted on log-log over four halvings the exponent is between 0.9 and 1.6; a surface
    interpolated below the integrator's order (linear in angle: error ∝ h² ∝ tol^(1/2))
    would fail it."""
    reference = _stick_slip_bit_rpm(1e-10)
    assert reference.min() < 1.0  # it sticks
    tols = np.array([1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6])
    errors = np.array([np.sqrt(np.mean((_stick_slip_bit_rpm(t) - reference) ** 2)) for t in tols])
    slope = np.polyfit(np.log(tols), np.log(errors), 1)[0]
    assert 0.9 < slope < 1.6, (errors, slope)


@pytest.mark.slow
def test_two_integrators_agree_on_a_stick_slip_run() -> None:
    """Radau and BDF record their own knots of the rock surface at their own steps: at
    rtol 1e-8 their bit-speed histories through stick-slip agree to 1e-3 RPM (the
    surface depends on the trajectory, not on the integrator)."""
    radau = _stick_slip_bit_rpm(1e-8)
    bdf = _stick_slip_bit_rpm(1e-8, **{"simulation.method": "BDF"})
    assert np.max(np.abs(radau - bdf)) < 1e-3


@pytest.mark.slow
def test_the_regularization_converges_as_its_speed_scales_shrink() -> None:
    """Halving both speed scales (``v_s``, ``ω_s``) twice: the bit-speed history over a
    stick-slip cycle changes less each time (the set-valued limit is approached at
    least linearly in the scale)."""
    runs = [
        _stick_slip_bit_rpm(
            1e-7, **{"bit.rgd_axial_speed_m_s": 1e-4 / f, "bit.rgd_angular_speed_rad_s": 0.1 / f}
        )
        for f in (1, 2, 4)
    ]
    first, second = (np.max(np.abs(runs[k + 1] - runs[k])) for k in range(2))
    assert second < 0.7 * first, (first, second)


@pytest.mark.parametrize(
    ("setting", "key"),
    [
        ("bit.blades=0", "bit.blades"),
        ("rock.intrinsic_energy_pa=-1", "rock.intrinsic_energy_pa"),
        ("bit.wear_flat_m=-0.01", "bit.wear_flat_m"),
        ("bit.rgd_axial_speed_m_s=0", "bit.rgd_axial_speed_m_s"),
        ("bit.law=detournay", "bit.law"),
        ("top_drive.axial=push", "top_drive.axial"),
    ],
)
def test_bad_rgd_parameters_name_the_key(
    setting: str, key: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """A bad RGD value raises ParameterError naming the key; the CLI exits 2 with one line."""
    name, value = setting.split("=")
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        build_params({"bit.law": "rgd", name: value})
    assert main(["simulate", "--set", "bit.law=rgd", "--set", setting]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err


def test_the_explicit_method_is_refused_under_rgd() -> None:
    """The regularized stick terms are stiff: naming the explicit compiled method is a
    ParameterError on ``simulation.method``; ``default`` takes the compiled RGD path
    (and a Tucker–Wang run with a prescribed top still the scipy reference path)."""
    with pytest.raises(ParameterError, match=r"simulation\.method"):
        build_params({"bit.law": "rgd", "simulation.method": "fast-rk"})
    assert resolve_method(build_params({"bit.law": "rgd"})) == "fast"
    assert simulate(build_params({**STICK_SLIP, "simulation.duration_s": 0.2})).method == (
        "fast-rosenbrock"
    )
    with pytest.raises(ParameterError, match=r"simulation\.method"):
        build_params({"top_drive.controller": "prescribed", "simulation.method": "fast"})


def test_feed_under_tucker_wang_settles_where_the_rop_equals_the_feed() -> None:
    """Under Tucker–Wang the axial frame is the hole bottom: a fed top closes on it at
    ``V − ROP``, so the WOB settles where the correlation gives ``ROP = V``:
    ``WOB = (V + a1 − a3 Ω)/a2`` (the linear law, the bit at the target speed)."""
    settings = {
        "top_drive.axial": "feed",
        "top_drive.feed_rate_m_h": 20.0,
        "top_drive.controller": "prescribed",
        "string.length_m": 300.0,
        "string.n_elements": 4,
        "string.damping_model": "stiffness",
        "string.damping_ratio": 0.5,
        "simulation.initial_rpm": 100.0,
        "simulation.duration_s": 40.0,
        "simulation.output_dt_s": 0.5,
    }
    params = build_params(settings)
    rock, drive = params.rock, params.top_drive
    series = simulate(params).timeseries
    wob = (drive.feed_rate_m_s + rock.a1_m_s - rock.a3_m_rad * drive.target_rad_s) / rock.a2_m_n_s
    assert series["rop_m_h"][-1] == pytest.approx(drive.feed_rate_m_h, rel=1e-3)
    assert series["wob_kn"][-1] == pytest.approx(wob / 1e3, rel=1e-3)


def test_new_parameters_at_default_leave_the_run_id_alone() -> None:
    """Every RGD and top-drive parameter added is left out of the run id at its default."""
    from pipeline.study.hashing import run_id_for as run_id

    base = build_params({})
    assert run_id(base) == run_id(build_params({"bit.blades": 4, "bit.law": "tucker_wang"}))
    assert run_id(base) != run_id(build_params({"bit.law": "rgd"}))
