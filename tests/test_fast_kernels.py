"""Compiled kernels (pipeline.model.fast): closed-form checks of every compiled integrator,
then the right-hand side, history samples, time derivative and shifted solves against the
reference model, the method registry and choice, and the failure statuses.

Closed-form problem: the model itself made linear, with no bit torque (``a4 = a5 = 0``) and
the linear ROP law while the bit turns forwards, so ``ẏ = J y + c0 + c1 t + c2 sin(ω t)``
with ``J`` the exact Jacobian (``DrillStringODE.jacobian``) and the forcing read off the
reference right-hand side. Its solution is ``expm(B t) z0`` for the augmented state
``z = [y, 1, t, sin ωt, cos ωt]``. Errors are max norms with component ``i`` scaled by
``max_t |y_i(t)| + 1e-3``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np
import pytest
import scipy.linalg

from pipeline.errors import SimulationError
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.fast import choose_method, driver, stiffness_ratio
from pipeline.model.fast import kernels as kn
from pipeline.model.fast import layout as lo
from pipeline.model.methods import FAST_METHODS, INTEGRATORS
from pipeline.model.parameters import build_params
from pipeline.model.result import TIMESERIES_NAMES
from pipeline.model.simulate import simulate
from tests._states import drilling_state

#: Everything the kernels read switched on: excitation, axial feedback, Rayleigh damping.
LOADED = {
    "excitation.amplitude_kn": 25.0,
    "excitation.frequency_rad_s": 1.1,
    "top_drive.kd": 1e4,
    "string.damping_ratio": 0.05,
}

#: The linear model: bit torque off, linear ROP law; the bit speeds up from 70 towards 100 RPM.
LINEAR = {
    "rock.a4_n_rad": 0.0,
    "rock.a5_n_m": 0.0,
    "rock.rop_law": "linear",
    "excitation.amplitude_kn": 25.0,
    "excitation.frequency_rad_s": 3.0,
    "top_drive.kd": 1e4,
    "string.damping_ratio": 0.02,
}

#: The stiff model of the accuracy gate: stiffness-proportional damping on a fine mesh.
STIFF = {"string.damping_model": "stiffness", "string.damping_ratio": 0.02, "string.n_elements": 30}

DURATION_S = 2.0
#: Output samples every 0.0737 s (between steps for every fixed step below), then t = 2 s.
SAMPLE_TIMES = np.r_[np.arange(28) * 0.0737, DURATION_S]
FIXED_STEPS = (100, 200, 400, 800)


#: The compiled methods, by kernel family, with their registered order.
COMPILED = [name for name in FAST_METHODS if name != "fast"]


@dataclass(frozen=True)
class LinearProblem:
    ode: DrillStringODE
    packed: lo.Packed
    jac: np.ndarray  #: (n, n) the exact, constant Jacobian
    exact: np.ndarray  #: (n, samples) the closed-form states at ``times``
    exact_out: np.ndarray  #: (outputs, samples) the reported histories of those states
    times: np.ndarray
    scale: np.ndarray  #: (n,) per-component error scale
    out_scale: np.ndarray  #: (outputs,) per-history error scale
    forcing: tuple[np.ndarray, np.ndarray, np.ndarray]  #: c0, c1, c2

    def error(self, y: np.ndarray, column: int) -> float:
        return float(np.max(np.abs(y - self.exact[:, column]) / self.scale))


def _linear_problem(overrides: dict[str, object], times: np.ndarray) -> LinearProblem:
    params = build_params({**LINEAR, **overrides})
    ode = DrillStringODE(params)
    y0 = ode.initial_state()
    jac = ode.jacobian(0.0, y0).toarray()
    omega = params.excitation.frequency_rad_s
    probes = (0.3, 1.1, 2.7)
    basis = np.array([[1.0, t, np.sin(omega * t)] for t in probes])
    values = np.array([ode.rhs(t, y0) - jac @ y0 for t in probes])
    c0, c1, c2 = np.linalg.solve(basis, values)
    n = y0.size
    big = np.zeros((n + 4, n + 4))
    big[:n, :n] = jac
    big[:n, n], big[:n, n + 1], big[:n, n + 2] = c0, c1, c2
    big[n + 1, n] = 1.0
    big[n + 2, n + 3], big[n + 3, n + 2] = omega, -omega
    z0 = np.r_[y0, 1.0, 0.0, 0.0, 1.0]
    exact = np.array([(scipy.linalg.expm(big * t) @ z0)[:n] for t in times]).T
    series = ode.outputs(times, exact)
    exact_out = np.array([series[name] for name in TIMESERIES_NAMES])
    scale = np.max(np.abs(exact), axis=1) + 1e-3
    out_scale = np.max(np.abs(exact_out), axis=1) + 1e-3
    return LinearProblem(
        ode, lo.pack(ode), jac, exact, exact_out, times, scale, out_scale, (c0, c1, c2)
    )


@pytest.fixture(scope="module")
def linear() -> LinearProblem:
    return _linear_problem({}, SAMPLE_TIMES)


def _integrate(
    prob: LinearProblem,
    method: str,
    *,
    steps: int = 0,
    rtol: float = 1e6,
    atol: float = 1e6,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """Run a compiled method over ``prob.times``: ``(status, final y, histories, counters)``.

    ``steps > 0`` forces ``steps`` equal steps (one per call, the step size reset before
    each, tolerances so loose that every step is accepted); else adaptive from h = 1e-3 s.
    """
    pk = prob.packed
    kernel, extra = driver.kernel_of(INTEGRATORS[method])
    y = prob.ode.initial_state()
    t_out, t_end = prob.times, float(prob.times[-1])
    counters = np.zeros(lo.N_COUNTERS, dtype=np.int64)
    out = np.full((lo.N_OUTPUTS, t_out.size), np.nan)
    f = np.empty(y.size)
    kn.rhs(0.0, y, f, pk.par, pk.coef, pk.idx)
    kn.sample(0.0, y, pk.par, pk.coef, pk.idx, out, 0)
    h = t_end / steps if steps else 1e-3
    state = np.zeros(lo.STATE_SLOTS)
    state[lo.T_END], state[lo.H], state[lo.NEXT_SAMPLE], state[lo.ERR_OLD] = t_end, h, 1, 1e-4
    status = lo.STATUS_RUNNING
    for _ in range(steps + 5 if steps else 1):
        if steps:
            state[lo.H] = h
        chunk = 1 if steps else 10**6
        status = kernel(
            state,
            y,
            f,
            t_out,
            out,
            pk.sampled,
            pk.par,
            pk.coef,
            pk.idx,
            rtol,
            atol,
            chunk,
            counters,
            np.empty((lo.MAX_EVENTS, lo.N_EVENT_COLUMNS)),
            *extra,
        )
        if status != lo.STATUS_RUNNING:
            break
    return status, y, out, counters


def _dense_error(prob: LinearProblem, out: np.ndarray) -> float:
    """Largest scaled error of the histories over the samples strictly inside (0, t_end)."""
    inner = slice(1, prob.times.size - 1)
    return float(np.max(np.abs(out[:, inner] - prob.exact_out[:, inner]) / prob.out_scale[:, None]))


def _slope(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


# ------------------------------------------------------------------ closed-form integrator tests
def test_linear_problem_is_the_model(linear: LinearProblem) -> None:
    """The closed form applies: the reference rhs equals J y + c0 + c1 t + c2 sin ωt at three
    random states (relative 1e-10), and the exact bit speed stays above 7 rad/s over the run,
    so the ROP law's clipping gate stays open."""
    ode = linear.ode
    omega = ode.params.excitation.frequency_rad_s
    c0, c1, c2 = linear.forcing
    for seed in range(3):
        y = drilling_state(ode, seed)
        t = 0.7 + seed
        expected = linear.jac @ y + c0 + c1 * t + c2 * np.sin(omega * t)
        got = ode.rhs(t, y)
        assert np.max(np.abs(got - expected)) <= 1e-10 * np.max(np.abs(got))
    assert np.min(linear.exact[ode.layout.twist_rate]) > 7.0


