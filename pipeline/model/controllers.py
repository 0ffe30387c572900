"""Top-drive speed controllers: the reference PI and stick-slip mitigation designs.

Every design here is a PI law ``T = k_p (Ω_r − φ̇(0)) + k_i (Ω_r t − φ(0))``
whose gains are derived from the string's own properties, so the simulation
kernels and the linear analysis take them unchanged (``top_drive.controller``):

``pi``
    The reference study's controller, with ``top_drive.kp`` and ``top_drive.ki``.

``impedance``
    A torsionally impedance-matched top drive: ``k_p = ζ = J √(G ρ)``, the
    pipe's characteristic torsional impedance, so that a torsional wave arriving
    at the top is absorbed rather than reflected back down; the integral gain
    ``top_drive.ki`` only holds the mean speed. After Tucker & Wang, "On the
    effective control of torsional vibrations in drilling systems", J. Sound
    Vib. 224 (1999) 101–122, and the soft-torque idea of Halsey, Kyllingstad &
    Kylling, "Torque feedback used to cure slip-stick motion", SPE 18049 (1988).

``softspeed``
    A PI tuned to absorb torsional waves at the string's stick-slip frequency
    ``ω_s``: ``k_i = J_top ω_s²`` cancels the top drive's inertia at ``ω_s`` (the
    top drive's impedance ``k_p + i(ω J_top − k_i/ω)`` is then real there) and
    ``k_p = ζ`` matches the pipe's impedance, so the reflection coefficient
    ``(ζ − k_p)/(ζ + k_p)`` vanishes at ``ω_s``. SoftSpeed tunes to the measured
    stick-slip period; here ``ω_s`` is that period predicted from the string: the
    frequency at which the plain PI (``top_drive.kp``, ``top_drive.ki``) loses
    stability (its controller mode at the critical bit slope, see
    :mod:`pipeline.model.spectrum`), which depends on the string, the end
    inertias and the gains but not on WOB or speed. After Kyllingstad &
    Nessjøen, "A new stick-slip prevention system", SPE/IADC 119660 (2009)
    (NOV's SoftSpeed), and Dwars, "Recent advances in soft torque rotary
    systems", SPE/IADC 173037 (2015).

``prescribed``
    No controller: the top turns at the target speed exactly (the boundary of the
    research models, e.g. Aarsnes & van de Wouw 2019); its torque is whatever that
    motion takes (:class:`pipeline.model.dynamics.DrillStringODE`).

In the field the mitigation designs pair with the target speed set by the
driller; here, as in those papers, they replace only the gains.
"""

from __future__ import annotations

import functools
import math

import scipy.linalg

from pipeline.model.parameters import ModelParams
from pipeline.model.spectrum import onset_frequency, torsional_impedance

#: Names of ``top_drive.controller``.
CONTROLLERS = ("pi", "impedance", "softspeed", "prescribed")


def pinned_top_frequency(params: ModelParams) -> float:
    """Lowest torsional natural frequency [rad/s] with the top drive held fixed and the bit free.

    The pendulum mode of the bit on the twisting pipe: the stick-slip frequency
    of a stiff top drive, computed on the model's mesh.
    """
    from pipeline.model.assembly import assemble  # local: assembly is not needed for `pi`

    torsion = assemble(params).torsion
    mass = torsion.mass.to_dense()[1:, 1:]
    stiffness = torsion.stiffness.to_dense()[1:, 1:]
    lowest = scipy.linalg.eigh(stiffness, mass, eigvals_only=True, subset_by_index=[0, 0])
    return math.sqrt(max(float(lowest[0]), 0.0))


@functools.lru_cache(maxsize=256)
def stick_slip_frequency(params: ModelParams) -> float:
    """Frequency [rad/s] of the stick-slip the plain PI would show: its controller mode at onset.

    Falls back to :func:`pinned_top_frequency` when no bit slope destabilizes
    the controller mode.
    """
    omega = onset_frequency(params, params.top_drive.kp, params.top_drive.ki)
    return omega if math.isfinite(omega) and omega > 0.0 else pinned_top_frequency(params)


def controller_gains(params: ModelParams) -> tuple[float, float]:
    """``(k_p [N m s/rad], k_i [N m/rad])`` of ``top_drive.controller``."""
    td = params.top_drive
    if td.controller in ("pi", "prescribed"):  # prescribed: the top's speed held, gains unused
        return td.kp, td.ki
    if td.controller == "impedance":
        return torsional_impedance(params), td.ki
    if td.controller == "softspeed":
        omega = stick_slip_frequency(params)
        return torsional_impedance(params), td.inertia_kg_m2 * omega**2
    raise ValueError(f"unknown top_drive.controller {td.controller!r}")  # CHOICES prevents it
