"""Energy (model.md §9): conserved without damping, friction, control; else a power balance."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pipeline.model.bit_rock import bit_torque
from pipeline.model.control import axial_top_force, drive_torque
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import build_params
from tests._states import random_state

#: No friction (the bit torque vanishes identically), no control, no excitation.
CONSERVATIVE = {f"rock.{name}": 0.0 for name in ("a1_m_s", "a2_m_n_s", "a3_m_rad", "a4_n_rad")}
CONSERVATIVE |= {"rock.a5_n_m": 0.0, "top_drive.kp": 0.0, "top_drive.ki": 0.0}
CONSERVATIVE |= {"top_drive.kd": 0.0, "excitation.amplitude_kn": 0.0, "string.n_elements": 7}


def _block_energies(ode: DrillStringODE, y: np.ndarray) -> tuple[float, float]:
    """(axial, torsional) energies: energy_j of the state with the other block zeroed."""
    lay = ode.layout
    axial, torsion = y.copy(), y.copy()
    for part in (lay.twist, lay.twist_rate):
        axial[part] = 0.0
    for part in (lay.axial, lay.axial_rate):
        torsion[part] = 0.0
    return ode.energy_j(axial), ode.energy_j(torsion)


def _energies(ode: DrillStringODE, y0: np.ndarray, duration_s: float) -> np.ndarray:
    """(samples, 3): total, axial and torsional energy along a DOP853 solution at rtol 1e-10."""
    t_eval = np.linspace(0.0, duration_s, 41)
    sol = solve_ivp(
        ode.rhs, (0.0, duration_s), y0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t_eval
    )
    assert sol.success
    return np.array([(ode.energy_j(y), *_block_energies(ode, y)) for y in sol.y.T])


@pytest.mark.parametrize("mass_matrix", ["consistent", "lumped"])
def test_energy_is_conserved_without_damping_friction_and_control(mass_matrix: str) -> None:
    """ζ = 0, a1…a5 = 0 (T_bit ≡ 0), kp = ki = kd = 0, no excitation: from a random non-trivial
    state, the total energy ½(v̇ᵀMv̇ + vᵀKv + φ̇ᵀJφ̇ + φᵀKφ) stays constant over 8 s to 1e-8
    relative, and so does each block's own (the blocks are uncoupled here)."""
    ode = DrillStringODE(build_params({**CONSERVATIVE, "string.mass_matrix": mass_matrix}))
    energies = _energies(ode, random_state(ode, seed=3, spin_rad_s=0.0), 8.0)
    assert np.all(energies[0, 1:] > 0.05 * energies[0, 0])  # both blocks carry energy
    np.testing.assert_allclose(energies, np.broadcast_to(energies[0], energies.shape), rtol=1e-8)


@pytest.mark.parametrize("damping_model", ["rayleigh", "stiffness"])
def test_energy_strictly_decreases_with_damping(damping_model: str) -> None:
    """Same system with ζ = 0.05: dE/dt = −v̇ᵀDv̇ − φ̇ᵀDφ̇ < 0 off rest, so the sampled energy
    strictly decreases; after 8 s it has lost more than 10 % (first axial period ≈ 3.7 s)."""
    overrides = {**CONSERVATIVE, "string.damping_ratio": 0.05}
    ode = DrillStringODE(build_params({**overrides, "string.damping_model": damping_model}))
    y0 = random_state(
        ode, seed=4, spin_rad_s=0.0
    )  # little rigid spin: `stiffness` leaves it undamped
    total = _energies(ode, y0, 8.0)[:, 0]
    assert np.all(np.diff(total) < 0)
    assert total[-1] < 0.9 * total[0]


@pytest.mark.parametrize("mass_matrix", ["consistent", "lumped"])
def test_power_balance_of_the_full_model(mass_matrix: str) -> None:
    """With everything on (ζ = 0.05, friction, PI, kd, excitation) at random states, the energy
    rate ∇E·f(y) equals the power of the external and damping forces:
    F_top,dyn v̇₀ + T_top φ̇₀ − T_bit φ̇_N − v̇ᵀDv̇ − φ̇ᵀDφ̇ (rtol 1e-9 of the largest term)."""
    params = build_params(
        {
            "string.mass_matrix": mass_matrix,
            "string.damping_ratio": 0.05,
            "top_drive.kd": 1e4,
            "excitation.amplitude_kn": 25.0,
            "excitation.frequency_rad_s": 0.9,
        }
    )
    ode = DrillStringODE(params)
    lay, a = ode.layout, ode.assembly
    for seed in range(4):
        y, t = random_state(ode, seed, spin_rad_s=10.0), 0.37 + seed
        f = ode.rhs(t, y)
        v, vd, phi, phid = y[lay.axial], y[lay.axial_rate], y[lay.twist], y[lay.twist_rate]
        rate = (
            a.axial.stiffness.matvec(v) @ f[lay.axial]
            + a.axial.mass.matvec(vd) @ f[lay.axial_rate]
            + a.torsion.stiffness.matvec(phi) @ f[lay.twist]
            + a.torsion.mass.matvec(phid) @ f[lay.twist_rate]
        )
        wob = float(ode.wob_n(y, ode.axial_acceleration(t, y)))
        powers = np.array(
            [
                float(axial_top_force(t, vd[0], params.top_drive, params.excitation)) * vd[0],
                float(drive_torque(t, phi[0], phid[0], params.top_drive)) * phid[0],
                -float(bit_torque(phid[-1], wob, params.rock)) * phid[-1],
                -vd @ a.axial.damping.matvec(vd),
                -phid @ a.torsion.damping.matvec(phid),
            ]
        )
        assert rate == pytest.approx(powers.sum(), rel=1e-9, abs=1e-9 * np.abs(powers).max())
