"""Top-drive laws: PI speed control and the axial force (spec §7)."""

from __future__ import annotations

import numpy as np

from pipeline.model.parameters import ExcitationParams, TopDriveParams


def drive_torque(
    t_s: np.ndarray | float,
    top_angle_rad: np.ndarray | float,
    top_speed_rad_s: np.ndarray | float,
    top_drive: TopDriveParams,
) -> np.ndarray:
    """PI torque [N m]: ``k_p (Ω_r − φ̇(0)) + k_i (Ω_r t − φ(0))``."""
    omega = top_drive.target_rad_s
    return top_drive.kp * (omega - np.asarray(top_speed_rad_s)) + top_drive.ki * (
        omega * np.asarray(t_s) - np.asarray(top_angle_rad)
    )


def axial_top_force(
    t_s: np.ndarray | float,
    top_velocity_m_s: np.ndarray | float,
    top_drive: TopDriveParams,
    excitation: ExcitationParams,
) -> np.ndarray:
    """Dynamic axial force on the top drive [N], positive downward, beyond the static hook load.

    ``−A_ex sin(ω_ex t)``: a positive amplitude first raises the hook load (the
    WOB first drops); ``−k_d u̇(0)`` always damps the top drive's axial motion.
    """
    t = np.asarray(t_s)
    return -excitation.amplitude_n * np.sin(excitation.frequency_rad_s * t) - top_drive.kd * (
        np.asarray(top_velocity_m_s)
    )
