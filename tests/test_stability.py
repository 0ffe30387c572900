"""Linear stability of steady drilling (docs/model.md §11) against independent computations.

The eigenvalues of :mod:`pipeline.model.stability` are checked against the
finite-difference Jacobian of the full nonlinear right-hand side at the steady
state, against a dense generalized eigenproblem assembled here from the string's
matrices, against the rigid-string closed form, and against growth rates fitted
to nonlinear simulations started next to the steady state.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.signal

from pipeline.cli import main
from pipeline.model import spectrum as sp
from pipeline.model import stability as st
from pipeline.model.assembly import assemble
from pipeline.model.bit_rock import bit_torque_derivatives
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import build_params


def _sorted(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=complex)
    return values[np.lexsort((values.imag.round(9), values.real.round(9)))]


def _torsional_jacobian_fd(ode: DrillStringODE, y: np.ndarray) -> np.ndarray:
    """Central differences of ``rhs`` over the torsional states (twist, twist rate)."""
    lay = ode.layout
    cols = np.r_[
        np.arange(lay.twist.start, lay.twist.stop),
        np.arange(lay.twist_rate.start, lay.twist_rate.stop),
    ]
    jac = np.empty((cols.size, cols.size))
    for k, j in enumerate(cols):
        step = 1e-6 * max(1.0, abs(y[j]))
        up, down = y.copy(), y.copy()
        up[j] += step
        down[j] -= step
        jac[:, k] = ((ode.rhs(0.0, up) - ode.rhs(0.0, down)) / (2 * step))[cols]
    return jac


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"rock.wob_kn": 80.0, "top_drive.target_rpm": 60.0, "string.damping_ratio": 0.03},
        {
            "top_drive.controller": "softspeed",
            "string.n_elements": 12,
            "string.damping_model": "stiffness",
            "string.damping_ratio": 0.01,
        },
    ],
)
def test_steady_state_is_stationary_and_eigenvalues_match_fd_jacobian(overrides: dict) -> None:
    """At the steady state ``ẏ`` is ``Ω_r`` on every twist and 0 elsewhere (torque balance,
    with the Rayleigh drag); the eigenvalues of the torsional block of the nonlinear model's
    finite-difference Jacobian there equal the linear analysis' (rtol 1e-5 of the largest)."""
    params = build_params(overrides)
    ode = DrillStringODE(params)
    y = st.steady_drilling_state(params)
    lay = ode.layout
    f = ode.rhs(0.0, y)
    omega = params.top_drive.target_rad_s
    np.testing.assert_allclose(f[lay.twist], omega, rtol=1e-12)
    scale = float(np.max(np.abs(ode.rhs(0.0, y + 1e-3))))  # a rate that a 1e-3 nudge gives
    assert np.max(np.abs(f[lay.twist_rate])) < 1e-9 * scale
    assert np.max(np.abs(f[lay.axial_rate])) < 1e-9 * scale

    ours = _sorted(st.analyze(params).spectrum.eigenvalues)
    fd = _sorted(scipy.linalg.eigvals(_torsional_jacobian_fd(ode, y)))
    np.testing.assert_allclose(fd, ours, atol=1e-5 * np.max(np.abs(ours)))


def test_axial_field_does_not_feel_torsional_perturbations() -> None:
    """At constant WOB the axial rows of the Jacobian have no torsional columns: the axial
    field (and so the WOB) is decoupled from the torsional perturbations."""
    params = build_params({})
    ode = DrillStringODE(params)
    y = st.steady_drilling_state(params)
    jac = ode.jacobian(0.0, y).toarray()
    lay = ode.layout
    axial_rows = np.r_[
        np.arange(lay.axial.start, lay.axial.stop),
        np.arange(lay.axial_rate.start, lay.axial_rate.stop),
    ]
    torsional_cols = np.r_[
        np.arange(lay.twist.start, lay.twist.stop),
        np.arange(lay.twist_rate.start, lay.twist_rate.stop),
    ]
    assert not np.any(jac[np.ix_(axial_rows, torsional_cols)])


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"string.mass_matrix": "lumped", "string.n_elements": 20, "top_drive.kp": 500.0},
        {"top_drive.controller": "impedance", "string.damping_ratio": 0.02},
    ],
)
def test_eigenvalues_match_dense_generalized_eigenproblem(overrides: dict) -> None:
    """``[[0, I], [−K̃, −C̃]] x = λ [[I, 0], [0, M]] x`` assembled here from the tridiagonal
    blocks, the controller gains and ``c = ∂T_bit/∂w`` at ``(Ω_r, WOB)`` has the same
    eigenvalues as the analysis (which solves with ``M`` first)."""
    params = build_params(overrides)
    torsion = assemble(params).torsion
    ode = DrillStringODE(params)
    kp, ki = ode.gains
    c, _ = bit_torque_derivatives(params.top_drive.target_rad_s, params.rock.wob_n, params.rock)
    n = torsion.mass.size
    stiff = torsion.stiffness.to_dense()
    damp = torsion.damping.to_dense()
    stiff[0, 0] += ki
    damp[0, 0] += kp
    damp[-1, -1] += c
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-stiff, -damp]])
    b = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), torsion.mass.to_dense()]])
    dense = _sorted(scipy.linalg.eig(a, b, right=False))
    ours = _sorted(st.analyze(params).spectrum.eigenvalues)
    np.testing.assert_allclose(dense, ours, atol=1e-9 * np.max(np.abs(ours)))


