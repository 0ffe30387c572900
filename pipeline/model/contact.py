"""Unilateral bit–rock contact (``bit.contact = "unilateral"``): the two events and their jumps.

The bit is *on bottom* (phase 1.0: its axial dof held at the hole bottom, the rock
pushing with the reaction force of the locked model) or *in flight* (phase 0.0: the
bit row obeys the string's own equation with no rock force; see
:mod:`pipeline.model.dynamics`). Two events switch the phase:

- *lift-off*, when the contact force falls to zero. The switch is continuous: the
  bit is at the bottom at rest, and its flight starts there;
- *touch-down*, when the bit returns to the bottom moving down. An impulse ``P`` on
  the bit dof alone, through the full axial mass (``M Δv = P e_b``), sets the bit's
  velocity to ``−e`` times its velocity before (``e = bit.restitution``), so
  ``P = −(1 + e) u̇_b⁻ / (e_bᵀ M⁻¹ e_b)`` and the energy lost is
  ``½ m_b* u̇_b⁻² (1 − e²) = ½ P² (e_bᵀ M⁻¹ e_b) (1 − e)/(1 + e)``, with
  ``m_b* = 1 / (e_bᵀ M⁻¹ e_b)`` the bit's effective mass. ``e = 0`` ends the
  flight; so does a rebound slower than :data:`REST_SPEED_M_S`, so that a bouncing
  bit with ``e > 0`` comes to rest after finitely many impacts instead of chattering.

Both integration paths locate the events on their steps' dense output (the event
function at a step's end changes sign; a root finder on the interpolant gives the
time) and restart from the jumped state. The jump functions here are plain loops
over arrays, so the compiled kernels use them as they stand.
"""

from __future__ import annotations

import numpy as np

#: A rebound slower than this ends in contact [m/s]: 1 mm/s, far below the impact
#: speeds of a bouncing bit (centimetres to metres per second) and far above the
#: round-off of the velocity a flight starts with.
REST_SPEED_M_S = 1e-3


def lift_off(y, bit_axial):
    """Switch ``y`` to flight in place: the bit at the bottom, at rest, phase 0."""
    y[bit_axial] = 0.0
    y[bit_axial + 1] = 0.0
    y[bit_axial + 2] = 0.0


def touch_down(y, axial_rate, n_axial, bit_axial, response, restitution, rest_speed):
    """Apply the touch-down impulse to ``y`` in place; returns ``(u̇_b⁻, P, on_bottom)``.

    Parameters
    ----------
    y : state vector (unilateral layout); ``y[bit_axial + 1]`` is the bit's downward
        velocity before the impact.
    axial_rate : index of the first axial velocity (nodes ``0 … N − 1`` follow).
    n_axial : number of axial nodes above the bit.
    bit_axial : index of the bit's axial displacement (its velocity and the phase follow).
    response : ``M⁻¹ e_b`` of the full axial mass, nodes ``0 … N`` [1/kg].
    restitution, rest_speed : ``e`` and :data:`REST_SPEED_M_S`.
    """
    before = y[bit_axial + 1]
    e = restitution
    if e * before < rest_speed:
        e = 0.0
    impulse = -(1.0 + e) * before / response[n_axial]
    for i in range(n_axial):
        y[axial_rate + i] += impulse * response[i]
    y[bit_axial] = 0.0
    on_bottom = e == 0.0
    y[bit_axial + 1] = 0.0 if on_bottom else -e * before
    y[bit_axial + 2] = 1.0 if on_bottom else 0.0
    return before, impulse, on_bottom


def impact_energy_loss_j(impulse_n_s: float, response_bit: float, restitution: float) -> float:
    """Energy an impact removes [J]: ``½ P² (e_bᵀ M⁻¹ e_b) (1 − e)/(1 + e)``."""
    return 0.5 * impulse_n_s**2 * response_bit * (1.0 - restitution) / (1.0 + restitution)


def off_bottom(y: np.ndarray, phase: int) -> bool:
    """True when the state's contact phase is flight."""
    return bool(y[phase] < 0.5)
