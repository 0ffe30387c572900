"""Metrics of the wall friction: the string's static friction torques (docs/model.md).

They depend on the run's parameters only (the static normal force of the assembly), not
on its histories: the torque that the wall takes from a string turning steadily, and the
two bounds Aarsnes & Shor (2018) give for the surface torque of a string turning off
bottom in stick-slip.
"""

from __future__ import annotations

import math

from pipeline.metrics.window import Window, per_window


@per_window
def _lever_n_m(w: Window) -> float:
    """``∫ w_n r_o ds`` of the run's string and well [N m] (one assembly per row)."""
    from pipeline.model.assembly import assemble, wall_torque_n_m  # scipy: at first use only

    return wall_torque_n_m(assemble(w.params), 1.0)


@per_window
def friction_torque_knm(w: Window) -> float:
    """``∫ μ_k w_n r_o ds``: the wall's torque on a string turning at a kinetic speed [kN m]
    (0 without wall friction)."""
    well = w.params.well
    if not well.friction:
        return 0.0
    return well.friction_kinetic * _lever_n_m(w) / 1e3


def _off_bottom_static_knm(w: Window) -> float:
    well = w.params.well
    if not well.friction or w.params.bit.on_bottom:
        return math.nan
    return well.friction_static * _lever_n_m(w) / 1e3


@per_window
def off_bottom_torque_max_knm(w: Window) -> float:
    """τ_max = ``∫ μ_s w_n r_o ds``: the surface torque that frees a string resting on the
    wall, off bottom [kN m] (NaN on bottom or without wall friction)."""
    return _off_bottom_static_knm(w)


@per_window
def off_bottom_torque_min_knm(w: Window) -> float:
    """τ_min = ``τ_max (1 − 2 (1 − μ_k/μ_s))``: the surface torque's low point in off-bottom
    stick-slip, the free wave's swing below the kinetic torque ``(μ_k/μ_s) τ_max`` mirroring
    its rise above it [kN m] (NaN on bottom or without wall friction)."""
    well = w.params.well
    top = _off_bottom_static_knm(w)
    if math.isnan(top):
        return math.nan
    return top * (1.0 - 2.0 * (1.0 - well.friction_kinetic / well.friction_static))