@pytest.mark.parametrize("method", COMPILED)
def test_fixed_step_order(linear: LinearProblem, method: str) -> None:
    """Fixed steps h = 2 s / {100, 200, 400, 800}: the global error at t = 2 s falls like h^p
    with p the registered order ± 10 %: 5 for DOPRI5, 4 for RODAS4, 3 for ROS34PW2."""
    order = INTEGRATORS[method].order
    errors = []
    for n in FIXED_STEPS:
        status, y, _, counters = _integrate(linear, method, steps=n)
        assert status == lo.STATUS_DONE
        assert counters[lo.REJECTED] == 0
        assert n <= counters[lo.STEPS] <= n + 1  # + 1: a round-off remainder at the end
        errors.append(linear.error(y, -1))
    fitted = _slope([1.0 / n for n in FIXED_STEPS], errors)
    assert abs(fitted - order) < 0.1 * order, (errors, fitted)


@pytest.mark.parametrize("method", COMPILED)
def test_dense_output_order(linear: LinearProblem, method: str) -> None:
    """Histories sampled between steps (every 0.0737 s) at fixed h = 2 s / {100 … 800}: the
    largest error of every reported history against the closed form (``outputs`` of the
    exact states) falls like h^p, p at least the interpolant's registered order − 0.3 and
    at most the method's order + 0.5 (DOPRI5's order-4 extension, the Rosenbrock methods'
    cubic Hermite); the sample at t = 2 s is that of the final state."""
    info = INTEGRATORS[method]
    errors = []
    for n in FIXED_STEPS:
        _, y, out, _ = _integrate(linear, method, steps=n)
        last = np.empty((lo.N_OUTPUTS, 1))
        pk = linear.packed
        kn.sample(float(linear.times[-1]), y, pk.par, pk.coef, pk.idx, last, 0)
        np.testing.assert_allclose(out[:, -1], last[:, 0], rtol=1e-12, atol=1e-14)
        errors.append(_dense_error(linear, out))
    fitted = _slope([1.0 / n for n in FIXED_STEPS], errors)
    assert info.dense_order - 0.3 < fitted < info.order + 0.5, (errors, fitted)


