"""Aarsnes & van de Wouw's non-dimensional numbers ↔ model parameters (study.nondim_numbers)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from pipeline.errors import ParameterError, StudySpecError
from pipeline.model.parameters import build_params
from pipeline.study.nondim_numbers import from_nondim, scales, to_nondim
from pipeline.study.spec import load_study, parse_study

#: Their dimensional case ("Coupled/parameters.m"): 2000 m of 127/108 mm pipe, a = 0.108 m,
#: ε = σ = 60 MPa, ζ = 0.6, l = 11 mm, μ = 0.6, γ = 1, 4 blades, 30 RPM, 30 m/h.
THEIR_CASE = {
    "string.length_m": 2000.0, "string.outer_radius_m": 0.0635, "string.inner_radius_m": 0.054,
    "string.youngs_modulus_pa": 200e9, "string.shear_modulus_pa": 77e9,
    "string.density_kg_m3": 8000.0, "bit.diameter_m": 0.216, "bit.law": "rgd",
    "top_drive.target_rpm": 30.0, "top_drive.axial": "feed", "top_drive.feed_rate_m_h": 30.0,
}  # fmt: skip
#: What their parameters.m prints for it under GNU Octave 7.3.0 (p.Ka [1/s], p.Kt [1/s],
#: p.tN [s], p.c_a, p.c_t [m/s], p.Wf [N]).
THEIR_KA, THEIR_KT, THEIR_TN = 110.8702206, 12.27864653, 0.5
THEIR_CA, THEIR_CT, THEIR_WF = 5000.0, 3102.418411, 71280.0

MAP_POINT = {"c_bar": 1.6, "eta_a": 0.7, "eta_t": 0.7, "k_a": 10.0, "beta": 0.1, "w_f": 200.0,
             "omega0": 1.48, "v0": 1.08}  # fmt: skip


def test_their_dimensional_case_gives_the_numbers_their_code_prints() -> None:
    """Their code prints the dimensional groups K_a = a ζ ε n / (A √(Eρ)) [1/s],
    K_t = R a² ε n / (2 J √(Gρ)) [1/s], t_N = 2π/(nΩ), c_a, c_t and W_f = a l σ. In the
    non-dimensional model (time in L/c_t, angle in blade spacings, T_c = d):
    K_a(nondim) = K_a L / c_a, Ω0 = (L / c_t) / t_N, V0 / Ω0² = K_t t_N, W_f = W_f / N*."""
    params = build_params(THEIR_CASE)
    numbers = to_nondim(params)
    sc = scales(params)
    assert sc.time_s == pytest.approx(2000.0 / THEIR_CT, rel=1e-9)
    assert numbers["c_bar"] == pytest.approx(THEIR_CA / THEIR_CT, rel=1e-9)
    assert numbers["k_a"] == pytest.approx(THEIR_KA * 2000.0 / THEIR_CA, rel=1e-8)
    assert numbers["omega0"] == pytest.approx(2000.0 / THEIR_CT / THEIR_TN, rel=1e-9)
    assert numbers["v0"] / numbers["omega0"] ** 2 == pytest.approx(THEIR_KT * THEIR_TN, rel=1e-8)
    assert numbers["w_f"] == pytest.approx(THEIR_WF / sc.force_n, rel=1e-9)
    assert numbers["eta_a"] == 1.0 and numbers["eta_t"] == 1.0  # no distributed damping
    assert math.isnan(numbers["w0"])


@pytest.mark.parametrize("axial", ["feed", "hook_load"])
def test_numbers_round_trip(axial: str) -> None:
    """from_nondim then to_nondim gives every number back (the hook-load case with W0)."""
    numbers = dict(MAP_POINT)
    if axial == "hook_load":
        numbers["eta_a"] = -0.7
        numbers["w0"] = numbers.pop("v0") * 30.0
    base = build_params()
    back = to_nondim(base.with_overrides(from_nondim(base, numbers)))
    for name, value in numbers.items():
        assert back[name] == pytest.approx(value, rel=1e-12), name


def test_parameters_round_trip() -> None:
    """to_nondim then from_nondim on the same base reproduces the dimensional parameters."""
    params = build_params({**THEIR_CASE, "string.viscous_damping_axial": 12.0,
                           "string.viscous_damping_torsional": 0.04,
                           "top_drive.controller": "prescribed"})  # fmt: skip
    numbers = {k: v for k, v in to_nondim(params).items() if not math.isnan(v)}
    again = params.with_overrides(from_nondim(params, numbers))
    for name, value in params.flat().items():
        other = again.flat()[name]
        if isinstance(value, float):
            assert other == pytest.approx(value, rel=1e-12), name
        else:
            assert other == value, name


def test_bad_numbers_name_the_key() -> None:
    base = build_params()
    with pytest.raises(ParameterError, match="nondim.k_a"):
        from_nondim(base, {k: v for k, v in MAP_POINT.items() if k != "k_a"})
    with pytest.raises(ParameterError, match="nondim.eta_t"):
        from_nondim(base, {**MAP_POINT, "eta_t": 1.5})
    with pytest.raises(ParameterError, match="nondim.w0"):
        from_nondim(base, {**MAP_POINT, "w0": 3.0})


def test_the_shipped_map_is_their_grid_and_rows_carry_the_numbers() -> None:
    """studies/aarsnes2019.yaml: 15 × 15 cells, V0 = 10^(−1 + 2.5 i/14), each row's Ω0
    log-spaced over [0.2 V0 + 0.03, 1.2 V0 + 2.5]; every run's recorded parameters hold
    the numbers it was written in, and its model parameters give them back."""
    spec = load_study(Path("studies/aarsnes2019.yaml"))
    assert len(spec.runs) == 225
    for k, run in enumerate(spec.runs):
        i, j = divmod(k, 15)
        v0 = 10 ** (-1 + 2.5 * i / 14)
        low, high = math.log10(0.2 * v0 + 0.03), math.log10(1.2 * v0 + 2.5)
        omega0 = 10 ** (low + (high - low) * j / 14)
        assert run.overrides["nondim.v0"] == pytest.approx(v0, rel=1e-10)
        assert run.overrides["nondim.omega0"] == pytest.approx(omega0, rel=1e-10)
        numbers = to_nondim(run.params)
        assert numbers["k_a"] == pytest.approx(10.0, rel=1e-10)
        assert numbers["omega0"] == pytest.approx(omega0, rel=1e-10)
        assert run.params.bit.law == "rgd" and run.params.top_drive.axial == "feed"


def test_a_scale_number_on_an_axis_is_an_error() -> None:
    text = """
name: bad
base: {nondim.eta_a: 0.7, nondim.eta_t: 0.7, nondim.k_a: 10, nondim.beta: 0.1,
       nondim.w_f: 200, nondim.omega0: 1.0, nondim.v0: 1.0}
grid: {nondim.c_bar: [1.5, 1.6]}
"""
    with pytest.raises(StudySpecError, match=r"grid\.nondim\.c_bar"):
        parse_study(text)
