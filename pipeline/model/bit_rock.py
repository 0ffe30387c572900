"""Bit–rock interaction: Tucker & Wang's correlation, regularized at zero bit speed (spec §6).

All functions take the bit speed ``w`` [rad/s] and the dynamic weight on bit
``wob`` [N] as floats or arrays and broadcast.
"""

from __future__ import annotations

import numpy as np

from pipeline.model.parameters import RockParams


def bit_torque(w: np.ndarray | float, wob: np.ndarray | float, rock: RockParams) -> np.ndarray:
    """Regularized torque on bit [N m], odd in ``w``; it opposes the rotation.

    For ``|w| ≫ ε`` it tends to ``a4 · ROP / w + a5`` with the unregularized ROP.
    """
    w = np.asarray(w, dtype=float)
    s = w * w + rock.eps_rad_s**2
    wob_term = -rock.a1_m_s + rock.a2_m_n_s * np.asarray(wob, dtype=float)
    return (
        wob_term * rock.a4_n_rad * w**3 / s**2
        + rock.a3_m_rad * rock.a4_n_rad * w**3 / s**1.5
        + rock.a5_n_m * w / np.sqrt(s)
    )


def bit_torque_derivatives(
    w: float, wob: float, rock: RockParams
) -> tuple[float, float]:
    """``(∂T/∂w [N m s/rad], ∂T/∂WOB [m])`` of :func:`bit_torque`."""
    eps2 = rock.eps_rad_s**2
    s = w * w + eps2
    wob_term = -rock.a1_m_s + rock.a2_m_n_s * wob
    d_w = (
        wob_term * rock.a4_n_rad * w * w * (3.0 * eps2 - w * w) / s**3
        + rock.a3_m_rad * rock.a4_n_rad * 3.0 * w * w * eps2 / s**2.5
        + rock.a5_n_m * eps2 / s**1.5
    )
    d_wob = rock.a2_m_n_s * rock.a4_n_rad * w**3 / s**2
    return d_w, d_wob


def rate_of_penetration(
    w: np.ndarray | float, wob: np.ndarray | float, rock: RockParams
) -> np.ndarray:
    """Rate of penetration [m/s] under ``rock.rop_law``; zero while the bit turns backwards.

    ``linear``: ``−a1 + a2 · WOB + a3 · w``; ``regularized``: the same law with
    the regularized depth of cut, vanishing at ``w = 0``. A negative value (very
    low WOB) is clipped to zero: the bit cannot drill upwards.
    """
    w = np.asarray(w, dtype=float)
    wob_term = -rock.a1_m_s + rock.a2_m_n_s * np.asarray(wob, dtype=float)
    if rock.rop_law == "linear":
        rop = wob_term + rock.a3_m_rad * w
    else:
        s = w * w + rock.eps_rad_s**2
        w4 = w**4
        rop = wob_term * w4 / s**2 + rock.a3_m_rad * w4 / s**1.5
    return np.where(w >= 0.0, np.maximum(rop, 0.0), 0.0)


def rate_of_penetration_derivatives(
    w: float, wob: float, rock: RockParams
) -> tuple[float, float]:
    """``(∂ROP/∂w, ∂ROP/∂WOB)`` of :func:`rate_of_penetration` (zero where it is clipped)."""
    if float(rate_of_penetration(w, wob, rock)) <= 0.0:
        return 0.0, 0.0
    if rock.rop_law == "linear":
        return rock.a3_m_rad, rock.a2_m_n_s
    eps2 = rock.eps_rad_s**2
    s = w * w + eps2
    wob_term = -rock.a1_m_s + rock.a2_m_n_s * wob
    d_w = wob_term * 4.0 * w**3 * eps2 / s**3 + rock.a3_m_rad * w**3 * (w * w + 4.0 * eps2) / s**2.5
    return d_w, rock.a2_m_n_s * w**4 / s**2