@pytest.mark.parametrize("method", COMPILED)
def test_adaptive_error_proportional_to_tolerance(linear: LinearProblem, method: str) -> None:
    """Adaptive runs at rtol = 1e-6, 1e-8, 1e-10 (atol = rtol / 100): the error of the
    histories sampled between steps is below 100 × rtol (the global error of a local-error
    control) and falls like rtol^q, q in [0.8, 1.25]."""
    tolerances = [1e-6, 1e-8, 1e-10]
    errors = []
    for tol in tolerances:
        status, _, y_out, _ = _integrate(linear, method, rtol=tol, atol=tol / 100)
        assert status == lo.STATUS_DONE
        errors.append(_dense_error(linear, y_out))
        assert errors[-1] < 100 * tol, (tol, errors[-1])
    assert 0.8 < _slope(tolerances, errors) < 1.25, errors


def test_rosenbrock_stable_where_dopri5_is_not() -> None:
    """Stiff linear model (stiffness damping ζ = 0.02, 30 elements, eigenvalues down to
    ≈ −670 /s), 100 fixed steps of 0.01 s to t = 1 s (h |λ|max ≈ 6.7, beyond DOPRI5's
    stability limit ≈ 3.3): RODAS4 and ROS34PW2 (L-stable) end within 1e-4 of the closed
    form, DOPRI5 blows up (error > 1e3, or a failure status)."""
    prob = _linear_problem(STIFF, np.array([0.0, 1.0]))
    assert np.min(np.linalg.eigvals(prob.jac).real) < -600.0
    for method in ("fast-rosenbrock", "fast-ros34pw2"):
        assert INTEGRATORS[method].l_stable
        status, y, _, _ = _integrate(prob, method, steps=100)
        assert status == lo.STATUS_DONE
        assert prob.error(y, -1) < 1e-4, method
    status, y, _, _ = _integrate(prob, "fast-rk", steps=100)
    assert status != lo.STATUS_DONE or not prob.error(y, -1) <= 1e3


# ---------------------------------------------------------------- kernels vs the reference model
@pytest.mark.parametrize("rop_law", ["linear", "regularized"])
@pytest.mark.parametrize(
    ("mass_matrix", "damping_model", "n_elements"),
    [
        ("consistent", "rayleigh", 7),
        ("lumped", "rayleigh", 7),
        ("consistent", "stiffness", 7),
        ("consistent", "rayleigh", 30),
        ("lumped", "stiffness", 30),
    ],
)
def test_rhs_matches_reference(
    rop_law: str, mass_matrix: str, damping_model: str, n_elements: int
) -> None:
    """``kernels.rhs`` equals ``DrillStringODE.rhs`` (entry-wise, relative 1e-12 of the
    largest entry of each block) and returns its dynamic WOB (relative 1e-13), with
    excitation, kd = 1e4 and ζ = 0.05, at random drilling states and at states with the bit
    turning backwards (−3 rad/s: ROP clipped to 0), at rest, and at 0.1 rad/s."""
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
    pk = lo.pack(ode)
    lay = ode.layout
    blocks = [lay.axial, lay.twist, lay.axial_rate, lay.twist_rate, slice(lay.penetration, None)]
    for seed, bit in [(0, None), (1, None), (2, -3.0), (3, 0.0), (4, 0.1)]:
        y = drilling_state(ode, seed, bit)
        t = 1.3 + 2.1 * seed
        out = np.empty(lay.size)
        wob = kn.rhs(t, y, out, pk.par, pk.coef, pk.idx)
        expected = ode.rhs(t, y)
        for block in blocks:
            size = np.max(np.abs(expected[block]))
            assert np.max(np.abs(out[block] - expected[block])) <= 1e-12 * size + 1e-300
        if bit is not None and bit < 0:
            assert out[lay.penetration] == 0.0
        wob_ref = float(ode.wob_n(y, ode.axial_acceleration(t, y)))
        assert wob == pytest.approx(wob_ref, rel=1e-13)
        assert kn.wob_at(t, y, pk.par, pk.coef, pk.idx) == pytest.approx(wob_ref, rel=1e-13)


