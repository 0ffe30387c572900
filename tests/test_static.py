"""Static configuration (model.md §5) against the closed-form hanging bar with a bit reaction."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.model.assembly import assemble
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import ModelParams, build_params
from pipeline.model.simulate import simulate

CASES = [
    {},
    {"string.n_elements": 1},
    {"string.n_elements": 3, "rock.wob_kn": 50.0},
    {"string.n_elements": 20, "bit.mass_kg": 12_000.0, "string.mass_matrix": "lumped"},
    {"string.n_elements": 40, "rock.wob_kn": 0.0, "string.length_m": 1500.0},
]


def _closed_form(params: ModelParams, x_m: np.ndarray) -> np.ndarray:
    """u(x) = [(M_bit g − WOB + ρAgL) x − ρAg x²/2] / EA: EA u' = (M_bit g − WOB) + ρAg(L − x)."""
    s = params.string
    g = s.gravity_m_s2
    w = s.density_kg_m3 * s.area_m2 * g
    bit = params.bit.mass_kg * g - params.rock.wob_n
    return ((bit + w * s.length_m) * x_m - w * x_m**2 / 2) / (s.youngs_modulus_pa * s.area_m2)


@pytest.mark.parametrize("overrides", CASES)
def test_static_displacement_is_exact_at_the_nodes(overrides: dict[str, object]) -> None:
    """Linear elements with consistent loads reproduce the 1-D bar exactly at the nodes:
    u_s(x_i) = [(M_bit g − WOB + ρAgL) x_i − ρAg x_i²/2]/EA to rtol 1e-12, u_s(0) = 0 exactly."""
    params = build_params(overrides)
    a = assemble(params)
    x = np.linspace(0.0, params.string.length_m, params.string.n_elements + 1)
    u = a.static_displacement_m
    assert u[0] == 0.0
    np.testing.assert_allclose(u, _closed_form(params, x), rtol=1e-12, atol=0)
    # Reference point: (−70.95 kN + 802.5 kN)·L − 267.5 N/m·L²/2 over EA = 7.045e8 N ≈ 1.406 m.
    if not overrides:
        assert u[-1] == pytest.approx(1.4062, abs=1e-4)


@pytest.mark.parametrize("overrides", CASES)
def test_static_hook_load_and_equilibrium(overrides: dict[str, object]) -> None:
    """Hook load = ρAgL + M_bit g − WOB (the top drive's weight is the derrick's), and the full
    axial system balances at u_s: K u_s = F_gravity − F_hook e_0 − WOB e_N in every row."""
    params = build_params(overrides)
    s = params.string
    a = assemble(params)
    weight = s.density_kg_m3 * s.area_m2 * s.gravity_m_s2 * s.length_m
    weight += params.bit.mass_kg * s.gravity_m_s2
    assert a.suspended_weight_n == pytest.approx(weight, rel=1e-14)
    assert a.static_hook_load_n == pytest.approx(weight - params.rock.wob_n, rel=1e-14)
    assert a.gravity_load_n.sum() == pytest.approx(weight, rel=1e-14)
    load = a.gravity_load_n.copy()
    load[0] -= a.static_hook_load_n
    load[-1] -= params.rock.wob_n
    residual = a.axial_full.stiffness.matvec(a.static_displacement_m) - load
    np.testing.assert_allclose(residual, 0.0, atol=1e-9 * weight)


@pytest.mark.parametrize("overrides", CASES)
def test_initial_state_is_at_rest_axially_with_target_wob(overrides: dict[str, object]) -> None:
    """At the initial state the dynamic WOB (bit-row reaction with the current accelerations)
    equals the target WOB, and the axial part of ẏ (v̇ and v̈) is zero: no axial motion."""
    params = build_params({**overrides, "excitation.frequency_rad_s": 1.0})
    ode = DrillStringODE(params)
    y0 = ode.initial_state()
    lay = ode.layout
    wob = float(ode.wob_n(y0, ode.axial_acceleration(0.0, y0)))
    assert wob == pytest.approx(params.rock.wob_n, rel=1e-12, abs=1e-9)
    dydt = ode.rhs(0.0, y0)
    assert np.all(dydt[lay.axial] == 0.0) and np.all(dydt[lay.axial_rate] == 0.0)
    assert np.all(y0[lay.axial] == 0.0) and np.all(y0[lay.twist] == 0.0)
    np.testing.assert_allclose(y0[lay.twist_rate], 70.0 * np.pi / 30.0, rtol=1e-15)


def test_wob_stays_at_target_without_excitation() -> None:
    """With no axial excitation and no feedback, torsion never feeds the axial block: over a 3-s
    run the WOB stays 120 kN and the hook load ρAgL + M_bit g − WOB ≈ 69.18 kN, to 1e-9 kN."""
    params = build_params({"simulation.duration_s": 3.0, "simulation.output_dt_s": 0.1})
    series = simulate(params).timeseries
    np.testing.assert_allclose(series["wob_kn"], 120.0, atol=1e-9)
    hook_kn = assemble(params).static_hook_load_n / 1e3
    np.testing.assert_allclose(series["hook_kn"], hook_kn, atol=1e-9)
    assert hook_kn == pytest.approx(
        (8010 * np.pi * (0.0635**2 - 0.0543**2) * 9.81 * 3000 + 5000 * 9.81 - 120e3) / 1e3
    )
