"""State-space form (model.md §4–7): layout, analytic Jacobian, damping ratios, time convergence."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from pipeline.model.assembly import assemble, flexible_frequencies
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate
from tests._states import drilling_state

#: Everything that enters the Jacobian switched on.
LOADED = {
    "excitation.amplitude_kn": 25.0,
    "excitation.frequency_rad_s": 1.1,
    "top_drive.kd": 1e4,
    "string.damping_ratio": 0.05,
}


def _central_differences(ode: DrillStringODE, t: float, y: np.ndarray) -> np.ndarray:
    jac = np.empty((y.size, y.size))
    for j in range(y.size):
        step = 1e-6 * max(1.0, abs(y[j]))
        up, down = y.copy(), y.copy()
        up[j] += step
        down[j] -= step
        jac[:, j] = (ode.rhs(t, up) - ode.rhs(t, down)) / (2 * step)
    return jac


@pytest.mark.parametrize("n_elements", [7, 25])
def test_state_layout(n_elements: int) -> None:
    """N elements, bit axially locked: N axial + (N + 1) torsional = 2(N + 1) − 1 free dofs;
    state = dofs, their rates and the penetration: 7 elements → 15 dofs, 31 states."""
    ode = DrillStringODE(build_params({"string.n_elements": n_elements}))
    lay = ode.layout
    assert (lay.n_axial, lay.n_torsion) == (n_elements, n_elements + 1)
    assert lay.n_axial + lay.n_torsion == 2 * (n_elements + 1) - 1
    assert lay.size == 2 * (2 * (n_elements + 1) - 1) + 1 == ode.initial_state().size
    if n_elements == 7:
        assert lay.size == 31
    parts = [lay.axial, lay.twist, lay.axial_rate, lay.twist_rate]
    covered = np.concatenate([np.arange(lay.size)[part] for part in parts] + [[lay.penetration]])
    np.testing.assert_array_equal(covered, np.arange(lay.size))


@pytest.mark.parametrize("rop_law", ["linear", "regularized"])
@pytest.mark.parametrize(
    ("mass_matrix", "damping_model", "n_elements"),
    [
        ("consistent", "rayleigh", 7),
        ("lumped", "rayleigh", 7),
        ("consistent", "stiffness", 7),
        ("consistent", "rayleigh", 26),
    ],  # 26: the banded inverse mass drops entries beyond 20
)
def test_jacobian_matches_finite_differences(
    rop_law: str, mass_matrix: str, damping_model: str, n_elements: int
) -> None:
    """Analytic banded ∂f/∂y equals central differences of rhs (relative steps 1e-6) at three
    random drilling states with excitation, kd = 1e4, ζ = 0.05: ‖J − J_fd‖ ≤ 1e-5 ‖J‖ (max
    norm), and entry-wise |J − J_fd| ≤ 1e-6 |J| + 1e-8 (row max), so small entries such as
    ∂ROP/∂w ≈ a3 = 1.4e-4 are checked too (FD agrees to ≈ 1e-10 of the row max)."""
    params = build_params(
        {
            **LOADED,
            "rock.rop_law": rop_law,
            "string.mass_matrix": mass_matrix,
            "string.damping_model": damping_model,
            "string.n_elements": n_elements,
        }
    )
    ode = DrillStringODE(params)
    lay = ode.layout
    for seed in range(3):
        y, t = drilling_state(ode, seed), 0.5 + 1.7 * seed
        analytic = ode.jacobian(t, y).toarray()
        numeric = _central_differences(ode, t, y)
        error = np.abs(analytic - numeric)
        assert error.max() <= 1e-5 * np.abs(analytic).max()
        row_max = np.maximum(np.abs(analytic), np.abs(numeric)).max(axis=1, keepdims=True)
        assert np.all(error <= 1e-6 * np.abs(analytic) + 1e-8 * row_max)
        bit_speed = lay.twist_rate.stop - 1
        assert analytic[lay.penetration, bit_speed] > 0  # the nonlinear terms are present
        assert analytic[bit_speed, lay.axial.stop - 1] != 0


def _modal_damping_ratios(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray):
    """ζ_k = −Re λ / |λ| of the underdamped eigenvalues (Im λ > 0) of the damped first-order
    system, by increasing |λ|; the rigid rotation gives real λ and drops out."""
    n = mass.shape[0]
    inverse = np.linalg.inv(mass)
    system = np.block([[np.zeros((n, n)), np.eye(n)], [-inverse @ stiffness, -inverse @ damping]])
    lam = scipy.linalg.eigvals(system)
    lam = lam[lam.imag > 1e-9 * np.abs(lam).max()]
    lam = lam[np.argsort(np.abs(lam))]
    return -lam.real / np.abs(lam), np.abs(lam)


@pytest.mark.parametrize("model", ["rayleigh", "stiffness"])
def test_damping_ratio_is_achieved(model: str) -> None:
    """ζ = 0.05, 10 elements: the damped eigenproblem of each block gives ζ on the first two
    flexible modes (rayleigh) or on the first (stiffness, where mode 2 has ζ ω₂/ω₁ exactly),
    to 1e-10; the coefficients satisfy α/(2ω) + βω/2 = ζ at those modes."""
    zeta = 0.05
    a = assemble(
        build_params(
            {
                "string.n_elements": 10,
                "string.damping_ratio": zeta,
                "string.damping_model": model,
            }
        )
    )
    for block, skip_rigid in ((a.axial, False), (a.torsion, True)):
        omega = flexible_frequencies(block.mass, block.stiffness, 3, skip_rigid=skip_rigid)
        ratios, magnitude = _modal_damping_ratios(
            block.mass.to_dense(), block.damping.to_dense(), block.stiffness.to_dense()
        )
        np.testing.assert_allclose(magnitude[:3], omega, rtol=1e-10)  # classical damping
        formula = block.alpha_1_s / (2 * omega) + block.beta_s * omega / 2
        np.testing.assert_allclose(formula, ratios[:3], rtol=1e-10)
        if model == "rayleigh":
            np.testing.assert_allclose(ratios[:2], zeta, rtol=1e-10)
            assert ratios[2] > zeta
        else:
            assert block.alpha_1_s == 0.0
            np.testing.assert_allclose(ratios[:2], zeta * omega[:2] / omega[0], rtol=1e-10)


def test_zero_damping_ratio_means_no_damping() -> None:
    """Default ζ = 0: α = β = 0 and the damping matrices vanish, at any element count."""
    for n in (1, 2, 7):
        a = assemble(build_params({"string.n_elements": n}))
        for block in (a.axial, a.axial_full, a.torsion):
            assert block.alpha_1_s == block.beta_s == 0.0
            assert not np.any(block.damping.diag) and not np.any(block.damping.off)


def _experiment_1_metrics(rtol: float) -> np.ndarray:
    """Experiment 1 (constant WOB, 7 elements, 100 s, BDF): ROP mean [m/h], bit RPM max, min,
    final penetration [m], computed from the sampled histories."""
    params = build_params(
        {
            "simulation.method": "BDF",
            "simulation.rtol": rtol,
            "simulation.atol": rtol * 1e-2,
        }
    )
    series = simulate(params).timeseries
    return np.array(
        [
            series["rop_m_h"].mean(),
            series["bit_rpm"].max(),
            series["bit_rpm"].min(),
            series["penetration_m"][-1],
        ]
    )


@pytest.mark.slow
def test_time_integration_converges() -> None:
    """Halving rtol (1e-6 → 5e-7, atol = rtol/100) changes experiment 1's ROP mean and final
    penetration by < 1e-6 relative and its bit-speed extremes by < 0.02 RPM. (Measured: ≈ 1e-8,
    ≈ 3e-3 RPM on the max ≈ 201.6 RPM, ≈ 1e-5 RPM on the min ≈ 9.15 RPM.)"""
    coarse, fine = _experiment_1_metrics(1e-6), _experiment_1_metrics(5e-7)
    np.testing.assert_allclose(coarse[[0, 3]], fine[[0, 3]], rtol=1e-6)
    np.testing.assert_allclose(coarse[1:3], fine[1:3], atol=0.02)
    # The regime itself: the bit speed oscillates strongly around the 100 RPM target.
    assert fine[1] > 150 and fine[2] < 50


def test_load_signs() -> None:
    """Spec §6–7 signs at the initial state (70 RPM everywhere, target 100 RPM): the PI torque
    kp (Ω_r − φ̇₀) = 200 · π = 628.3 N m drives the top forwards (φ̈₀ > 0); the bit torque
    resists rotation (φ̈_N < 0); ROP = linear law at 70 RPM, 120 kN. A positive excitation
    amplitude first raises the hook load, so the WOB first drops (v̈₀ < 0: the top goes up)."""
    params = build_params({"excitation.amplitude_kn": 25.0, "excitation.frequency_rad_s": 1.0})
    ode = DrillStringODE(params)
    lay = ode.layout
    y0 = ode.initial_state()
    f = ode.rhs(0.0, y0)
    assert f[lay.twist_rate][0] > 0 and f[lay.twist_rate][-1] < 0
    w = 7 * np.pi / 3
    assert f[lay.penetration] == pytest.approx(-3.429e-3 + 5.672e-8 * 1.2e5 + 1.374e-4 * w)
    out = ode.outputs(np.array([0.0]), y0[:, None])
    assert out["torque_top_knm"][0] == pytest.approx(200 * np.pi / 1e3, rel=1e-12)
    # Excitation: sin(ω t) > 0 for small t, so the top accelerates upward and the WOB drops.
    t = 0.2
    assert ode.axial_acceleration(t, y0)[0] < 0
    hook0 = ode.outputs(np.array([0.0]), y0[:, None])["hook_kn"][0]
    out_t = ode.outputs(np.array([t]), y0[:, None])
    assert out_t["hook_kn"][0] == pytest.approx(hook0 + 25.0 * np.sin(t), rel=1e-12)
    series = simulate(
        params.with_overrides({"simulation.duration_s": 1.0, "simulation.output_dt_s": 0.05})
    ).timeseries
    assert series["wob_kn"][1] < 120.0 and series["hook_kn"][1] > hook0


def test_axial_feedback_dissipates() -> None:
    """F_fb = −kd u̇(0): with ζ = 0, no excitation and kd = 1e5 N s/m, the axial energy rate is
    −kd v̇₀² ≤ 0 and the axial energy of a displaced string decays by > 10 % in 10 s, while
    with kd = 0 it is conserved (1e-8)."""

    def axial_energy(kd: float) -> np.ndarray:
        ode = DrillStringODE(build_params({"top_drive.kd": kd}))
        lay, a = ode.layout, ode.assembly
        y0 = ode.initial_state()
        y0[lay.axial] = np.linspace(0.0, 1e-2, lay.n_axial)[::-1]  # the top pushed down 1 cm
        sol = scipy.integrate.solve_ivp(
            ode.rhs,
            (0, 10.0),
            y0,
            method="DOP853",
            rtol=1e-10,
            atol=1e-12,
            t_eval=np.linspace(0, 10, 21),
        )
        v, vd = sol.y[lay.axial], sol.y[lay.axial_rate]
        return 0.5 * (
            np.einsum("it,it->t", vd, a.axial.mass.matvec(vd))
            + np.einsum("it,it->t", v, a.axial.stiffness.matvec(v))
        )

    damped, free = axial_energy(1e5), axial_energy(0.0)
    assert np.all(np.diff(damped) <= 1e-9 * damped[0]) and damped[-1] < 0.9 * damped[0]
    np.testing.assert_allclose(free, np.broadcast_to(free[0], free.shape), rtol=1e-8)