def test_rigid_string_limit() -> None:
    """A torsionally rigid string (G × 10⁶) is one body ``J_total s² + (k_p + c) s + k_i = 0``:
    the critical slope is ``c* = −k_p`` and the onset frequency ``√(k_i / J_total)``."""
    params = build_params({"string.shear_modulus_pa": 79.6e15, "string.n_elements": 4})
    s = params.string
    j_total = (
        params.top_drive.inertia_kg_m2
        + params.bit.inertia_kg_m2
        + s.density_kg_m3 * s.polar_moment_m4 * s.length_m
    )
    system = st.torsional_system(params)
    c_star = sp.critical_slope(system)
    assert c_star == pytest.approx(-params.top_drive.kp, rel=1e-4)
    omega = sp.onset_frequency(params, params.top_drive.kp, params.top_drive.ki)
    assert omega == pytest.approx(math.sqrt(params.top_drive.ki / j_total), rel=1e-4)
    # Away from the boundary, the controller pair solves the quadratic.
    c = -50.0
    roots = np.roots([j_total, params.top_drive.kp + c, params.top_drive.ki])
    found = sp.spectrum(system, c)
    pair = [
        lam
        for lam, m in zip(found.eigenvalues, found.modes, strict=True)
        if m == sp.CONTROLLER_MODE
    ]
    np.testing.assert_allclose(_sorted(pair), _sorted(roots), rtol=1e-4)


def test_reference_point_is_unstable_near_the_stick_slip_frequency() -> None:
    """Reference point (120 kN, 100 RPM, ε = 2 rad/s): the controller mode grows, at
    about 0.29 rad/s (the 22-s limit cycle of experiment 1 has 0.286 rad/s); the critical
    WOBs lie below 120 kN, the any-mode one at or below the controller one."""
    result = st.analyze(build_params({}))
    assert not result.stable and result.mode == sp.CONTROLLER_MODE
    assert result.growth_rate_1_s > 0.0
    assert result.frequency_rad_s == pytest.approx(0.29, abs=0.015)
    assert result.critical_wob_kn is not None and result.critical_wob_any_kn is not None
    assert result.critical_wob_any_kn <= result.critical_wob_kn < 120.0


@pytest.mark.parametrize("controller", ["pi", "impedance", "softspeed"])
def test_critical_wob_is_where_the_growth_rate_vanishes(controller: str) -> None:
    """At ``critical_wob_kn`` the controller mode's growth rate is zero, and at
    ``critical_wob_any_kn`` the leading one is; 1 kN either side they have opposite signs."""
    base = {"top_drive.controller": controller, "top_drive.target_rpm": 90.0}
    result = st.analyze(build_params(base))
    for wob, mode in (
        (result.critical_wob_kn, sp.CONTROLLER_MODE),
        (result.critical_wob_any_kn, None),
    ):
        assert wob is not None
        rates = [
            st.analyze(build_params({**base, "rock.wob_kn": w})).spectrum.growth_rate(mode)
            for w in (wob - 1.0, wob, wob + 1.0)
        ]
        assert rates[0] < 0.0 < rates[2]
        assert abs(rates[1]) < 1e-6 * (rates[2] - rates[0])


def test_without_integral_action_the_string_turns_slower() -> None:
    """``k_i = 0``: the steady speed solves ``k_p (Ω_r − Ω) = T_bit(Ω)``, and the neutral
    eigenvalue of a uniform angle shift is dropped (2(N + 1) − 1 remain)."""
    params = build_params({"top_drive.ki": 0.0, "top_drive.kp": 2000.0})
    steady = st.steady_state(params)
    omega_r = params.top_drive.target_rad_s
    assert steady.speed_rad_s < omega_r
    assert 2000.0 * (omega_r - steady.speed_rad_s) == pytest.approx(steady.bit_torque_n_m)
    assert st.analyze(params).spectrum.eigenvalues.size == 2 * (params.string.n_elements + 1) - 1


