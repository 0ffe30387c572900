"""Accuracy gate of the compiled path: ``simulation.method = default`` (``fast``, rtol 1e-6,
atol 1e-8) against the reference path (scipy ``solve_ivp``) at rtol = 1e-8, atol = 1e-10.

The gate, per point: ``rop_mean_m_h`` within 0.1 %, ``bit_rpm_max`` and ``bit_rpm_min`` within
0.5 % of the target speed, ``oscillation_period_s`` within 1 % (or NaN on both paths). The
reference is DOP853 for the non-stiff points (half the cost of BDF at this tolerance, same
answers) and BDF with the sparse Jacobian for the stiff one, where an explicit method would
need ~1e5 steps. Measured agreement is far inside the gate (≤ 1e-7 relative in ROP, ≤ 1e-4
of the target speed in the bit-speed extremes).

The references are computed two at a time in worker processes as the module starts
(:mod:`tests._gate`); each test computes its fast run and waits for its reference.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from pipeline.metrics import compute_metrics
from pipeline.model.parameters import ModelParams, build_params
from pipeline.model.simulate import simulate
from pipeline.study import StudySpec, available_studies, load_study
from tests._gate import ReferencePool

#: Random study runs and the reference experiments, each against the reference path. Under
#: ``pytest -n`` the module's tests share one process, which computes their references.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("accuracy-gate")]

STUDIES_DIR = Path(__file__).resolve().parents[1] / "studies"

#: The reference path at the gate's tolerance.
DOP853_REFERENCE = {
    "simulation.method": "DOP853",
    "simulation.rtol": 1e-8,
    "simulation.atol": 1e-10,
}
BDF_REFERENCE = {"simulation.method": "BDF", "simulation.rtol": 1e-8, "simulation.atol": 1e-10}

#: The reference study's experiments (100 s, 7 elements), metrics over the limit cycle (t ≥ 30 s).
EXPERIMENTS = {
    1: {},
    2: {"excitation.amplitude_kn": 25.0, "excitation.frequency_rad_s": 0.286},
    3: {"excitation.amplitude_kn": 25.0, "excitation.frequency_rad_s": 0.286, "top_drive.kd": 1e4},
}

#: Stiffness-proportional damping on 30 elements: `fast` takes the Rosenbrock method.
STIFF = {
    "string.damping_model": "stiffness",
    "string.damping_ratio": 0.02,
    "string.n_elements": 30,
    "simulation.duration_s": 30.0,
}

#: Random shipped-study runs: how many, the seed, and what the reference path can afford.
RANDOM_RUNS = 6
RANDOM_SEED = 20_240_611
MAX_ELEMENTS = 20
MAX_DURATION_S = 150.0


def _random_study_runs() -> list[tuple[str, int]]:
    """A seeded choice of (study, run index) among every shipped study's affordable runs."""
    pool = []
    for name in available_studies(STUDIES_DIR):
        spec = _study(name)
        for index, run in enumerate(spec.runs):
            p = run.params
            if p.string.n_elements <= MAX_ELEMENTS and p.simulation.duration_s <= MAX_DURATION_S:
                pool.append((name, index))
    rng = np.random.default_rng(RANDOM_SEED)
    chosen = rng.choice(len(pool), size=RANDOM_RUNS, replace=False)
    return [pool[i] for i in sorted(chosen)]


def _experiment_params(experiment: int, rop_law: str) -> ModelParams:
    return build_params(
        {**EXPERIMENTS[experiment], "rock.rop_law": rop_law, "metrics.window_start_s": 30.0}
    )


@functools.cache
def _study(name: str) -> StudySpec:
    """A shipped study, expanded once (``stability_map``'s 20 000 runs take seconds)."""
    return load_study(name, studies_dir=STUDIES_DIR)


def _study_run_params(study: str, index: int) -> ModelParams:
    return _study(study).runs[index].params


def _bouncing_params(case: str) -> ModelParams:
    return build_params(
        {
            **BOUNCING[case],
            "bit.contact": "unilateral",
            "simulation.duration_s": 60.0,
            "metrics.window_start_s": 20.0,
        }
    )


