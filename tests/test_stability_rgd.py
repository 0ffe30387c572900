"""The delayed linearization of steady RGD drilling (pipeline.model.stability_rgd, model.md §11)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from pipeline.model import stability_rgd as sr
from pipeline.model.parameters import ModelParams, build_params
from pipeline.study.nondim_numbers import from_nondim, scales


def test_steady_drilling_closed_form() -> None:
    """Steady RGD drilling: d = 2π V / Ω per revolution, WOB = a ζ ε d + a l σ,
    TOB = ½ a² ε d + ½ μ γ a (a l σ); with the hook load the WOB sets d."""
    p = build_params({"bit.law": "rgd", "top_drive.axial": "feed", "top_drive.feed_rate_m_h": 36.0,
                      "top_drive.target_rpm": 60.0})  # fmt: skip
    st = sr.steady(p)
    a, eps, zeta, sigma, wear, mu = 0.5 * 0.2159, 60e6, 0.6, 60e6, 11e-3, 0.6
    d = 2 * math.pi * 0.01 / (2 * math.pi)  # 1 cm/s at 1 rev/s
    assert st.depth_of_cut_m == pytest.approx(d, rel=1e-12)
    assert st.wob_n == pytest.approx(a * zeta * eps * d + a * wear * sigma, rel=1e-12)
    assert st.tob_n_m == pytest.approx(0.5 * a * a * eps * d + 0.5 * mu * a * a * wear * sigma)
    hook = sr.steady(p.with_overrides({"top_drive.axial": "hook_load",
                                        "rock.wob_kn": st.wob_n / 1e3}))  # fmt: skip
    assert hook.rop_m_s == pytest.approx(0.01, rel=1e-12)


def _rigid_params() -> ModelParams:
    """The reference string made 10⁵ times stiffer (a rigid body), PI top drive, hook load
    with axial feedback k_d, under RGD at 100 RPM and 120 kN."""
    return build_params({
        "bit.law": "rgd", "string.n_elements": 2, "string.youngs_modulus_pa": 207e14,
        "string.shear_modulus_pa": 79.6e14, "top_drive.kd": 2e5,
    })  # fmt: skip


def test_rigid_string_limit_matches_the_closed_form_roots() -> None:
    """A rigid string of mass M and inertia J (top drive, pipe and bit), held by the PI
    gains and the axial feedback k_d, with the delayed RGD law:

        1 + n (1 − e^{−sτ}) [a ζ ε / (M s² + k_d s) − R ½ a² ε / (J s² + k_p s + k_i)] = 0,

    τ = 2π/(nΩ), R = V/Ω. Its roots, found by a plain root-finder from a grid of starting
    points (no discretization of the delay), are the FEM analysis' rightmost roots."""
    p = _rigid_params()
    s_, td, bit = p.string, p.top_drive, p.bit
    mass = td.mass_kg + s_.density_kg_m3 * s_.area_m2 * s_.length_m + bit.mass_kg
    inertia = td.inertia_kg_m2 + s_.density_kg_m3 * s_.polar_moment_m4 * s_.length_m
    inertia += bit.inertia_kg_m2
    st = sr.steady(p)
    a = 0.5 * bit.diameter_m
    cut_w, cut_t = a * 0.6 * 60e6, 0.5 * a * a * 60e6
    ratio, tau, n = st.rop_m_s / st.speed_rad_s, 2 * math.pi / (4 * st.speed_rad_s), 4

    def g(s: complex) -> complex:  # times both denominators: an entire function
        ax, tor = mass * s * s + td.kd * s, inertia * s * s + td.kp * s + td.ki
        return ax * tor + n * (1 - np.exp(-s * tau)) * (cut_w * tor - ratio * cut_t * ax)

    def newton(s: complex) -> complex:
        for _ in range(100):
            h = 1e-7 * max(1.0, abs(s))
            step = g(s) / ((g(s + h) - g(s - h)) / (2 * h))
            s -= step
            if abs(step) < 1e-12 * max(1.0, abs(s)):
                break
        return s

    closed: list[complex] = []
    for re in (-2.0, 0.0, 2.0):
        for im in np.arange(0.05, 40.0, 0.25):
            s = newton(complex(re, im))
            if abs(g(s)) < 1e-6 * abs(mass * inertia) and 0.01 < s.imag < 30 and s.real > -6:
                if all(abs(s - c) > 1e-6 for c in closed):
                    closed.append(s)
    closed.sort(key=lambda s: -s.real)
    fem = sr.rightmost_roots(sr.rgd_system(p), band_rad_s=30.0, count=4)
    assert len(closed) == fem.size == 2  # the torsional pair's root and the axial one's
    for k in range(2):
        assert fem[k] == pytest.approx(closed[k], rel=1e-3), k