def _fitted_growth(params_overrides: dict, duration_s: float) -> tuple[float, float, float]:
    """Simulate the nonlinear model (DOP853, rtol 1e-10) from the steady state nudged along
    the leading eigenvector; return (fitted growth, fitted frequency, predicted growth)."""
    params = build_params(params_overrides)
    result = st.analyze(params)
    system = st.torsional_system(params)
    values, vectors = scipy.linalg.eig(system.first_order(result.steady.bit_slope))
    k = int(np.argmin(np.abs(values - result.leading)))
    mode = vectors[:, k] / np.max(np.abs(vectors[:, k]))
    ode = DrillStringODE(params)
    lay = ode.layout
    y0 = st.steady_drilling_state(params)
    n = lay.n_torsion
    nudge = 1e-3 * mode.real  # 1e-3 rad, 1e-3 rad/s at most: far inside the linear range
    y0[lay.twist] += nudge[:n]
    y0[lay.twist_rate] += nudge[n:]
    t = np.linspace(0.0, duration_s, int(duration_s * 50) + 1)
    sol = scipy.integrate.solve_ivp(
        ode.rhs, (0.0, duration_s), y0, method="DOP853", t_eval=t, rtol=1e-10, atol=1e-12
    )
    assert sol.success
    deviation = sol.y[lay.twist_rate.stop - 1] - result.steady.speed_rad_s
    peaks, _ = scipy.signal.find_peaks(np.abs(deviation))
    slope = np.polyfit(t[peaks], np.log(np.abs(deviation[peaks])), 1)[0]
    frequency = math.pi / float(np.mean(np.diff(t[peaks])))
    return float(slope), frequency, result.growth_rate_1_s


@pytest.mark.slow
@pytest.mark.parametrize(
    ("overrides", "mode"),
    [
        ({"rock.wob_kn": 120.0}, sp.CONTROLLER_MODE),
        ({"rock.wob_kn": 90.0, "string.damping_ratio": 0.02}, sp.CONTROLLER_MODE),
        ({"rock.wob_kn": 90.0}, sp.string_mode_name(7)),
    ],
)
def test_growth_rate_from_simulation_matches_leading_eigenvalue(overrides: dict, mode: str) -> None:
    """Started next to the steady state along the leading eigenvector, the bit-speed
    deviation of the nonlinear model grows or decays at the leading eigenvalue's rate,
    within 3 %, and oscillates at its frequency within 1 %: the unstable controller mode
    at 120 kN; the stable one at 90 kN with ζ = 0.02; and, undamped at 90 kN, the barely
    damped highest string mode, which leads there."""
    expected = st.analyze(build_params(overrides))
    assert expected.mode == mode
    growth, frequency, predicted = _fitted_growth(overrides, 90.0)
    assert (predicted > 0) == (overrides["rock.wob_kn"] > 100)
    assert growth == pytest.approx(predicted, rel=0.03)
    assert frequency == pytest.approx(expected.frequency_rad_s, rel=0.01)


def test_cli_json_has_exactly_the_documented_keys(capsys: pytest.CaptureFixture[str]) -> None:
    """``pipeline stability --json`` at the reference point: the seven keys, a positive growth
    rate near 0.29 rad/s, and the numbers of the library call."""
    assert main(["stability", "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert set(document) == {
        "stable",
        "growth_rate_1_s",
        "frequency_rad_s",
        "mode",
        "critical_wob_kn",
        "critical_wob_any_kn",
        "eigenvalues",
    }
    assert document["stable"] is False and document["growth_rate_1_s"] > 0
    assert document["frequency_rad_s"] == pytest.approx(0.29, abs=0.015)
    reference = st.analyze(build_params({}))
    assert document["critical_wob_kn"] == pytest.approx(reference.critical_wob_kn)
    assert len(document["eigenvalues"]) == 16 and all(len(e) == 2 for e in document["eigenvalues"])


def test_cli_table_and_bad_parameter(capsys: pytest.CaptureFixture[str]) -> None:
    """The table names the verdict and the critical WOB; a bad value exits 2 with one line."""
    assert main(["stability", "--set", "rock.wob_kn=80"]) == 0
    out = capsys.readouterr().out
    assert "stable: leading eigenvalue" in out and "critical WOB at 100 RPM" in out
    assert main(["stability", "--set", "top_drive.controller=lqr"]) == 2
    err = capsys.readouterr().err
    assert "top_drive.controller" in err and "softspeed" in err


def test_cli_notes_that_excitation_is_left_out(capsys: pytest.CaptureFixture[str]) -> None:
    """With axial excitation set, the answer is that of constant WOB, and stderr says so."""
    assert main(["stability", "--json", "--set", "excitation.amplitude_kn=25"]) == 0
    captured = capsys.readouterr()
    assert "excitation is left out" in captured.err
    assert json.loads(captured.out)["critical_wob_kn"] == pytest.approx(
        st.analyze(build_params({})).critical_wob_kn
    )


def test_stability_point_is_public() -> None:
    """``pipeline.stability_point`` is the library call behind the CLI."""
    import pipeline

    result = pipeline.stability_point({"rock.wob_kn": 80})
    assert result.stable and result.as_dict()["critical_wob_kn"] == pytest.approx(
        st.analyze(build_params({})).critical_wob_kn
    )
