"""Top-drive controllers (``top_drive.controller``): gains derived from the string."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.model import controllers as ctl
from pipeline.model import spectrum as sp
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate


def test_pi_keeps_the_given_gains() -> None:
    """``pi``: ``(top_drive.kp, top_drive.ki)`` unchanged."""
    assert ctl.controller_gains(build_params({"top_drive.kp": 321, "top_drive.ki": 12})) == (
        321.0,
        12.0,
    )


def test_impedance_matched_gain_is_the_pipe_impedance() -> None:
    """``impedance``: ``k_p = J √(G ρ)``; for the reference pipe
    J = π/2 (0.0635⁴ − 0.0543⁴) m⁴, G = 79.6 GPa, ρ = 8010 kg/m³ → 300.07 N·m·s/rad;
    ``k_i`` stays ``top_drive.ki``."""
    j = math.pi / 2 * (0.0635**4 - 0.0543**4)
    kp, ki = ctl.controller_gains(
        build_params({"top_drive.controller": "impedance", "top_drive.ki": 70})
    )
    assert kp == pytest.approx(j * math.sqrt(79.6e9 * 8010), rel=1e-12)
    assert kp == pytest.approx(300.07, abs=0.01)
    assert ki == 70.0


def test_softspeed_top_drive_is_purely_dissipative_at_the_stick_slip_frequency() -> None:
    """``softspeed``: the top drive's impedance ``k_p + i(ω J_top − k_i/ω)`` is real and equal
    to the pipe's impedance at ``ω_s``, the plain PI's onset frequency (≈ 0.29 rad/s here),
    so a torsional wave at ``ω_s`` is not reflected: ``(ζ − k_p)/(ζ + k_p) = 0``."""
    params = build_params({"top_drive.controller": "softspeed"})
    kp, ki = ctl.controller_gains(params)
    omega = ctl.stick_slip_frequency(params)
    assert omega == pytest.approx(sp.onset_frequency(params, 200.0, 100.0))
    assert 0.27 < omega < 0.31
    assert omega * params.top_drive.inertia_kg_m2 - ki / omega == pytest.approx(0.0, abs=1e-9)
    assert kp == pytest.approx(ctl.torsional_impedance(params))


def test_pinned_top_frequency_against_the_continuous_string() -> None:
    """Top held, bit inertia J_b on a pipe of inertia ρJL: ``β tan β = ρJL / J_b`` with
    ``ω = β c_t / L`` (fixed–mass bar); 40 elements agree within 1e-3."""
    from scipy.optimize import brentq

    params = build_params({"string.n_elements": 40})
    s = params.string
    ratio = s.density_kg_m3 * s.polar_moment_m4 * s.length_m / params.bit.inertia_kg_m2
    beta = brentq(lambda b: b * math.tan(b) - ratio, 1e-9, math.pi / 2 - 1e-9)
    exact = beta * math.sqrt(s.shear_modulus_pa / s.density_kg_m3) / s.length_m
    assert ctl.pinned_top_frequency(params) == pytest.approx(exact, rel=1e-3)


@pytest.mark.parametrize("controller", ["impedance", "softspeed"])
def test_simulations_use_the_controllers_gains(controller: str) -> None:
    """Both integration paths drive with the controller's gains: the reference and compiled
    runs agree, and the reported drive torque is ``k_p (Ω_r − φ̇₀) + k_i (Ω_r t − φ₀)``
    with the derived gains."""
    overrides = {
        "top_drive.controller": controller,
        "simulation.duration_s": 20.0,
        "simulation.output_dt_s": 0.1,
    }
    params = build_params(overrides)
    kp, ki = ctl.controller_gains(params)
    assert DrillStringODE(params).gains == (kp, ki)
    fast = simulate(params)
    reference = simulate(
        build_params(
            {
                **overrides,
                "simulation.method": "DOP853",
                "simulation.rtol": 1e-9,
                "simulation.atol": 1e-11,
            }
        )
    )
    np.testing.assert_allclose(
        fast.timeseries["bit_rpm"], reference.timeseries["bit_rpm"], atol=1e-3
    )
    ts = reference.timeseries
    omega = params.top_drive.target_rad_s
    expected = (
        kp * (omega - ts["top_rpm"] * math.pi / 30) + ki * (omega * ts["t_s"] - ts["top_angle_rad"])
    ) / 1e3
    np.testing.assert_allclose(ts["torque_top_knm"], expected, rtol=1e-9, atol=1e-9)
