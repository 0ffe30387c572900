"""``simulation.start = steady``: runs that start at the steady drilling the linearization is
taken at (docs/model.md §13, "Start"), as Aarsnes & van de Wouw's runs do."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import ParameterError
from pipeline.model.dynamics import DrillStringODE
from pipeline.model.parameters import ModelParams, build_params
from pipeline.study.spec import load_study


def _rates(params: ModelParams) -> tuple[DrillStringODE, np.ndarray, np.ndarray]:
    ode = DrillStringODE(params)
    y0 = ode.initial_state()
    if ode.rgd:
        ode.start_surface(0.0, y0)
    return ode, y0, ode.rhs(0.0, y0)


@pytest.mark.parametrize(
    "case",
    [
        # the aarsnes2019 map's cell (3, 11): prescribed top speed and feed
        "aarsnes2019",
        # the reference string under RGD: PI top drive, hook load
        "pi_hook_load",
        # the reference string under Tucker & Wang's law
        "tucker_wang",
    ],
)
def test_the_steady_start_is_an_equilibrium_without_its_kick(case: str) -> None:
    """With no kick every node turns at the target and nothing accelerates: the twist carries
    the steady bit torque and the damping's drag, the axial field the steady WOB."""
    if case == "aarsnes2019":
        base = load_study(Path("studies/aarsnes2019.yaml")).runs[15 * 3 + 11].overrides
        params = build_params({**_flat(base), "simulation.start_kick": 0.0})
    else:
        law = "rgd" if case == "pi_hook_load" else "tucker_wang"
        params = build_params(
            {"bit.law": law, "rock.wob_kn": 120.0, "top_drive.target_rpm": 100.0,
             "simulation.start": "steady", "simulation.start_kick": 0.0}
        )  # fmt: skip
    ode, y0, f = _rates(params)
    lay, omega = ode.layout, params.top_drive.target_rad_s
    assert np.allclose(y0[lay.twist_rate], omega)
    assert np.abs(f[lay.twist_rate]).max() < 1e-8 * max(omega, 1.0)
    if ode.rgd:
        assert abs(f[lay.bit_axial_rate]) < 1e-3  # m/s²: the steady WOB's static field


def _flat(overrides: dict[str, object]) -> dict[str, object]:
    return {k: v for k, v in overrides.items() if not k.startswith("nondim.")}


def test_the_kick_speeds_up_every_node_below_the_top() -> None:
    params = build_params(
        {"bit.law": "rgd", "rock.wob_kn": 120.0, "top_drive.target_rpm": 100.0,
         "simulation.start": "steady", "simulation.start_kick": 0.02}
    )  # fmt: skip
    ode, y0, _ = _rates(params)
    rates = y0[ode.layout.twist_rate]
    omega = params.top_drive.target_rad_s
    assert rates[0] == pytest.approx(omega)
    assert np.allclose(rates[1:], 1.02 * omega)


def test_the_default_start_is_unchanged() -> None:
    """Without ``simulation.start`` the run starts untwisted at ``simulation.initial_rpm``."""
    ode, y0, _ = _rates(build_params({"bit.law": "rgd", "rock.wob_kn": 120.0}))
    assert np.all(y0[ode.layout.twist] == 0.0)


def test_a_start_that_is_not_known_is_refused() -> None:
    with pytest.raises(ParameterError, match="simulation.start"):
        build_params({"simulation.start": "rest"})
