"""Top-drive laws: PI speed control and the axial force (docs/model.md §7).

Plain arithmetic on numbers or arrays, so the compiled kernel reuses them.
"""

from __future__ import annotations

import numpy as np

from pipeline.model.parameters import ExcitationParams, TopDriveParams


def pi_torque_law(t, angle, speed, target, kp, ki):
    """PI torque [N m]: ``k_p (Ω_r − φ̇(0)) + k_i (Ω_r t − φ(0))``."""
    return kp * (target - speed) + ki * (target * t - angle)


def axial_force_law(t, velocity, amplitude, frequency, kd):
    """Dynamic axial top-drive force [N], positive downward, beyond the static hook load.

    ``−A_ex sin(ω_ex t)``: a positive amplitude first raises the hook load (the
    WOB first drops); ``−k_d u̇(0)`` always damps the top drive's axial motion.
    """
    return -amplitude * np.sin(frequency * t) - kd * velocity


def drive_torque(
    t_s: np.ndarray | float,
    top_angle_rad: np.ndarray | float,
    top_speed_rad_s: np.ndarray | float,
    top_drive: TopDriveParams,
    gains: tuple[float, float] | None = None,
) -> np.ndarray:
    """:func:`pi_torque_law` at the target speed of ``top_drive`` [N m].

    ``gains`` ``(k_p, k_i)``: those of the chosen controller
    (:func:`pipeline.model.controllers.controller_gains`); by default
    ``top_drive.kp`` and ``top_drive.ki``.
    """
    kp, ki = (top_drive.kp, top_drive.ki) if gains is None else gains
    return np.asarray(
        pi_torque_law(
            np.asarray(t_s),
            np.asarray(top_angle_rad),
            np.asarray(top_speed_rad_s),
            top_drive.target_rad_s,
            kp,
            ki,
        )
    )


def axial_top_force(
    t_s: np.ndarray | float,
    top_velocity_m_s: np.ndarray | float,
    top_drive: TopDriveParams,
    excitation: ExcitationParams,
) -> np.ndarray:
    """:func:`axial_force_law` with ``excitation`` and the feedback gain of ``top_drive`` [N]."""
    return np.asarray(
        axial_force_law(
            np.asarray(t_s),
            np.asarray(top_velocity_m_s),
            excitation.amplitude_n,
            excitation.frequency_rad_s,
            top_drive.kd,
        )
    )
