"""Runs continued from another run's final state (sequential sweeps)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import SimulationError
from pipeline.model.continuation import carried_state, start_state
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate


@pytest.mark.parametrize("method", ["fast", "DOP853"])
@pytest.mark.slow
def test_two_halves_equal_one_run(method: str) -> None:
    """60 s from the default start, then 60 s from its carried state, ends where one 120-s
    run ends: same bit and top speeds and drive torque (the shift −Ω_r t_end keeps the PI
    integral), to the solver tolerance."""
    common = {"simulation.method": method, "simulation.output_dt_s": 0.05}
    whole = simulate(build_params({**common, "simulation.duration_s": 120.0}))
    half = build_params({**common, "simulation.duration_s": 60.0})
    first = simulate(half)
    second = simulate(half, initial_state=carried_state(first))
    for name, tol in (("bit_rpm", 1e-3), ("top_rpm", 1e-3), ("torque_top_knm", 1e-5)):
        np.testing.assert_allclose(
            second.timeseries[name][-200:], whole.timeseries[name][-200:], atol=tol
        )
    assert second.timeseries["penetration_m"][0] == 0.0


def test_steady_start_stays_steady_below_the_boundary() -> None:
    """Started from the steady state at 80 kN (linearly stable), the run stays there:
    bit speed within 0.01 RPM of the target for 50 s (solver noise on the nearly undamped
    string modes is all that moves it)."""
    params = build_params({"rock.wob_kn": 80.0, "simulation.duration_s": 50.0})
    result = simulate(params, initial_state=start_state(params, "steady"))
    assert np.max(np.abs(result.timeseries["bit_rpm"] - 100.0)) < 0.01


def test_default_start_is_the_models_initial_state() -> None:
    """``default``: no twist, every node at ``simulation.initial_rpm``: same run as no state."""
    params = build_params({"simulation.duration_s": 5.0})
    given = simulate(params, initial_state=start_state(params, "default"))
    np.testing.assert_array_equal(
        given.timeseries["bit_rpm"], simulate(params).timeseries["bit_rpm"]
    )


def test_wrong_initial_state_is_a_clear_error() -> None:
    """A state of the wrong size names the size it needs."""
    with pytest.raises(SimulationError, match="31 finite numbers for 7 elements"):
        simulate(build_params({}), initial_state=np.zeros(5))


def test_unilateral_contact_state_is_carried() -> None:
    """Under ``bit.contact = unilateral`` the state holds the bit's axial dof and contact phase
    too (three more numbers): the steady start is on bottom, and two 30-s halves end where one
    60-s run ends. (An excitation would restart its phase with each run's clock.)"""
    common = {"bit.contact": "unilateral", "simulation.output_dt_s": 0.05}
    half = build_params({**common, "simulation.duration_s": 30.0})
    steady = start_state(half, "steady")
    assert steady.size == 2 * (2 * 7 + 1) + 1 + 3 and steady[-1] == 1.0
    whole = simulate(build_params({**common, "simulation.duration_s": 60.0}))
    first = simulate(half)
    second = simulate(half, initial_state=carried_state(first))
    np.testing.assert_allclose(
        second.timeseries["bit_rpm"][-100:], whole.timeseries["bit_rpm"][-100:], atol=1e-3
    )
