"""Runs that continue where another ended: the state carried along a sequential sweep.

A sweep changes one parameter in steps (say WOB 60 → 200 → 60 kN), each run
starting from the previous run's final state, so that the string follows a
branch of solutions (steady rotation or a stick-slip cycle) as long as that
branch exists. Every run starts its clock at t = 0, and the PI law reads the
absolute angle ``Ω_r t − φ(0)``: the carried twist is shifted by ``−Ω_r t_end``,
a rigid rotation that leaves the string's strain and the controller's integral
state as they were. The axial deviation from the static configuration and all
speeds are carried unchanged (a step in WOB then acts as a sudden load change);
the penetration restarts at zero. A time-dependent forcing (the axial excitation)
restarts its phase with each run's clock.
"""

from __future__ import annotations

import numpy as np

from pipeline.model.dynamics import StateLayout
from pipeline.model.parameters import ModelParams
from pipeline.model.result import SimulationResult

#: How the first run of a sweep starts (``sweep.start``).
STARTS = ("steady", "default")


def _layout(params: ModelParams) -> StateLayout:
    n = params.string.element_count
    return StateLayout(n, n + 1, params.bit.unilateral)


def start_state(params: ModelParams, start: str = "steady") -> np.ndarray:
    """The first run's state: ``steady`` drilling, or the model's ``default`` start.

    ``steady``: the steady state of :mod:`pipeline.model.stability` (on the
    stable branch wherever it is stable); ``default``: no twist, every node at
    ``simulation.initial_rpm``.
    """
    if start == "steady":
        from pipeline.model.stability import steady_drilling_state

        return steady_drilling_state(params)
    if start == "default":
        layout = _layout(params)
        y = np.zeros(layout.size)
        y[layout.twist_rate] = params.simulation.initial_rad_s
        if layout.contact:
            y[layout.phase] = 1.0  # on bottom
        return y
    raise ValueError(f"unknown start {start!r}; expected one of {', '.join(STARTS)}")


def carried_state(result: SimulationResult) -> np.ndarray:
    """``result``'s final state as the t = 0 state of the next run (see the module notes)."""
    if result.final_state is None or result.timeseries["t_s"].size == 0:
        raise ValueError("the run has no final state to continue from")
    params = result.params
    layout = _layout(params)
    y = np.array(result.final_state, dtype=float)
    t_end = float(result.timeseries["t_s"][-1])
    y[layout.twist] -= params.top_drive.target_rad_s * t_end
    y[layout.penetration] = 0.0
    return y
