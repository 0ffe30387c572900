"""Compiled contact events (unilateral contact): located on a step's interpolant, then jumped.

:func:`locate_event` finds the first lift-off (contact force down to 0) or touch-down
(bit back at the bottom) in an accepted step on the step's interpolant, written
``y + θ(r2 + (1−θ)(r3 + θ(r4 + (1−θ) r5)))``: Hairer's form of DOPRI5's continuous
extension and, with ``r5 = 0``, the cubic Hermite interpolant of the Rosenbrock
methods. :func:`apply_event` jumps the state with :mod:`pipeline.model.contact`'s own
functions, compiled here, and logs the event.
"""

from __future__ import annotations

from numba import njit

from pipeline.model.contact import lift_off, touch_down
from pipeline.model.fast.kernels import wob_at
from pipeline.model.fast.layout import (
    AXIAL_RATE,
    BIT_AXIAL,
    EVENT_IMPULSE,
    EVENT_KIND,
    EVENT_SPEED,
    EVENT_T,
    IMPACT_RESPONSE,
    N_AXIAL,
    N_EVENTS,
    REST_SPEED,
    RESTITUTION,
)
from pipeline.model.result import LIFT_OFF, TOUCH_DOWN

_lift_off = njit(cache=True, error_model="numpy")(lift_off)
_touch_down = njit(cache=True, error_model="numpy")(touch_down)

#: Interior points of a step at which the contact force is probed (so that a force
#: dipping below 0 and back within one step is caught), and the root finder's
#: tolerance on the event time, relative to max(1 s, t).
EVENT_PROBES = 4
EVENT_TIME_TOL = 1e-13


@njit(cache=True, error_model="numpy")
def dense_value(theta, y, r2, r3, r4, r5):
    """One component of the step's interpolant at ``θ`` from its coefficients."""
    theta1 = 1.0 - theta
    return y + theta * (r2 + theta1 * (r3 + theta * (r4 + theta1 * r5)))


@njit(cache=True, error_model="numpy")
def dense_at(theta, y, r2, r3, r4, r5, comps, ys):
    """The step's interpolant at ``θ`` into ``ys`` for the components ``comps``."""
    for q_i in range(comps.size):
        i = comps[q_i]
        ys[i] = dense_value(theta, y[i], r2[i], r3[i], r4[i], r5[i])


@njit(cache=True, error_model="numpy")
def _event_function(theta, t, h, y, r2, r3, r4, r5, comps, ys, mode, par, coef, idx):
    """Positive before the event. ``mode`` 0, on bottom: the contact force [N]; 1, in
    flight: the bit's height [m]; 2, a flight that starts with a rebound at the bottom:
    the height over θ (the root at θ = 0 divided out, so the next one is found)."""
    if mode == 2:
        b = idx[BIT_AXIAL]
        return -(r2[b] + (1.0 - theta) * (r3[b] + theta * (r4[b] + (1.0 - theta) * r5[b])))
    dense_at(theta, y, r2, r3, r4, r5, comps, ys)
    if mode == 0:
        return wob_at(t + theta * h, ys, par, coef, idx)
    return -ys[idx[BIT_AXIAL]]


@njit(cache=True, error_model="numpy")
def locate_event(t, h, y, y_new, r2, r3, r4, r5, comps, ys, par, coef, idx):
    """``θ`` in (0, 1] of the first contact event of the accepted step ``[t, t + h]``, or −1.

    The event function is probed at :data:`EVENT_PROBES` interior points and the end; a
    bracketed root is refined by the Illinois method to :data:`EVENT_TIME_TOL`. A flight
    from a lift-off that ends within its first step (the bit, at rest there, never rose
    above round-off) ends at θ = 1.
    """
    bq = idx[BIT_AXIAL]
    mode = 0 if y[bq + 2] >= 0.5 else 1
    if mode == 0:
        g_end = wob_at(t + h, y_new, par, coef, idx)
    else:
        g_end = -y_new[bq]
        if g_end >= 0.0:
            return -1.0
        if y[bq] >= 0.0:
            if y[bq + 1] >= 0.0:
                return 1.0
            mode = 2
    lo_theta = 0.0
    g_lo = _event_function(0.0, t, h, y, r2, r3, r4, r5, comps, ys, mode, par, coef, idx)
    hi_theta = -1.0
    g_hi = 0.0
    for k in range(1, EVENT_PROBES + 2):
        theta = k / (EVENT_PROBES + 1.0)
        if k == EVENT_PROBES + 1:
            g = g_end
        else:
            g = _event_function(theta, t, h, y, r2, r3, r4, r5, comps, ys, mode, par, coef, idx)
        if g <= 0.0:
            hi_theta, g_hi = theta, g
            break
        lo_theta, g_lo = theta, g
    if hi_theta < 0.0:
        return -1.0
    if g_lo <= 0.0:
        return lo_theta
    tol = EVENT_TIME_TOL * max(1.0, abs(t)) / h
    side = 0
    for _ in range(200):
        if hi_theta - lo_theta <= tol:
            break
        theta = (lo_theta * g_hi - hi_theta * g_lo) / (g_hi - g_lo)
        if not (lo_theta < theta < hi_theta):
            theta = 0.5 * (lo_theta + hi_theta)
        g = _event_function(theta, t, h, y, r2, r3, r4, r5, comps, ys, mode, par, coef, idx)
        if g <= 0.0:
            hi_theta, g_hi = theta, g
            if side == -1:
                g_lo *= 0.5
            side = -1
        else:
            lo_theta, g_lo = theta, g
            if side == 1:
                g_hi *= 0.5
            side = 1
    return hi_theta


@njit(cache=True, error_model="numpy")
def _record(events, state, t, kind, speed, impulse):
    k = int(state[N_EVENTS])
    events[k, EVENT_T] = t
    events[k, EVENT_KIND] = kind
    events[k, EVENT_SPEED] = speed
    events[k, EVENT_IMPULSE] = impulse
    state[N_EVENTS] = k + 1.0


@njit(cache=True, error_model="numpy")
def apply_event(t, y, par, coef, idx, events, state):
    """Jump ``y`` (the state just before the event at ``t``) in place and log the event.

    On bottom: lift-off. In flight: touch-down; a plastic one that leaves the contact
    force at or below zero lifts off again at once (both logged).
    """
    bq = idx[BIT_AXIAL]
    if y[bq + 2] >= 0.5:
        _lift_off(y, bq)
        _record(events, state, t, LIFT_OFF, 0.0, 0.0)
        return
    before, impulse, on_bottom = _touch_down(
        y,
        idx[AXIAL_RATE],
        idx[N_AXIAL],
        bq,
        coef[:, IMPACT_RESPONSE],
        par[RESTITUTION],
        par[REST_SPEED],
    )
    _record(events, state, t, TOUCH_DOWN, before, impulse)
    if on_bottom and wob_at(t, y, par, coef, idx) <= 0.0:
        _lift_off(y, bq)
        _record(events, state, t, LIFT_OFF, 0.0, 0.0)