@pytest.mark.parametrize("n_elements", [1, 2, 7, 30])
@pytest.mark.parametrize("rop_law", ["linear", "regularized"])
def test_sample_matches_reference_outputs(rop_law: str, n_elements: int) -> None:
    """``kernels.sample`` writes every reported history of ``DrillStringODE.outputs`` (relative
    1e-12 of each history's size) at random drilling states and a backward-turning bit,
    reading only ``layout.sampled_components`` (the other components set to NaN), and the
    rhs equals the reference on the coarsest meshes too (1 and 2 elements)."""
    params = build_params({**LOADED, "rock.rop_law": rop_law, "string.n_elements": n_elements})
    ode = DrillStringODE(params)
    pk = lo.pack(ode)
    for seed, bit in [(0, None), (1, None), (2, -3.0)]:
        y = drilling_state(ode, seed, bit)
        t = 0.4 + seed
        partial = np.full_like(y, np.nan)
        partial[pk.sampled] = y[pk.sampled]
        out = np.empty((lo.N_OUTPUTS, 1))
        kn.sample(t, partial, pk.par, pk.coef, pk.idx, out, 0)
        expected = ode.outputs(np.array([t]), y[:, None])
        for row, name in enumerate(TIMESERIES_NAMES):
            size = abs(float(expected[name][0])) + 1e-300
            assert abs(out[row, 0] - expected[name][0]) <= 1e-12 * max(size, 1e-6), name
        f = np.empty(y.size)
        kn.rhs(t, y, f, pk.par, pk.coef, pk.idx)
        np.testing.assert_allclose(f, ode.rhs(t, y), rtol=1e-11, atol=1e-11 * np.abs(f).max())


@pytest.mark.parametrize("n_elements", [1, 2, 7, 30])
def test_linear_wob_of_a_locked_bit_is_the_sweep(n_elements: int) -> None:
    """DOPRI5 samples a locked bit's WOB as ``static − (F·a + Σ g_q y_q)`` with the gains of
    ``reaction_gains``: at random states and top forces this equals the forward sweep
    (``bit_row_reaction``, relative 1e-13 of the static WOB), and the components read
    per sample plus the axial block are exactly ``layout.sampled_components``."""
    params = build_params({**LOADED, "string.n_elements": n_elements})
    ode = DrillStringODE(params)
    pk = lo.pack(ode)
    read, axial = kn.linear_sample_components(pk.idx)
    assert sorted({*read.tolist(), *axial.tolist()}) == pk.sampled.tolist()
    assert len(set(read.tolist()) & set(axial.tolist())) == 1  # the top's axial rate
    gains = np.empty(axial.size)
    force_gain = kn.reaction_gains(pk.par, pk.coef, pk.idx, axial, gains, ode.layout.size)
    static = pk.par[lo.WOB_STATIC]
    for seed in range(4):
        y = drilling_state(ode, seed, None)
        force = 1e4 * (seed - 1.5)
        sweep = kn.bit_row_reaction(force, y, pk.par, pk.coef, pk.idx)
        linear = force_gain * force + float(gains @ y[axial])
        assert abs(linear - sweep) <= 1e-13 * abs(static)
        t = 0.3 + seed
        wob = kn.wob_at(t, y, pk.par, pk.coef, pk.idx)
        top = kn.top_force_at(t, y, pk.par, pk.idx)
        assert wob == static - kn.bit_row_reaction(top, y, pk.par, pk.coef, pk.idx)


@pytest.mark.parametrize("n_elements", [7, 30])
@pytest.mark.parametrize("rop_law", ["linear", "regularized"])
def test_time_derivative_matches_finite_differences(rop_law: str, n_elements: int) -> None:
    """``kernels.time_derivative`` (excitation −Aω cos ωt, the PI ramp k_i Ω_r, and both through
    the WOB into the bit torque and the ROP) equals a 4-point central difference of
    ``kernels.rhs`` in t (δ = 0.01 s) at 2 random states: the position rows exactly 0, the
    axial and torsional rate rows and the ROP row each within 1e-6 of their largest entry,
    plus the differences' round-off, 1e-12 of the block's largest rhs entry (at 30 elements
    the top excitation barely reaches the bit: ∂ROP/∂t ≈ 1e-22 there, ≈ 1e-8 at 7)."""
    params = build_params({**LOADED, "rock.rop_law": rop_law, "string.n_elements": n_elements})
    ode = DrillStringODE(params)
    pk = lo.pack(ode)
    par, coef, idx = pk.par, pk.coef, pk.idx
    lay = ode.layout
    n = lay.size
    delta = 1e-2
    for seed in range(2):
        y = drilling_state(ode, seed)
        t = 3.7 + seed
        f_t = np.empty(n)
        wob = kn.rhs(t, y, np.empty(n), par, coef, idx)
        sens = np.array(kn.bit_sensitivities(y, wob, par, idx))
        kn.time_derivative(t, sens, par, coef, idx, f_t)
        f = {0: np.empty(n)}
        kn.rhs(t, y, f[0], par, coef, idx)
        for k in (-2, -1, 1, 2):
            f[k] = np.empty(n)
            kn.rhs(t + k * delta, y, f[k], par, coef, idx)
        fd = (f[-2] - 8 * f[-1] + 8 * f[1] - f[2]) / (12 * delta)
        assert np.all(f_t[: lay.axial_rate.start] == 0.0)
        for block in (lay.axial_rate, lay.twist_rate, slice(lay.penetration, None)):
            allowed = 1e-6 * np.max(np.abs(fd[block])) + 1e-12 * np.max(np.abs(f[0][block]))
            assert np.max(np.abs(f_t[block] - fd[block])) <= allowed
        if n_elements == 7:  # the bit rows feel the excitation through the WOB
            assert abs(f_t[lay.penetration]) > 1e-9


