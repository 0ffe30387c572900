"""Natural frequencies: FEM eigenvalues against the continuous bar's frequency equations (§9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.model.modal import (
    axial_eigenvalues,
    axial_frequency_equation,
    axial_mass_ratio,
    exact_frequencies,
    fem_frequencies,
    torsion_eigenvalues,
    torsion_frequency_equation,
    torsion_inertia_ratios,
)
from pipeline.model.parameters import build_params

MESHES = (8, 16, 32, 64, 128)
MODES = 3


def _relative_errors(mass_matrix: str) -> tuple[np.ndarray, np.ndarray]:
    """(len(MESHES), MODES) relative errors FEM/exact − 1 of the axial and torsional blocks."""
    exact = exact_frequencies(build_params(), MODES)
    axial, torsion = [], []
    for n in MESHES:
        fem = fem_frequencies(
            build_params({"string.n_elements": n, "string.mass_matrix": mass_matrix}), MODES
        )
        axial.append(fem.axial_rad_s / exact.axial_rad_s - 1.0)
        torsion.append(fem.torsional_rad_s / exact.torsional_rad_s - 1.0)
    return np.array(axial), np.array(torsion)


def _orders(errors: np.ndarray) -> np.ndarray:
    """Slope of log|error| against log(h) per mode (h = L / N, so minus the slope in N)."""
    log_h = -np.log(np.asarray(MESHES, dtype=float))
    return np.array([np.polyfit(log_h, np.log(np.abs(errors[:, k])), 1)[0] for k in range(MODES)])


def test_exact_roots_solve_their_equations() -> None:
    """Each β returned is a root of its equation (|f| ≤ 1e-12 · (1 + β²)) and they ascend."""
    params = build_params()
    mu = axial_mass_ratio(params)
    r0, r1 = torsion_inertia_ratios(params)
    beta_a = axial_eigenvalues(mu, 8)
    beta_t = torsion_eigenvalues(r0, r1, 8)
    assert np.all(np.abs(axial_frequency_equation(beta_a, mu)) <= 1e-12 * (1 + beta_a**2))
    assert np.all(np.abs(torsion_frequency_equation(beta_t, r0, r1)) <= 1e-12 * (1 + beta_t**2))
    assert np.all(np.diff(beta_a) > 0) and np.all(np.diff(beta_t) > 0)
    assert beta_t[0] > 0.5  # the rigid rotation β = 0 is excluded


def test_exact_roots_follow_the_phase_count() -> None:
    """The n-th root has phase nπ: β − arctan(μ/β) = (n − 1)π (axial),
    β + arctan(r0 β) + arctan(r1 β) = nπ (torsion), so no root was skipped."""
    params = build_params()
    mu = axial_mass_ratio(params)
    r0, r1 = torsion_inertia_ratios(params)
    n = np.arange(1, 11)
    beta_a = axial_eigenvalues(mu, 10)
    beta_t = torsion_eigenvalues(r0, r1, 10)
    np.testing.assert_allclose(beta_a - np.arctan(mu / beta_a), (n - 1) * math.pi, atol=1e-12)
    np.testing.assert_allclose(
        beta_t + np.arctan(r0 * beta_t) + np.arctan(r1 * beta_t), n * math.pi, rtol=1e-13
    )


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("free_free_bare", lambda n: n * math.pi),  # r0 = r1 = 0: β = nπ
        ("light_top_axial", lambda n: (n - 0.5) * math.pi),  # μ → ∞: free–fixed, β = (n − ½)π
        ("heavy_top_axial", lambda n: np.where(n == 1, 1e-3, (n - 1) * math.pi)),
    ],
)
def test_exact_roots_limits(case: str, expected) -> None:
    """Limits with closed forms: bare free–free bar β = nπ; μ = 1e8 (massless top) β = (n − ½)π;
    μ = 1e-6 (heavy top: a mass on a spring first, then fixed–fixed) β₁ ≈ √μ = 1e-3,
    β = (n − 1)π."""
    n = np.arange(1, 6)
    if case == "free_free_bare":
        beta = torsion_eigenvalues(0.0, 0.0, 5)
    elif case == "light_top_axial":
        beta = axial_eigenvalues(1e8, 5)
    else:
        beta = axial_eigenvalues(1e-6, 5)
    np.testing.assert_allclose(beta, expected(n), rtol=2e-6)


def test_first_frequencies_are_in_the_expected_region() -> None:
    """Reference string: first torsional mode ≈ 1.133 rad/s (period ≈ 5.5 s), first axial
    ≈ 1.712 rad/s; the torsional one with the bit's inertia alone hanging on a fixed top would be
    √(GJ/(L J_bit)) ≈ 0.89 rad/s, the right order."""
    exact = exact_frequencies(build_params(), 2)
    assert 1.0 < exact.torsional_rad_s[0] < 1.3
    assert exact.torsional_rad_s[0] == pytest.approx(1.133417, rel=1e-6)
    assert exact.axial_rad_s[0] == pytest.approx(1.712262, rel=1e-6)


@pytest.mark.parametrize("mass_matrix", ["consistent", "lumped"])
def test_fem_converges_at_second_order(mass_matrix: str) -> None:
    """Relative frequency error of linear elements falls like h²: the log–log slope over
    N = 8…128 of the first 3 modes of both blocks is 2 ± 0.15, and at N = 128 below 2e-4."""
    axial, torsion = _relative_errors(mass_matrix)
    for errors in (axial, torsion):
        np.testing.assert_allclose(_orders(errors), 2.0, atol=0.15)
        assert np.all(np.abs(errors[-1]) < 2e-4)


def test_consistent_mass_bounds_from_above() -> None:
    """Rayleigh–Ritz: with the consistent mass (exact kinetic energy of the trial space) every
    FEM frequency is ≥ the exact one, and the error decreases monotonically as N doubles."""
    axial, torsion = _relative_errors("consistent")
    for errors in (axial, torsion):
        assert np.all(errors > 0)
        assert np.all(np.diff(errors, axis=0) < 0)


def test_lumped_mass_bounds_from_below() -> None:
    """Row-sum lumped mass, reference string: every FEM frequency is ≤ the exact one (observed for
    this configuration; lumping gives no bound in general) and the error shrinks as N doubles."""
    axial, torsion = _relative_errors("lumped")
    for errors in (axial, torsion):
        assert np.all(errors < 0)
        assert np.all(np.diff(np.abs(errors), axis=0) < 0)


def test_coarse_mesh_returns_the_modes_it_has() -> None:
    """One element: the reduced axial block has 1 dof (1 mode), torsion 2 dofs (1 flexible mode)."""
    fem = fem_frequencies(build_params({"string.n_elements": 1}), 5)
    assert fem.axial_rad_s.shape == (1,) and fem.torsional_rad_s.shape == (1,)
    assert np.all(fem.axial_rad_s > 0) and np.all(fem.torsional_rad_s > 0)


def test_bit_mass_does_not_enter_the_axial_modes() -> None:
    """The bit is axially locked: changing M_bit leaves the axial frequencies unchanged (FEM and
    exact), while changing M_top moves them."""
    base = build_params({"string.n_elements": 10})
    heavy_bit = base.with_overrides({"bit.mass_kg": 20_000})
    heavy_top = base.with_overrides({"top_drive.mass_kg": 100_000})
    np.testing.assert_array_equal(
        fem_frequencies(base, 3).axial_rad_s, fem_frequencies(heavy_bit, 3).axial_rad_s
    )
    np.testing.assert_array_equal(
        exact_frequencies(base, 3).axial_rad_s, exact_frequencies(heavy_bit, 3).axial_rad_s
    )
    assert fem_frequencies(heavy_top, 1).axial_rad_s[0] < fem_frequencies(base, 1).axial_rad_s[0]
