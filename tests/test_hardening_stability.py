"""The banded solution of the linear stability problem against the dense one.

Above ``DENSE_MAX_NODES`` nodes the critical slopes come from the bit's receptance
(``Re d(ω) = 0``, ``c = −Im d / ω``, with ``d`` the last pivot of ``K − ω²M + iωC``) and
the spectrum from shift-invert Arnoldi; the dense path is the reference below it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.model import spectrum as sp
from pipeline.model import stability as st
from pipeline.model.parameters import build_params
from pipeline.model.roots import leading_roots


def _wob_kn(params, system, slope: float) -> float:
    steady = st.steady_state(params, system)
    return float(st.critical_wob_n(params, slope, steady.speed_rad_s)) / 1e3


CASES = [{}, {"top_drive.ki": 0.0}, {"top_drive.controller": "softspeed"},
         {"string.damping_ratio": 0.05}]  # fmt: skip


@pytest.mark.parametrize("n", [7, 20])
@pytest.mark.parametrize("extra", CASES)
def test_controller_mode_critical_wob_matches_dense(n: int, extra: dict) -> None:
    """The controller mode's critical WOB of both paths agrees to 1e-6 kN."""
    params = build_params({"string.n_elements": n, **extra})
    dense = st.torsional_system(params, banded=False)
    banded = st.torsional_system(params, banded=True)
    expected = _wob_kn(params, dense, st.critical_slope(dense))
    assert _wob_kn(params, dense, st.critical_slope(banded)) == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("n", [7, 20])
def test_any_mode_crossing_is_on_the_axis_and_the_first(n: int) -> None:
    """At the banded c* the dense spectrum has an eigenvalue on the imaginary axis
    (|Re λ| < 1e-7 1/s), and half-way between c* and 0 none lies to the right of
    -1e-9 beyond round-off of the near-neutral modes (Re λ < 1e-7)."""
    params = build_params({"string.n_elements": n})
    dense = st.torsional_system(params, banded=False)
    slope = st.critical_slope(st.torsional_system(params, banded=True), None)
    at = st.spectrum(dense, slope).eigenvalues
    assert np.min(np.abs(at.real[np.abs(at.imag) > 0])) < 1e-7
    before = st.spectrum(dense, 0.5 * slope).eigenvalues
    assert np.max(before.real) < 1e-7


@pytest.mark.parametrize("n", [7, 20])
@pytest.mark.parametrize("extra", [*CASES, {"top_drive.kp": 800.0}])
def test_any_mode_critical_wob_matches_dense(n: int, extra: dict) -> None:
    """The WOB at which any mode turns unstable, of both paths, agrees to 1e-6 kN: on an
    undamped string the first mode to cross is the top string mode, lightly damped and
    found by the banded path's mode-by-mode Newton solve, not by its frequency scan."""
    params = build_params({"string.n_elements": n, **extra})
    dense = st.torsional_system(params, banded=False)
    banded = st.torsional_system(params, banded=True)
    expected = _wob_kn(params, dense, st.critical_slope(dense, None))
    found = _wob_kn(params, dense, st.critical_slope(banded, None))
    assert found == pytest.approx(expected, abs=1e-6)


@pytest.mark.slow
def test_any_mode_critical_wob_matches_dense_at_100_elements() -> None:
    """The brief's top mesh, undamped (its 100 string modes all cross within 3e-4 N m s/rad
    of each other, 1e-14 1/s from neutral: where the dense path needs its polish): any
    mode's critical WOB to 1e-6 kN. (Measured at 50 and 100 elements, with and without
    integral action and under SoftSpeed: within 4e-9 kN; 20 s each, so one here.)"""
    test_any_mode_critical_wob_matches_dense(100, {})


def test_the_mode_by_mode_solve_finds_what_the_scan_misses() -> None:
    """The undamped 7-element string's top mode (23.72 rad/s) crosses where ``Re d``
    changes sign within a band narrower than the scan's spacing: the scan misses it,
    the mode-by-mode solve finds it, and the dense spectrum there has that eigenvalue
    on the imaginary axis (its real part polished on the characteristic equation)."""
    from pipeline.model import receptance as rc

    params = build_params({"string.n_elements": 7})
    system = st.torsional_system(params, banded=True)
    assert system.bands is not None
    top = 23.72
    scanned = rc.scan_crossings(system.bands, system.modes, system.ki)
    assert all(abs(w - top) > 0.5 for _, w in scanned)
    (neg_slope, omega), *_ = [(c, w) for c, w in rc.mode_crossings(system.bands)
                              if abs(w - top) < 0.1]  # fmt: skip
    dense = st.torsional_system(params, banded=False)
    values = st.spectrum(dense, -neg_slope).eigenvalues
    on_axis = values[np.argmin(np.abs(values - 1j * omega))]
    polished, ok = rc.polish(dense.tridiagonal, np.array([on_axis]), np.array([-neg_slope]))
    assert ok[0] and abs(polished[0].real) < 1e-12 and polished[0].imag == pytest.approx(omega)