@pytest.mark.parametrize("s", [1e-3, 1e-2, 5e-2])
@pytest.mark.parametrize(
    ("mass_matrix", "damping_model", "rop_law", "n_elements"),
    [
        ("consistent", "rayleigh", "linear", 7),
        ("lumped", "rayleigh", "regularized", 7),
        ("consistent", "stiffness", "regularized", 7),
        ("consistent", "rayleigh", "linear", 30),
        ("lumped", "stiffness", "linear", 30),
        ("consistent", "rayleigh", "linear", 1),
    ],
)
def test_solve_shifted_matches_dense_solve(
    mass_matrix: str, damping_model: str, rop_law: str, n_elements: int, s: float
) -> None:
    """``solve_shifted`` (O(N) block elimination with the shifted Thomas factors of the
    Rosenbrock step) solves (I − s J) x = b with J = ``DrillStringODE.jacobian`` at a random
    drilling state: equal to ``numpy.linalg.solve`` within 1e-10 of max |x| (exact up to
    the 1e-11 band truncation of the inverse mass at 30 elements; measured ≤ 6e-13), with
    excitation, kd = 1e4 and ζ = 0.05, for a random b."""
    params = build_params(
        {
            **LOADED,
            "string.mass_matrix": mass_matrix,
            "rock.rop_law": rop_law,
            "string.damping_model": damping_model,
            "string.n_elements": n_elements,
        }
    )
    ode = DrillStringODE(params)
    pk = lo.pack(ode)
    n = ode.layout.size
    y = drilling_state(ode, 5)
    t = 2.9
    f = np.empty(n)
    wob = kn.rhs(t, y, f, pk.par, pk.coef, pk.idx)
    sens = np.array(kn.bit_sensitivities(y, wob, pk.par, pk.idx))
    fac = np.empty((ode.layout.n_torsion, lo.N_SHIFTED))
    kn.shifted_factor(s, sens[0], pk.par, pk.coef, pk.idx, fac)
    b = np.random.default_rng(11).normal(size=n)
    x = np.empty(n)
    kn.solve_shifted(b, x, s, sens, pk.par, pk.coef, pk.idx, fac)
    expected = np.linalg.solve(np.eye(n) - s * ode.jacobian(t, y).toarray(), b)
    assert np.max(np.abs(x - expected)) <= 1e-10 * np.max(np.abs(expected))


# ------------------------------------------------------------------------ method choice, failures
def test_choose_method() -> None:
    """``fast`` resolves to ``fast-rosenbrock`` for the stiff case (stiffness damping ζ = 0.02,
    30 elements: stiffness ratio ≈ 4.1 > 1) and to ``fast-rk`` at the reference point (ratio
    ≈ 0.24, highest frequency bound ≈ 41 rad/s at 7 elements); an explicit fast method is
    kept as asked."""
    stiff = DrillStringODE(build_params(STIFF))
    reference = DrillStringODE(build_params({}))
    assert stiffness_ratio(stiff) > driver.STIFFNESS_RATIO_THRESHOLD > stiffness_ratio(reference)
    assert choose_method(stiff, "fast") == "fast-rosenbrock"
    assert choose_method(reference, "fast") == "fast-rk"
    assert choose_method(stiff, "fast-rk") == "fast-rk"
    assert choose_method(reference, "fast-rosenbrock") == "fast-rosenbrock"
    result = simulate(build_params({**STIFF, "simulation.duration_s": 1.0}))
    assert result.method == "fast-rosenbrock"


