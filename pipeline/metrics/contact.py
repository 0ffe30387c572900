"""Bit lift-off metrics: how long, how high and how hard the bit bounces (``bit.contact``).

Under ``unilateral`` contact the simulation logs every lift-off and touch-down
(``result.contact_events``); the time off bottom is read from those event times, so
that flights shorter than the output step still count. A locked bit never leaves
the rock: its off-bottom share, lift and impact count are 0.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.metrics.window import Window, per_window
from pipeline.model.contact import REST_SPEED_M_S
from pipeline.model.result import LIFT_OFF, TOUCH_DOWN

#: A unilateral run whose bit is off bottom for more than this share of the window
#: has the regime ``bit-bounce``: 1 %, so that a single short hop (a few tens of
#: milliseconds in a 50 s window) leaves the drilling regime readable, while a bit
#: that bounces once per excitation cycle is well above it.
BOUNCE_REGIME_SHARE = 0.01


@per_window
def _flight_intervals(w: Window) -> np.ndarray:
    """(k, 2) start and end times [s] of the flights, cut to the window."""
    if w.n_samples == 0 or w.contact_events.shape[0] == 0:
        return np.empty((0, 2))
    t0, t1 = float(w.t_s[0]), float(w.t_s[-1])
    events = w.contact_events
    kinds, times, speeds = events[:, 1], events[:, 0], events[:, 2]
    restitution = w.params.bit.restitution
    flying = bool(kinds.size and kinds[0] == TOUCH_DOWN)  # a run that started in flight
    start = -math.inf
    intervals = []
    for k in range(kinds.size):
        if kinds[k] == LIFT_OFF:
            flying_after = True
        elif k + 1 < kinds.size:  # in flight after a touch-down only if it bounced back
            flying_after = kinds[k + 1] == TOUCH_DOWN
        else:
            flying_after = restitution * speeds[k] >= REST_SPEED_M_S
        if flying and not flying_after:
            intervals.append((start, times[k]))
        elif flying_after and not flying:
            start = times[k]
        flying = flying_after
    if flying:
        intervals.append((start, math.inf))
    cut = np.clip(np.array(intervals, dtype=float).reshape(-1, 2), t0, t1)
    return cut[cut[:, 1] > cut[:, 0]]


def off_bottom_fraction(w: Window) -> float:
    """Share of the window's duration with the bit off bottom [-] (event times, not samples).

    Under ``bit.law = rgd`` the bit is off bottom where its depth of cut is not positive
    (``bit_lift_mm > 0``), from the samples, linear between them.
    """
    if not w.duration_s > 0:
        return math.nan
    if w.params.bit.rgd:
        from pipeline.metrics.definitions import time_fraction_below

        lift = -np.asarray(w.bit_lift_mm)
        return time_fraction_below(w, lift, 0.0, (float(np.min(lift)), float(np.max(lift))))
    flights = _flight_intervals(w)
    if not flights.size:  # (a locked bit's every run)
        return 0.0
    return float(np.sum(flights[:, 1] - flights[:, 0]) / w.duration_s)


def bit_lift_max_mm(w: Window) -> float:
    """Largest sampled height of the bit above the hole bottom in the window [mm]."""
    return w.summary("bit_lift_mm")[1]


@per_window
def _impacts(w: Window) -> np.ndarray:
    if w.n_samples == 0 or w.contact_events.shape[0] == 0:
        return np.empty(0)
    events = w.contact_events
    inside = (events[:, 1] == TOUCH_DOWN) & (events[:, 0] >= w.t_s[0])
    return events[inside, 2]


def impact_count(w: Window) -> float:
    """Number of touch-downs in the window [-]."""
    return float(_impacts(w).size)


def impact_speed_max_m_s(w: Window) -> float:
    """Largest downward speed of the bit at a touch-down in the window [m/s]; 0 without one."""
    speeds = _impacts(w)
    return float(np.max(speeds)) if speeds.size else 0.0


def left_the_rock(w: Window) -> bool:
    """True if the bit was off bottom at some time of the window (unilateral contact, RGD)."""
    if w.params.bit.rgd:
        return bool(np.any(np.asarray(w.bit_lift_mm) > 0.0))
    return bool(_flight_intervals(w).size) or bool(_impacts(w).size)


def utr(w: Window) -> float:
    """Aarsnes & van de Wouw's torsional measure: (target − lowest bit speed) / target [-].

    0 for a bit at the target speed throughout the window, 1 for one that stops (≥ 0.95
    reads as stick-slip in their maps, < 0.1 as stable).
    """
    target = w.params.top_drive.target_rpm
    lowest = float(np.min(w.bit_rpm)) if w.n_samples else math.nan
    return (target - lowest) / target


def depth_of_cut_mm(w: Window) -> float:
    """Mean depth of cut per revolution over the window [mm]: the penetration over the
    bit's revolutions (NaN when the bit did not turn forward)."""
    if w.n_samples < 2:
        return math.nan
    turns = (float(w.bit_angle_rad[-1]) - float(w.bit_angle_rad[0])) / (2.0 * math.pi)
    if not turns > 0:
        return math.nan
    return (float(w.penetration_m[-1]) - float(w.penetration_m[0])) / turns * 1e3


def axial_stick_fraction(w: Window) -> float:
    """Share of the window's duration with the bit's axial speed (the ROP) below
    ``bit.rgd_axial_speed_m_s`` in magnitude: the bit held axially by the rock [-]."""
    from pipeline.metrics.definitions import time_fraction_below

    speed = np.abs(np.asarray(w.rop_m_h)) / 3600.0
    if not speed.size:
        return math.nan
    level = w.params.bit.rgd_axial_speed_m_s
    return time_fraction_below(w, speed, level, (float(np.min(speed)), float(np.max(speed))))