def _aarsnes(n_elements: int) -> ModelParams:
    base = build_params({"string.n_elements": n_elements, "bit.mass_kg": 1e-3,
                         "bit.inertia_kg_m2": 1e-6})  # fmt: skip
    numbers = {"c_bar": 1.6, "eta_a": 0.7, "eta_t": 0.7, "k_a": 10.0, "beta": 0.1, "w_f": 200.0,
               "omega0": 1.0, "v0": 0.5}  # fmt: skip
    return base.with_overrides(from_nondim(base, numbers))


def _continuous(s: complex, omega0: float = 1.0, v0: float = 0.5) -> complex:
    """The continuous non-dimensional model's characteristic function (their simulated
    model: distributed damping k = −ln η, top speed and feed prescribed, massless bit):
    H(s) = tanh Γ / Γ with Γ_t = √(s(s + k_t)), Γ_a = √(s(s + k_a)) / c̄."""
    k = -math.log(0.7)
    ga, gt = np.sqrt(s * (s + k)) / 1.6, np.sqrt(s * (s + k))
    ha, ht = np.tanh(ga) / ga, np.tanh(gt) / gt
    return complex(1 + (1 - np.exp(-s / omega0)) * (10.0 * ha - v0 / omega0 * ht))


def _polish(s: complex) -> complex:
    for _ in range(50):
        h = 1e-7
        step = _continuous(s) / ((_continuous(s + h) - _continuous(s - h)) / (2 * h))
        s -= step
        if abs(step) < 1e-13:
            break
    return s


def test_the_fem_roots_converge_to_the_distributed_model_at_second_order() -> None:
    """Aarsnes & van de Wouw's case (K_a = 10, η = 0.7, c̄ = 1.6, Ω0 = 1, V0 = 0.5): the
    FEM string's rightmost roots (in units of 1/t*) approach the roots of the continuous
    model's characteristic equation as elements are added, the error falling about
    fourfold per halving of the element length: the low torsional root near 4.7 i and the
    rightmost one (axial, near 0.33 + 18.2 i)."""
    fem = {}
    for n in (10, 20, 40):
        p = _aarsnes(n)
        t = scales(p).time_s
        fem[n] = sr.rightmost_roots(sr.rgd_system(p), band_rad_s=30.0 / t, count=6) * t
    exact = [_polish(complex(r)) for r in fem[40]]
    targets = [min(exact, key=lambda r: abs(r - 4.7j)), min(exact, key=lambda r: abs(r - 18.2j))]
    assert targets[0].real > 0.17 and targets[1].real > 0.3  # both unstable at this point
    for target in targets:
        assert abs(_continuous(target)) < 1e-10
        errors = [min(abs(r - target) for r in fem[n]) for n in (10, 20, 40)]
        assert errors[-1] < 0.05 * abs(target.real) + 1e-3 * abs(target)
        orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
        assert all(1.6 < q < 2.6 for q in orders), (target, errors)


def test_stability_cli_gives_the_same_keys_under_rgd() -> None:
    """`pipeline stability --json` under bit.law=rgd: the Tucker–Wang keys, a torsional
    growth rate, and a critical WOB that brackets the torsional analysis' sign change."""
    out = subprocess.run(
        [sys.executable, "-m", "pipeline", "stability", "--json", "--set", "bit.law=rgd",
         "--set", "rock.wob_kn=120"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    doc = json.loads(out.stdout)
    for key in ("stable", "growth_rate_1_s", "frequency_rad_s", "mode", "critical_wob_kn",
                "critical_wob_any_kn", "eigenvalues"):  # fmt: skip
        assert key in doc
    critical = doc["critical_wob_kn"]
    assert critical is not None and 71.0 < critical < 120.0
    below = build_params({"bit.law": "rgd", "rock.wob_kn": critical - 1.0})
    above = build_params({"bit.law": "rgd", "rock.wob_kn": critical + 1.0})
    assert sr.torsional_growth_rate(below) < 0.0 < sr.torsional_growth_rate(above)