def test_choose_method_on_fine_meshes() -> None:
    """Undamped (not stiff), the explicit method's steps follow the highest frequency: past
    ``FREQUENCY_SWITCH_RAD_S`` (100 elements, bound ≈ 590 rad/s) ``fast`` takes Rosenbrock,
    below it (80 elements, ≈ 470 rad/s) DOPRI5."""
    fine = DrillStringODE(build_params({"string.n_elements": 100}))
    medium = DrillStringODE(build_params({"string.n_elements": 80}))
    assert stiffness_ratio(fine) < driver.STIFFNESS_RATIO_THRESHOLD
    assert driver.highest_frequency_rad_s(fine) > driver.FREQUENCY_SWITCH_RAD_S
    assert driver.highest_frequency_rad_s(medium) < driver.FREQUENCY_SWITCH_RAD_S
    assert choose_method(fine, "fast") == "fast-rosenbrock"
    assert choose_method(medium, "fast") == "fast-rk"


@pytest.mark.parametrize("method", ["fast-rk", "fast-rosenbrock"])
def test_divergence_is_a_failed_result(method: str) -> None:
    """A divergence limit of 150 RPM (the reference limit cycle peaks at ≈ 202 RPM) ends the run
    as ``failed`` with ``diverged: a rotary speed exceeded 150 RPM at t = …``, keeping the
    samples up to then (all below ≈ 150 RPM); ``throw=True`` raises SimulationError."""
    params = build_params({"simulation.divergence_rpm": 150.0, "simulation.method": method})
    result = simulate(params, throw=False)
    assert result.status == "failed" and not result.ok
    assert result.message.startswith("diverged: a rotary speed exceeded 150 RPM at t = ")
    t_fail = float(result.message.rsplit("= ", 1)[1].removesuffix(" s"))
    t_s = result.timeseries["t_s"]
    assert 0.0 < t_fail < params.simulation.duration_s
    assert t_s.size > 0 and t_s[-1] <= t_fail + 1e-9
    assert np.max(np.abs(result.timeseries["bit_rpm"])) < 151.0
    with pytest.raises(SimulationError, match="diverged"):
        simulate(params)


@pytest.mark.parametrize("method", ["fast-rk", "fast-rosenbrock"])
def test_time_limit_is_a_timeout_message(monkeypatch: pytest.MonkeyPatch, method: str) -> None:
    """With a first call of 10 steps, a 1e-9 s wall-time limit ends the run as failed with
    ``TimeoutError: run exceeded its 1e-09 s wall-time limit`` after those 10 steps, and
    the result keeps the histories sampled until then."""
    monkeypatch.setattr(driver, "FIRST_CHUNK_STEPS", 10)
    result = simulate(build_params({"simulation.method": method}), throw=False, time_limit_s=1e-9)
    assert result.status == "failed"
    assert result.message == "TimeoutError: run exceeded its 1e-09 s wall-time limit"
    assert result.n_steps == 10
    t_s = result.timeseries["t_s"]
    assert t_s.size > 1 and set(result.timeseries) == set(TIMESERIES_NAMES)
    assert all(values.size == t_s.size for values in result.timeseries.values())


@pytest.mark.slow
def test_time_limit_is_enforced_within_a_second() -> None:
    """A fine-mesh run that needs far longer (400 elements, 10⁴ s of drilling on DOPRI5)
    with a 1.5-s limit fails as timed out within 1.5 s + 1 s of wall time."""
    params = build_params(
        {
            "string.n_elements": 400,
            "simulation.duration_s": 10_000.0,
            "simulation.method": "fast-rk",
            "simulation.output_dt_s": 1.0,
        }
    )
    simulate(build_params({"simulation.duration_s": 0.1, "simulation.method": "fast-rk"}))
    started = time.perf_counter()
    result = simulate(params, throw=False, time_limit_s=1.5)
    elapsed = time.perf_counter() - started
    assert result.message.startswith("TimeoutError")
    assert 1.5 <= elapsed < 2.5


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("method", ["fast-rk", "fast-rosenbrock"])
def test_non_finite_start_fails_instead_of_hanging(method: str) -> None:
    """An initial speed of 1e300 RPM overflows the first right-hand side (a NaN first step):
    the run ends at once as failed with ``non-finite state`` (it used to loop for ever;
    the 60 s limit only guards the test)."""
    params = build_params(
        {
            "simulation.initial_rpm": 1e300,
            "simulation.divergence_rpm": 1e308,
            "simulation.method": method,
        }
    )
    result = simulate(params, throw=False, time_limit_s=60.0)
    assert result.status == "failed"
    assert result.message == "non-finite state"