def _planned_reference(test: str, arguments: dict[str, object]) -> ModelParams | None:
    """The reference run the test ``test`` with these parameters will ask for."""
    a = arguments
    if test == "test_reference_experiments":
        return _experiment_params(a["experiment"], a["rop_law"]).with_overrides(DOP853_REFERENCE)  # type: ignore[arg-type]
    if test == "test_random_study_runs":
        return _study_run_params(a["study"], a["index"]).with_overrides(DOP853_REFERENCE)  # type: ignore[arg-type]
    if test == "test_stiff_case_through_rosenbrock":
        return build_params(STIFF).with_overrides(BDF_REFERENCE)
    if test == "test_bouncing_runs":
        return _bouncing_params(a["case"]).with_overrides(BOUNCE_REFERENCE)  # type: ignore[arg-type]
    return None


@pytest.fixture(scope="module")
def references(request: pytest.FixtureRequest) -> Iterator[ReferencePool]:
    """Every reference the selected tests of this module will ask for, being computed."""
    planned = []
    for item in request.session.items:
        module = getattr(item, "module", None)
        if module is not None and module.__name__ == __name__:
            callspec = getattr(item, "callspec", None)
            reference = _planned_reference(
                getattr(item, "originalname", item.name), callspec.params if callspec else {}
            )
            if reference is not None:
                planned.append(reference)
    pool = ReferencePool(planned)
    try:
        yield pool
    finally:
        pool.close()


def _metrics(params: ModelParams, expected_method: str | None = None) -> dict[str, object]:
    result = simulate(params, throw=True)
    if expected_method is not None:
        assert result.method == expected_method
    return compute_metrics(result)


def _assert_gate(
    params: ModelParams,
    reference: dict[str, object],
    references: ReferencePool,
    expected_method: str | None = None,
) -> None:
    fast = _metrics(params, expected_method)
    ref = references.metrics(params.with_overrides(reference))
    target_rpm = params.top_drive.target_rpm
    rop_fast, rop_ref = float(fast["rop_mean_m_h"]), float(ref["rop_mean_m_h"])  # type: ignore[arg-type]
    assert rop_ref > 0.0
    assert abs(rop_fast - rop_ref) <= 1e-3 * rop_ref, (rop_fast, rop_ref)
    for name in ("bit_rpm_max", "bit_rpm_min"):
        got, want = float(fast[name]), float(ref[name])  # type: ignore[arg-type]
        assert abs(got - want) <= 5e-3 * target_rpm, (name, got, want)
    got, want = float(fast["oscillation_period_s"]), float(ref["oscillation_period_s"])  # type: ignore[arg-type]
    if math.isnan(want):
        assert math.isnan(got), got
    else:
        assert abs(got - want) <= 1e-2 * want, (got, want)


@pytest.mark.parametrize("rop_law", ["linear", "regularized"])
@pytest.mark.parametrize("experiment", sorted(EXPERIMENTS))
def test_reference_experiments(experiment: int, rop_law: str, references: ReferencePool) -> None:
    """Experiments 1 (defaults), 2 (25 kN at 0.286 rad/s) and 3 (2 + kd = 1e4 N s/m), 100 s,
    7 elements, window from 30 s, both ROP laws: fast (→ fast-rk) passes the gate against
    DOP853 at rtol 1e-8 (e.g. experiment 1: ROP 17.1192 m/h, bit speed 20.61…201.63 RPM,
    period 21.97 s on both paths)."""
    params = _experiment_params(experiment, rop_law)
    _assert_gate(params, DOP853_REFERENCE, references, expected_method="fast-rk")


@pytest.mark.parametrize(("study", "index"), _random_study_runs())
def test_random_study_runs(study: str, index: int, references: ReferencePool) -> None:
    """Six seeded random runs of the shipped studies (those with ≤ 20 elements and ≤ 150 s,
    615 of them): fast passes the gate against DOP853 at rtol 1e-8 (a 40-run survey of the
    same pool agreed to ≤ 1e-7 in ROP and ≤ 8e-5 of the target in the bit-speed extremes)."""
    _assert_gate(_study_run_params(study, index), DOP853_REFERENCE, references)


