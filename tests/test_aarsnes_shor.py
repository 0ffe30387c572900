"""Aarsnes & Shor (2018) Well B off bottom, against their public code run in Octave.

The figures below come from the reference code (MAIN.m's set-up and time loop for Well B
at 2500 m MD, run headless for 120 s in Octave 7; docs/validation.md), with the BHA's
polar moment J_c corrected (no extra factor π). CI has no Octave: they are constants.

The inputs are the shipped ``strings/aarsnes_shor_wellB.yaml``, read as ``--config``
reads it: the two sections (2270 m of pipe, the 230-m BHA averaged as their code
averages it), their inclination profile, their friction law (static up to 1.5 rad/s,
kinetic above) and their damping.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.model import assembly as asm
from pipeline.model.parameters import build_params
from pipeline.model.simulate import simulate
from pipeline.study.strings import load_config

#: Octave, Well B, J_c without π: τ_max, τ_min [kN m] (closed form, MAIN.m) and the limit
#: cycle over 90–120 s: bit speed [RPM] and surface torque [kN m] ranges.
OCTAVE_TAU_MAX_KNM = 19.5310
OCTAVE_TAU_MIN_KNM = 5.85931
OCTAVE_BIT_RPM = (0.00, 155.38)
OCTAVE_TORQUE_KNM = (5.637, 23.734)

WELL_B_FILE = Path(__file__).resolve().parents[1] / "strings" / "aarsnes_shor_wellB.yaml"


def well_b(**overrides: object):
    """Well B's parameters from the shipped string file, with ``overrides``."""
    return build_params({**load_config(WELL_B_FILE), **overrides})


def test_closed_form_bounds_match_the_reference_code():
    """τ_max = ∫ μ_s w r_o sin θ ds and τ_min = τ_max (1 − 2 (1 − fRat)) within 1 % of
    MAIN.m's (their cumtrapz on 2.5-m cells; ours on the nodes of 10-m elements)."""
    a = asm.assemble(well_b())
    tau_max = asm.wall_torque_n_m(a, 0.3) / 1e3
    assert tau_max == pytest.approx(OCTAVE_TAU_MAX_KNM, rel=0.01)
    assert tau_max * (1 - 2 * (1 - 0.65)) == pytest.approx(OCTAVE_TAU_MIN_KNM, rel=0.01)


@pytest.mark.slow
def test_limit_cycle_ranges_match_the_reference_code():
    """Off-bottom stick-slip of Well B over 90–120 s: the bit-speed range and the surface
    torque's range within 10 % of the Octave run (their set-valued friction law is ours
    regularized, so the cycles are alike, not identical)."""
    ts = simulate(well_b(**{"simulation.method": "fast-rk"})).timeseries
    late = ts["t_s"] >= 90.0
    bit, torque = ts["bit_rpm"][late], ts["torque_top_knm"][late]
    assert np.ptp(bit) == pytest.approx(OCTAVE_BIT_RPM[1] - OCTAVE_BIT_RPM[0], rel=0.10)
    assert np.ptp(torque) == pytest.approx(OCTAVE_TORQUE_KNM[1] - OCTAVE_TORQUE_KNM[0], rel=0.10)
    assert bit.min() < 1.0  # the bit sticks
