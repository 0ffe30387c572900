"""Bit–rock interaction: Tucker & Wang's correlation, regularized at zero bit speed (model.md §6).

The laws are written in plain arithmetic on ``w`` (bit speed [rad/s]) and
``wob`` (dynamic weight on bit [N]) so that one definition serves numpy arrays
here and the compiled kernel (``pipeline.model.fast``), which wraps them with
numba. The ``RockParams`` wrappers below are what the rest of the model calls.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.model.parameters import ModelParams, RockParams


def torque_law(w, wob, eps, a1, a2, a3, a4, a5):
    """Regularized torque on bit [N m], odd in ``w``; it opposes the rotation.

    For ``|w| ≫ ε`` it tends to ``a4 · ROP / w + a5`` with the unregularized ROP.
    """
    s = w * w + eps * eps
    root = np.sqrt(s)  # one root for all three powers: this law runs in the innermost loop
    w3 = w * w * w
    return (-a1 + a2 * wob) * a4 * w3 / (s * s) + a3 * a4 * w3 / (s * root) + a5 * w / root


def torque_law_derivatives(w, wob, eps, a1, a2, a3, a4, a5):
    """``(∂T/∂w [N m s/rad], ∂T/∂WOB [m])`` of :func:`torque_law`."""
    eps2 = eps * eps
    s = w * w + eps2
    d_w = (
        (-a1 + a2 * wob) * a4 * w * w * (3.0 * eps2 - w * w) / s**3
        + a3 * a4 * 3.0 * w * w * eps2 / s**2.5
        + a5 * eps2 / s**1.5
    )
    return d_w, a2 * a4 * w**3 / s**2


def rop_law(w, wob, eps, a1, a2, a3, regularized):
    """Rate of penetration [m/s]; zero while the bit turns backwards and never negative.

    ``linear`` (``regularized`` false): ``−a1 + a2 · WOB + a3 · w``; ``regularized``:
    the same law with the regularized depth of cut, vanishing at ``w = 0``. A
    negative value (very low WOB) is clipped: the bit cannot drill upwards.
    """
    base = -a1 + a2 * wob
    if regularized:
        s = w * w + eps * eps
        w4 = w**4
        raw = base * w4 / (s * s) + a3 * w4 / (s * np.sqrt(s))
    else:
        raw = base + a3 * w
    return 0.5 * (raw + abs(raw)) * (w >= 0.0)


def rop_law_derivatives(w, wob, eps, a1, a2, a3, regularized):
    """``(∂ROP/∂w [m/rad], ∂ROP/∂WOB [m/(N s)])`` of :func:`rop_law` (zero where clipped)."""
    base = -a1 + a2 * wob
    if regularized:
        eps2 = eps * eps
        s = w * w + eps2
        raw = base * w**4 / (s * s) + a3 * w**4 / s**1.5
        d_w = base * 4.0 * w**3 * eps2 / s**3 + a3 * w**3 * (w * w + 4.0 * eps2) / s**2.5
        d_wob = a2 * w**4 / s**2
    else:
        raw = base + a3 * w
        d_w = a3 + 0.0 * w
        d_wob = a2 + 0.0 * w
    # The same gate as rop_law: zero slope where the rate is clipped to zero.
    active = (raw > 0.0) * (w >= 0.0)
    return d_w * active, d_wob * active


def torque_coefficients(rock: RockParams) -> tuple[float, ...]:
    """The coefficients :func:`torque_law` takes after ``(w, wob)``, from ``rock``."""
    return (rock.eps_rad_s, rock.a1_m_s, rock.a2_m_n_s, rock.a3_m_rad, rock.a4_n_rad, rock.a5_n_m)


def _rop_coefficients(rock: RockParams) -> tuple[float | bool, ...]:
    regularized = rock.rop_law == "regularized"
    return (rock.eps_rad_s, rock.a1_m_s, rock.a2_m_n_s, rock.a3_m_rad, regularized)


def bit_torque(w: np.ndarray | float, wob: np.ndarray | float, rock: RockParams) -> np.ndarray:
    """:func:`torque_law` with the coefficients of ``rock`` [N m]."""
    return np.asarray(
        torque_law(np.asarray(w, float), np.asarray(wob, float), *torque_coefficients(rock))
    )


def bit_torque_derivatives(w: float, wob: float, rock: RockParams) -> tuple[float, float]:
    """:func:`torque_law_derivatives` with the coefficients of ``rock``."""
    d_w, d_wob = torque_law_derivatives(float(w), float(wob), *torque_coefficients(rock))
    return float(d_w), float(d_wob)


def rate_of_penetration(
    w: np.ndarray | float, wob: np.ndarray | float, rock: RockParams
) -> np.ndarray:
    """:func:`rop_law` under ``rock.rop_law`` [m/s]."""
    return np.asarray(
        rop_law(np.asarray(w, float), np.asarray(wob, float), *_rop_coefficients(rock))
    )


def rate_of_penetration_derivatives(w: float, wob: float, rock: RockParams) -> tuple[float, float]:
    """:func:`rop_law_derivatives` under ``rock.rop_law``."""
    d_w, d_wob = rop_law_derivatives(float(w), float(wob), *_rop_coefficients(rock))
    return float(d_w), float(d_wob)


def acting_rock(params: ModelParams) -> RockParams:
    """The rock law the bit feels: ``params.rock`` on bottom; off bottom
    (``bit.on_bottom = false``) no WOB and every coefficient 0, so that the bit's
    torque and penetration rate vanish identically."""
    if params.bit.on_bottom:
        return params.rock
    return dataclasses.replace(
        params.rock, wob_kn=0.0, a1_m_s=0.0, a2_m_n_s=0.0, a3_m_rad=0.0, a4_n_rad=0.0, a5_n_m=0.0
    )