def test_stiff_case_through_rosenbrock(references: ReferencePool) -> None:
    """Stiffness damping ζ = 0.02 on 30 elements, 30 s: fast picks fast-rosenbrock and passes
    the gate against BDF (sparse Jacobian) at rtol 1e-8 (ROP 16.1585 m/h, bit speed
    9.237…188.84 RPM on both paths; the 30 s window holds no two periods: NaN on both)."""
    _assert_gate(build_params(STIFF), BDF_REFERENCE, references, expected_method="fast-rosenbrock")


#: Bouncing runs under unilateral contact (60 s, window from 20 s): near the first axial
#: mode, below it at the largest amplitude, above it, and with the axial feedback.
#: Their reference is DOP853 at rtol 1e-10: at 1e-8 its mean ROP of "below the mode" is
#: 1.2 % off its own 1e-10 answer, which the fast path matches from rtol 1e-6 to 1e-10.
BOUNCE_REFERENCE = {
    "simulation.method": "DOP853",
    "simulation.rtol": 1e-10,
    "simulation.atol": 1e-12,
}
BOUNCING = {
    "resonant": {"excitation.amplitude_kn": 40.0, "excitation.frequency_rad_s": 1.7},
    "below the mode": {"excitation.amplitude_kn": 60.0, "excitation.frequency_rad_s": 1.0},
    "above the mode": {"excitation.amplitude_kn": 60.0, "excitation.frequency_rad_s": 2.5},
    "with feedback": {
        "excitation.amplitude_kn": 60.0,
        "excitation.frequency_rad_s": 1.7,
        "top_drive.kd": 1e4,
    },
}


def _assert_gate_metrics(
    fast: dict[str, object], ref: dict[str, object], target_rpm: float
) -> None:
    """The gate of :func:`_assert_gate` on metrics already computed."""
    rop_fast, rop_ref = float(fast["rop_mean_m_h"]), float(ref["rop_mean_m_h"])  # type: ignore[arg-type]
    assert rop_ref > 0.0
    assert abs(rop_fast - rop_ref) <= 1e-3 * rop_ref, (rop_fast, rop_ref)
    for name in ("bit_rpm_max", "bit_rpm_min"):
        got, want = float(fast[name]), float(ref[name])  # type: ignore[arg-type]
        assert abs(got - want) <= 5e-3 * target_rpm, (name, got, want)
    got, want = float(fast["oscillation_period_s"]), float(ref["oscillation_period_s"])  # type: ignore[arg-type]
    if math.isnan(want):
        assert math.isnan(got), got
    else:
        assert abs(got - want) <= 1e-2 * want, (got, want)


@pytest.mark.parametrize("case", sorted(BOUNCING))
def test_bouncing_runs(case: str, references: ReferencePool) -> None:
    """Unilateral contact, the bit bouncing: the fast path (DOPRI5 by default, and RODAS4
    on the resonant case) passes the gate against DOP853 at rtol 1e-10, with the impact
    count in the window within 2 % (at least 1: a grazing contact, the WOB barely
    touching zero, makes a hop of a few ms whose existence hangs on the solver's
    tolerance), the time off bottom within 1e-3 of the window and the largest impact
    speed within 1 %."""
    params = _bouncing_params(case)
    ref = references.metrics(params.with_overrides(BOUNCE_REFERENCE))
    methods = ["fast", "fast-rosenbrock"] if case == "resonant" else ["fast"]
    for method in methods:
        fast = _metrics(params.with_overrides({"simulation.method": method}))
        _assert_gate_metrics(fast, ref, params.top_drive.target_rpm)
        count, want_count = float(fast["impact_count"]), float(ref["impact_count"])  # type: ignore[arg-type]
        assert want_count > 0 and abs(count - want_count) <= max(1.0, 0.02 * want_count)
        share, want_share = float(fast["off_bottom_fraction"]), float(ref["off_bottom_fraction"])  # type: ignore[arg-type]
        assert abs(share - want_share) <= 1e-3, (share, want_share)
        speed, want = float(fast["impact_speed_max_m_s"]), float(ref["impact_speed_max_m_s"])  # type: ignore[arg-type]
        assert abs(speed - want) <= 1e-2 * want, (speed, want)