def test_banded_spectrum_holds_the_leading_eigenvalues() -> None:
    """At 30 elements the banded spectrum's leading eigenvalues and names are the dense ones."""
    params = build_params({"string.n_elements": 30})
    dense = st.torsional_system(params, banded=False)
    banded = st.torsional_system(params, banded=True)
    c = st.steady_state(params, dense).bit_slope
    full, few = st.spectrum(dense, c), st.spectrum(banded, c)
    assert few.eigenvalues.size == sp.BANDED_EIGENVALUES
    np.testing.assert_allclose(few.eigenvalues[:6], full.eigenvalues[:6], rtol=1e-9, atol=1e-12)
    assert few.modes[:6] == full.modes[:6]


@pytest.mark.slow
@pytest.mark.parametrize("extra", CASES[:3])
def test_controller_mode_critical_wob_matches_dense_at_100_elements(extra: dict) -> None:
    """The brief's top mesh: both paths' controller-mode critical WOB agree to 1e-6 kN."""
    test_controller_mode_critical_wob_matches_dense(100, extra)


@pytest.mark.slow
def test_a_thousand_elements_converge_to_the_coarse_mesh() -> None:
    """1 000 elements: the controller mode's critical WOB is the 100-element one to 0.01 kN
    (mesh convergence), and the leading eigenvalue is the controller mode."""
    fine = st.analyze(build_params({"string.n_elements": 1000}))
    coarse = st.analyze(build_params({"string.n_elements": 100}))
    assert fine.critical_wob_kn is not None and coarse.critical_wob_kn is not None
    assert math.isclose(fine.critical_wob_kn, coarse.critical_wob_kn, abs_tol=0.01)
    assert fine.mode == st.CONTROLLER_MODE


@pytest.mark.parametrize(
    "n, extra", [(7, {}), (7, {"top_drive.ki": 0.0}), (30, {"string.damping_ratio": 0.02})]
)
def test_batched_roots_are_the_eigenproblems_roots(n: int, extra: dict) -> None:
    """leading_roots at 500 slopes (both sides of the boundary, c > 0 too): the leading
    eigenvalue, its mode and the controller mode's growth of each point's own
    eigenproblem, to 1e-10 1/s."""
    params = build_params({"string.n_elements": n, **extra})
    system = st.torsional_system(params)
    slopes = np.random.default_rng(3).uniform(-600.0, 200.0, 500)
    roots = leading_roots(system, slopes)
    for k in range(0, slopes.size, 10):
        exact = st.spectrum(system, float(slopes[k]))
        assert abs(roots.leading[k] - exact.eigenvalues[0]) < 1e-10 * max(
            1.0, abs(roots.leading[k])
        )
        assert roots.leading_mode[k] == exact.modes[0]
        control = exact.growth_rate(sp.CONTROLLER_MODE)
        assert roots.controller[k].real == pytest.approx(control, abs=1e-10)


def test_a_stability_study_stores_what_each_point_alone_gives(tmp_path) -> None:
    """The batched stability study's rows against the per-point record (the reference):
    growth, frequency, mode, controller growth and critical WOBs alike."""
    from pipeline.execution.linear_maps import _batched_records, stability_record
    from pipeline.study import parse_study

    spec = parse_study(
        "name: s\nanalysis: stability\nbase: {string.n_elements: 12}\n"
        "grid: {rock.wob_kn: {linspace: [60, 200, 15]}, top_drive.target_rpm: [40, 120, 200]}\n"
    )
    batched = _batched_records(list(spec.runs), {})
    assert set(batched) == {run.run_id for run in spec.runs}
    for run in spec.runs:
        alone = stability_record(run, {}).metrics
        together = batched[run.run_id].metrics
        assert together["mode"] == alone["mode"]
        for name in ("growth_rate_1_s", "frequency_rad_s", "controller_growth_rate_1_s"):
            assert together[name] == pytest.approx(alone[name], abs=1e-10), name
        for name in ("critical_wob_kn", "critical_wob_any_kn", "bit_slope_n_m_s"):
            assert together[name] == alone[name], name
