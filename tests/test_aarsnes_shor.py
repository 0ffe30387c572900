"""Aarsnes & Shor (2018) Well B off bottom, against their public code run in Octave.

The figures below come from the reference code (MAIN.m's set-up and time loop for Well B
at 2500 m MD, run headless for 120 s in Octave 7; docs/validation.md), with the BHA's
polar moment J_c corrected (no extra factor π). CI has no Octave: they are constants.

Until ``string.sections`` lands, the two-section string (2270 m of pipe, the 230-m BHA
averaged as their code averages it) is assembled here from the uniform string's
assembly: the torsional block element by element and the wall's normal force and
lever arm per node, exactly what the section mesh gives.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pipeline.model import assembly as asm
from pipeline.model.elements import element_mass, element_stiffness
from pipeline.model.fast import driver
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate
from pipeline.model.tridiagonal import Tridiagonal, assemble_tridiagonal

#: Octave, Well B, J_c without π: τ_max, τ_min [kN m] (closed form, MAIN.m) and the limit
#: cycle over 90–120 s: bit speed [RPM] and surface torque [kN m] ranges.
OCTAVE_TAU_MAX_KNM = 19.5310
OCTAVE_TAU_MIN_KNM = 5.85931
OCTAVE_BIT_RPM = (0.00, 155.38)
OCTAVE_TORQUE_KNM = (5.637, 23.734)

RHO, G = 7850.0, 9.81
R_OUT, R_IN = 0.146529 / 2, 0.123024 / 2
A_PIPE = math.pi * (R_OUT**2 - R_IN**2)
J_PIPE = math.pi / 2 * (R_OUT**4 - R_IN**4)
A_BHA, J_BHA, R_BHA = 0.0228662, 0.000149819, 0.0971289  # their averages, J_c without π
G_PIPE, G_BHA = 61e9, 67e9
L_PIPE, L_BHA = 2270.0, 230.0
#: their torsional damping as it acts: dω/dt = −2 k_t Δt ω, k_t = 50, Δt = 0.01 s / 12
DECAY_1_S = 2 * 50 * 0.01 / 12
N_PIPE, N_BHA = 227, 23

WELL_B = {
    "string.length_m": L_PIPE + L_BHA,
    "string.outer_radius_m": R_OUT,
    "string.inner_radius_m": R_IN,
    "string.density_kg_m3": RHO,
    "string.shear_modulus_pa": G_PIPE,
    "string.n_elements": N_PIPE + N_BHA,
    "top_drive.inertia_kg_m2": 2900.0,
    "top_drive.kp": 38e3,
    "top_drive.ki": 100e3,
    "top_drive.target_rpm": 40.0,
    "bit.inertia_kg_m2": 1.0,
    "bit.on_bottom": False,
    "well.kickoff_depth_m": 500.0,
    "well.build_rate_deg_30m": 60.0 / 1100.0 * 30.0,
    "well.hold_inclination_deg": 60.0,
    "well.friction_static": 0.3,
    "well.friction_kinetic": 0.3 * 0.65,
    "well.normal_force": "weight",
    "well.friction_speed_m_s": 0.01,
    "well.friction_stribeck_m_s": 0.2,
    "simulation.method": "fast-rk",
    "simulation.initial_rpm": 0.0,
    "simulation.duration_s": 120.0,
}


def _inclination(md: np.ndarray) -> np.ndarray:
    return np.radians(np.interp(md, [0.0, 500.0, 1600.0, 4000.0], [0.0, 0.0, 60.0, 60.0]))


def well_b_assembly(params):
    """The uniform string's assembly with Well B's two sections in torsion and at the wall."""
    a = asm.assemble(params)
    h = np.r_[np.full(N_PIPE, L_PIPE / N_PIPE), np.full(N_BHA, L_BHA / N_BHA)]
    rho_j = np.r_[np.full(N_PIPE, RHO * J_PIPE), np.full(N_BHA, RHO * J_BHA)]
    g_j = np.r_[np.full(N_PIPE, G_PIPE * J_PIPE), np.full(N_BHA, G_BHA * J_BHA)]
    mass_e = np.stack([element_mass(m, length) for m, length in zip(rho_j, h, strict=True)])
    stiff_e = np.stack([element_stiffness(k, length) for k, length in zip(g_j, h, strict=True)])
    mass = assemble_tridiagonal(mass_e)
    diag = mass.diag.copy()
    diag[0] += params.top_drive.inertia_kg_m2
    diag[-1] += params.bit.inertia_kg_m2
    torsion = asm.Block(
        Tridiagonal(diag, mass.off.copy()),
        assemble_tridiagonal(stiff_e),
        assemble_tridiagonal(DECAY_1_S * mass_e),
        0.0,
        0.0,
        DECAY_1_S,
    )
    depth = np.r_[0.0, np.cumsum(h)]
    radius = np.r_[np.full(N_PIPE, R_OUT), np.full(N_BHA, R_BHA)]
    weight = RHO * G * np.r_[np.full(N_PIPE, A_PIPE), np.full(N_BHA, A_BHA)]
    per_length = weight * np.sin(_inclination(0.5 * (depth[:-1] + depth[1:])))
    normal, lever = np.zeros(h.size + 1), np.zeros(h.size + 1)
    for share in (slice(0, -1), slice(1, None)):
        normal[share] += per_length * h / 2
        lever[share] += per_length * radius * h / 2
    node_radius = np.where(normal > 0, lever / np.where(normal > 0, normal, 1.0), R_OUT)
    return dataclasses.replace(
        a,
        torsion=torsion,
        element_lengths_m=h,
        node_depth_m=depth,
        element_outer_radius_m=radius,
        element_buoyed_weight_n_m=weight,
        wall_normal_n=normal,
        node_contact_radius_m=node_radius,
    )


def test_closed_form_bounds_match_the_reference_code():
    """τ_max = ∫ μ_s w r_o sin θ ds and τ_min = τ_max (1 − 2 (1 − fRat)) within 1 % of
    MAIN.m's (their cumtrapz on 2.5-m cells; ours on the nodes of 10-m elements)."""
    a = well_b_assembly(build_params(WELL_B))
    tau_max = asm.wall_torque_n_m(a, 0.3) / 1e3
    assert tau_max == pytest.approx(OCTAVE_TAU_MAX_KNM, rel=0.01)
    assert tau_max * (1 - 2 * (1 - 0.65)) == pytest.approx(OCTAVE_TAU_MIN_KNM, rel=0.01)


@pytest.mark.slow
def test_limit_cycle_ranges_match_the_reference_code(monkeypatch):
    """Off-bottom stick-slip of Well B over 90–120 s: the bit-speed range and the surface
    torque's range within 10 % of the Octave run (the friction laws differ: theirs holds
    μ_s up to 1.5 rad/s and drops to μ_k there; ours falls from μ_s over v_st = 0.2 m/s)."""
    monkeypatch.setattr(driver, "assemble", well_b_assembly)
    ts = simulate(build_params(WELL_B)).timeseries
    late = ts["t_s"] >= 90.0
    bit, torque = ts["bit_rpm"][late], ts["torque_top_knm"][late]
    assert np.ptp(bit) == pytest.approx(OCTAVE_BIT_RPM[1] - OCTAVE_BIT_RPM[0], rel=0.10)
    assert np.ptp(torque) == pytest.approx(OCTAVE_TORQUE_KNM[1] - OCTAVE_TORQUE_KNM[0], rel=0.10)
    assert bit.min() < 1.0  # the bit sticks