@pytest.mark.parametrize("method", COMPILED)
def test_nan_state_stops_with_a_failure_status(linear: LinearProblem, method: str) -> None:
    """A NaN in the state mid-run: every step is rejected and the kernel returns the
    non-finite status within 200 steps, not ``running``; no step is accepted."""
    pk = linear.packed
    lay = linear.ode.layout
    y = linear.ode.initial_state()
    y[lay.twist_rate.start + 2] = np.nan
    counters = np.zeros(lo.N_COUNTERS, dtype=np.int64)
    t_out = np.array([0.0, 1.0])
    out = np.empty((lo.N_OUTPUTS, 2))
    f = np.empty(y.size)
    kn.rhs(0.0, y, f, pk.par, pk.coef, pk.idx)
    state = np.zeros(lo.STATE_SLOTS)
    state[lo.T_END], state[lo.H], state[lo.NEXT_SAMPLE], state[lo.ERR_OLD] = 1.0, 0.01, 1, 1e-4
    kernel, extra = driver.kernel_of(INTEGRATORS[method])
    status = kernel(
        state,
        y,
        f,
        t_out,
        out,
        pk.sampled,
        pk.par,
        pk.coef,
        pk.idx,
        1e-6,
        1e-8,
        200,
        counters,
        np.empty((lo.MAX_EVENTS, lo.N_EVENT_COLUMNS)),
        *extra,
    )
    assert status == lo.STATUS_NONFINITE
    assert counters[lo.STEPS] == 0 and counters[lo.REJECTED] > 0


def test_registry_and_layout() -> None:
    """Every compiled row of the registry has a kernel (and a tableau when it names one)
    and is a ``simulation.method`` choice; the history rows of the layout are the model's
    history names, in order; the state slots of ``pack`` are the model's ``StateLayout``."""
    for name in COMPILED:
        kernel, _ = driver.kernel_of(INTEGRATORS[name])
        assert callable(kernel)
    rows = [
        lo.OUT_T,
        lo.OUT_TOP_RPM,
        lo.OUT_BIT_RPM,
        lo.OUT_TOP_ANGLE,
        lo.OUT_BIT_ANGLE,
        lo.OUT_TOP_TORQUE,
        lo.OUT_TOB,
        lo.OUT_WOB,
        lo.OUT_HOOK,
        lo.OUT_ROP,
        lo.OUT_PENETRATION,
        lo.OUT_BIT_LIFT,
        lo.OUT_FRICTION,
    ]
    assert rows == list(range(len(TIMESERIES_NAMES))) == list(range(lo.N_OUTPUTS))
    ode = DrillStringODE(build_params({"string.n_elements": 5}))
    idx, lay = lo.pack(ode).idx, ode.layout
    assert (idx[lo.AXIAL], idx[lo.TWIST], idx[lo.AXIAL_RATE], idx[lo.TWIST_RATE]) == (
        lay.axial.start,
        lay.twist.start,
        lay.axial_rate.start,
        lay.twist_rate.start,
    )
    assert (idx[lo.PENETRATION], idx[lo.STATE_SIZE]) == (lay.penetration, lay.size)


def test_assembly_key_holds_everything_assemble_reads() -> None:
    """Runs that share ``driver.assembly_key`` share one assembly: changing any parameter
    outside the key (each in turn: numbers × 1.3 + 0.1, another choice) leaves every
    matrix and the static state of ``assemble`` bit for bit unchanged (so every parameter
    that changes them is in the key)."""
    from pipeline.errors import ParameterError
    from pipeline.model.assembly import assemble
    from pipeline.model.parameters import PARAMETERS

    base = build_params({"string.damping_ratio": 0.02})

    def arrays(params) -> list[np.ndarray]:  # type: ignore[no-untyped-def]
        a = assemble(params)
        blocks = (a.axial_full, a.axial, a.torsion)
        out = [a.static_displacement_m, a.gravity_load_n,
               np.array([a.static_hook_load_n, a.element_length_m])]  # fmt: skip
        for blk in blocks:
            for m in (blk.mass, blk.stiffness, blk.damping):
                out += [m.diag, m.off]
        return out

    reference = arrays(base)
    for name, spec in PARAMETERS.items():
        if spec.choices:
            value: object = next(c for c in spec.choices if c != spec.default)
        elif name == "string.element_length_m":  # 0.1 m would make 30 000 elements
            value = 500.0
        elif spec.type is tuple:  # string.sections
            value = [{"name": "pipe", "length_m": 3000, "od_mm": 127, "id_mm": 100}]
        elif spec.type is int:
            value = int(spec.default) + 1
        else:
            value = float(spec.default) * 1.3 + 0.1
        try:
            changed = base.with_overrides({name: value})
        except ParameterError:
            continue
        same_key = driver.assembly_key(changed) == driver.assembly_key(base)
        pairs = zip(arrays(changed), reference, strict=True)
        same_arrays = all(np.array_equal(x, y) for x, y in pairs)
        assert same_arrays or not same_key, name


def test_numba_cache_falls_back_when_nothing_is_writable(
    monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:  # type: ignore[no-untyped-def]
    """With ``NUMBA_CACHE_DIR`` unset and neither the install's ``__pycache__`` nor the user's
    cache folder writable (a read-only install, no home), ``cache.configure`` points numba
    at a folder in the temporary directory; with one of them writable it keeps numba's.
    Either way the kernels sit in the sub-folder of the model's source digest."""
    from pipeline.model.fast import cache

    digest_folder = cache.DIGEST_PREFIX + cache.source_digest()
    monkeypatch.setattr(cache, "_CONFIGURED", [])  # this process's own choice, restored after
    monkeypatch.delenv(cache.CACHE_ENV, raising=False)
    monkeypatch.setattr(cache.tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(cache, "_usable", lambda directory: False)
    folder = cache.configure()
    assert folder == tmp_path / f"pipeline-numba-cache-{os.getuid()}" / digest_folder
    assert folder.is_dir() and os.environ[cache.CACHE_ENV] == str(folder)
    monkeypatch.delenv(cache.CACHE_ENV)
    monkeypatch.setattr(cache, "_usable", lambda directory: True)
    assert cache.configure() == cache.PACKAGE_DIR / "__pycache__" / digest_folder
    assert cache.configure() == cache.PACKAGE_DIR / "__pycache__" / digest_folder  # a worker


def test_numba_cache_folder_changes_with_any_model_source(
    monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:  # type: ignore[no-untyped-def]
    """numba checks a kernel only against its own file; an edit to an inlined callee in
    another model module (here a copy of the model tree with one byte added to
    ``contact.py``) must give another digest, so stale kernels are never loaded; the
    digest is a pure function of the sources."""
    import shutil

    from pipeline.model.fast import cache

    copy = tmp_path / "model"
    shutil.copytree(cache.MODEL_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "MODEL_DIR", copy)
    before = cache.source_digest()
    assert cache.source_digest() == before
    with open(copy / "contact.py", "a") as handle:
        handle.write("\n")
    assert cache.source_digest() != before


@pytest.mark.slow
def test_simulate_without_a_home(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``HOME=/nonexistent pipeline simulate`` with no ``NUMBA_CACHE_DIR`` exits 0 and prints
    its metrics table."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["HOME"] = "/nonexistent"
    env.pop("XDG_CACHE_HOME", None)
    done = subprocess.run(
        [sys.executable, "-m", "pipeline", "simulate", "--set", "simulation.duration_s=5"],
        env=env, capture_output=True, text=True, check=False, cwd=tmp_path, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "rop_mean_m_h" in done.stdout


def test_warm_builds_every_compiled_method() -> None:
    """``cache.warm`` runs every compiled method of the registry once, and the metrics'
    reductions, and afterwards the cache holds every top-level kernel (``cache_is_built``)."""
    from pipeline.model.fast import cache

    seconds = cache.warm()
    assert set(seconds) == {*COMPILED, "reductions"}
    assert cache.cache_is_built()


def test_missing_cache_is_logged_and_built_once_under_the_lock(
    monkeypatch: pytest.MonkeyPatch, tmp_path, caplog: pytest.LogCaptureFixture
) -> None:  # type: ignore[no-untyped-def]
    """A process that finds no compiled kernels says so in the log, takes the cache folder's
    lock and builds them; one that finds them built by another process while it waited
    for the lock builds nothing (so a node's workers compile once between them)."""
    import logging

    from pipeline.model.fast import cache

    built: list[int] = []
    states = iter([False, False])  # before the lock, and again under it: build
    monkeypatch.setattr(cache, "_READY", False)
    monkeypatch.setattr(cache, "cache_is_built", lambda: next(states))
    monkeypatch.setattr(cache, "cache_folder", lambda: tmp_path)
    monkeypatch.setattr(cache, "warm", lambda: built.append(1) or {"fast-rk": 1.0})
    modules: list[object] = []
    monkeypatch.setattr(cache, "kernels_folder", lambda: tmp_path)
    monkeypatch.setattr(cache, "build_module", lambda folder: modules.append(folder) or (9.0, ""))
    with caplog.at_level(logging.WARNING, logger="pipeline.model.fast"):
        cache.ensure_compiled()
        cache.ensure_compiled()  # once per process
    assert built == [1]
    assert modules == [tmp_path]  # and the module, for the node's other processes
    assert "no compiled kernels in the numba cache" in caplog.text
    assert "compiled the kernels' module in 9 s" in caplog.text
    assert (tmp_path / cache.LOCK_NAME).exists()
    states = iter([False, True])  # another process built them while this one waited
    monkeypatch.setattr(cache, "_READY", False)
    monkeypatch.setattr(cache, "cache_is_built", lambda: next(states))
    cache.ensure_compiled()
    assert built == [1] and modules == [tmp_path]
