"""The packed layout of the compiled kernels: every offset they read, defined once.

Four arrays carry one model into the kernels, built by :func:`pack` from the model's
own assembly (:class:`~pipeline.model.dynamics.DrillStringODE`):

``par`` (``N_SCALARS``,) float
    Scalars, at the offsets below (``par[KP]``, never ``par[0]``).
``coef`` (n_torsion, ``N_COEFFICIENTS``) float, node-major
    Row ``i`` holds every matrix entry the O(N) sweeps read at node ``i``, both blocks
    side by side: block base (``AXIAL_BLOCK``, ``TORSION_BLOCK``) plus field
    (``MASS_DIAG`` …). Entries beyond a block's size are zero.
``idx`` (``N_SLOTS``,) int
    Where each part of the state vector starts and the block sizes, copied from
    :class:`~pipeline.model.dynamics.StateLayout`, so no kernel re-derives an offset.
``fac`` (n_torsion, ``N_SHIFTED``) float, node-major
    The Rosenbrock methods' Thomas factors of each block's shifted matrix.
``sampled`` (k,) int
    The state components the reported histories read (:func:`sampled_components`):
    only these are interpolated at output times (and, under unilateral contact, at the
    probes of the contact events, which read the same components).
``events`` (``MAX_EVENTS``, ``N_EVENT_COLUMNS``) float
    The contact events a kernel located, ``state[N_EVENTS]`` rows of them.

The integrators keep their progress in ``state`` (``STATE_SLOTS``) and count their
work in ``counters`` (``N_COUNTERS``); they return one of the ``STATUS_*`` codes.
Adding a state or a scalar means adding its slot here and filling it in :func:`pack`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pipeline.model.contact import REST_SPEED_M_S
from pipeline.model.parameters import RPM_TO_RAD_S
from pipeline.model.result import HISTORY_SCALES, TIMESERIES_NAMES

if TYPE_CHECKING:
    from pipeline.model.dynamics import DrillStringODE, StateLayout

# ------------------------------------------------------------------ scalars par[…]
KP = 0  #: top-drive proportional gain [N m s/rad]
KI = 1  #: top-drive integral gain [N m/rad]
KD = 2  #: axial velocity feedback gain [N s/m]
TARGET = 3  #: target top-drive speed [rad/s]
AMPLITUDE = 4  #: axial excitation amplitude [N]
FREQUENCY = 5  #: axial excitation frequency [rad/s]
WOB_STATIC = 6  #: static weight on bit [N]
ROW_MASS = 7  #: bit row of the full axial mass, coupling node N − 1 [kg]
ROW_DAMPING = 8  #: … of the axial damping [N s/m]
ROW_STIFFNESS = 9  #: … of the axial stiffness [N/m]
EPS = 10  #: regularization speed of the bit laws [rad/s]
A1 = 11  #: bit-law coefficients a1 … a5 (docs/model.md §6)
A2 = 12
A3 = 13
A4 = 14
A5 = 15
REGULARIZED = 16  #: 1.0 for the regularized ROP law, 0.0 for the linear one
DIVERGENCE = 17  #: top or bit speed that ends a run as diverged [rad/s]
HOOK_STATIC = 18  #: upward hook load at rest [N]
RESTITUTION = 19  #: coefficient of restitution of a touch-down [-]
REST_SPEED = 20  #: a rebound slower than this ends in contact [m/s]
FRICTION = 21  #: 1.0 when the wall friction acts (``coef[:, NORMAL]`` set), else 0.0
MU_STATIC = 22  #: wall friction: static and kinetic coefficients [-] …
MU_KINETIC = 23
FRICTION_SPEED = 24  #: … its regularization speed v_s [m/s] …
STRIBECK_SPEED = 25  #: … its Stribeck speed v_st [m/s] …
PLATEAU_SPEED = 26  #: … and the angular speed ending its static plateau ω_p [rad/s]
#: The RGD law (``bit.law = rgd``, docs/model.md §13): 1.0 when it acts, then its
#: constants a [m], ζ, ε [Pa], σ [Pa], l [m], μ, γ, the speed scales v_s [m/s], ω_s [rad/s],
#: the blades n, and the surface's slope in angle before the run, d₀/2π [m/rad]
RGD = 27
RGD_RADIUS = 28
RGD_ZETA = 29
RGD_EPS = 30
RGD_SIGMA = 31
RGD_WEAR = 32
RGD_MU = 33
RGD_GAMMA = 34
RGD_AXIAL_SPEED = 35
RGD_ANGULAR_SPEED = 36
BLADES = 37
SURFACE_SLOPE0 = 38
PRESCRIBED = 39  #: 1.0 when the top's rotation is prescribed (its acceleration held at 0)
FEED = 40  #: 1.0 when the top's axial motion is prescribed (``top_drive.axial = feed``)
N_SCALARS = 41

# ----------------------------------------------------- node-major coefficients coef[i, …]
MASS_DIAG = 0
MASS_OFF = 1  #: entry (i, i + 1)
STIFF_DIAG = 2
STIFF_OFF = 3
DAMP_DIAG = 4
DAMP_OFF = 5
MASS_INV_PIVOT = 6  #: Thomas factors of the mass: inverse pivots …
MASS_BACK = 7  #: … and back-substitution multipliers ``off_i / pivot_i``
BLOCK_WIDTH = 8
AXIAL_BLOCK = 0
TORSION_BLOCK = BLOCK_WIDTH
#: The axial block with the bit row (n_axial + 1 rows): the string in flight (unilateral
#: contact); zero for a locked bit.
FLIGHT_BLOCK = 2 * BLOCK_WIDTH
#: ``M⁻¹ e_b`` of the flight block: velocity change per unit impulse on the bit [1/kg]
IMPACT_RESPONSE = 3 * BLOCK_WIDTH
#: the node's share of the wall's normal force [N] and its contact radius [m]
NORMAL = 3 * BLOCK_WIDTH + 1
RADIUS = 3 * BLOCK_WIDTH + 2
#: RGD: Thomas factors (inverse pivots, back-substitution multipliers) of the axial block
#: with the bit and of the torsional block, from the row below the top when the top's
#: row is held (feed, prescribed rotation); zero otherwise
RGD_AXIAL_INV_PIVOT = 3 * BLOCK_WIDTH + 3
RGD_AXIAL_BACK = 3 * BLOCK_WIDTH + 4
RGD_TORSION_INV_PIVOT = 3 * BLOCK_WIDTH + 5
RGD_TORSION_BACK = 3 * BLOCK_WIDTH + 6
N_COEFFICIENTS = 3 * BLOCK_WIDTH + 7

# ---------------------- factors of the shifted system M + s D' + s² K', fac[i, …]
SHIFTED_OFF = 0  #: off-diagonal entry (i, i + 1)
SHIFTED_INV_PIVOT = 1
SHIFTED_BACK = 2  #: back-substitution multiplier
SHIFTED_AXIAL = 0  #: block bases
SHIFTED_TORSION = 3
#: the wall friction's slopes −∂F/∂u̇ and −∂T/∂φ̇ at the step's start, per node (the
#: diagonal of its Jacobian, added to ``D'``; zero without friction)
SLOPE_AXIAL = 6
SLOPE_TORSION = 7
N_SHIFTED = 8

# ----------------------------------------------------------- state slots idx[…]
AXIAL = 0  #: first axial displacement
TWIST = 1  #: first twist angle
AXIAL_RATE = 2  #: first axial velocity
TWIST_RATE = 3  #: first twist rate (the top drive's speed)
PENETRATION = 4  #: the penetration
STATE_SIZE = 5
N_AXIAL = 6  #: axial nodes (the bit's axial dof locked)
N_TORSION = 7  #: torsional nodes
#: the bit's axial displacement under unilateral contact (its velocity and the contact
#: phase follow: 1.0 on bottom, 0.0 in flight); -1 for a locked bit
BIT_AXIAL = 8
N_SLOTS = 9

# ---------------------------------------------- integrator progress state[…]
T = 0  #: current time [s]
T_END = 1  #: final time [s]
H = 2  #: next step size [s]
NEXT_SAMPLE = 3  #: index of the next output time
ERR_OLD = 4  #: error norm of the last accepted step (PI / predictive control)
H_OLD = 5  #: size of the last accepted step [s]
REJECTED_LAST = 6  #: 1.0 if the last step was rejected
N_EVENTS = 7  #: contact events written to ``events`` so far
N_KNOTS = 8  #: RGD: knots of the rock surface written to ``knots`` so far
STATE_SLOTS = 9

# --------------------------------------------- rock-surface knots knots[k, …] (RGD)
#: one row per accepted step whose end passed the largest bit angle so far, the columns
#: of ``rgd.RockSurface.knots``: time, bit angle, its rate and acceleration, the bit's
#: axial position, its rate and acceleration, and 1.0 where the blade cut
KNOT_T, KNOT_ANGLE, KNOT_RATE, KNOT_ACCELERATION = 0, 1, 2, 3
KNOT_POSITION, KNOT_VELOCITY, KNOT_AXIAL_ACCELERATION, KNOT_CUT = 4, 5, 6, 7
N_KNOT_COLUMNS = 8
#: rows of the first knots buffer; a kernel that fills one returns ``STATUS_KNOTS_FULL``
#: and the driver doubles it
KNOTS_START = 4096
#: rows of the RGD kernels' scratch array ``work`` (RGD_WORK_ROWS, n_torsion + 1: the last
#: column stays 0, the missing neighbour of the last node)
RGD_WORK_ROWS = 8

# ------------------------------------------ contact events events[k, …] (unilateral)
#: one row per lift-off or touch-down, the columns of ``result.CONTACT_EVENT_COLUMNS``
EVENT_T, EVENT_KIND, EVENT_SPEED, EVENT_IMPULSE = 0, 1, 2, 3
N_EVENT_COLUMNS = 4
#: rows of the events buffer; a kernel that fills it returns ``STATUS_EVENTS_FULL``
MAX_EVENTS = 4096

# ------------------------------------------------------------------ counters[…]
STEPS = 0  #: accepted steps
REJECTED = 1  #: rejected steps
RHS_EVALS = 2
JAC_EVALS = 3  #: Jacobian (bit sensitivity) evaluations
SOLVES = 4  #: linear solves
N_COUNTERS = 5

# -------------------------------------------------------------------- statuses
STATUS_RUNNING = 0  #: the step budget of this call ran out first
STATUS_DONE = 1
STATUS_DIVERGED = 2
STATUS_STEP_TOO_SMALL = 3
STATUS_NONFINITE = 4
STATUS_EVENTS_FULL = 5  #: the events buffer is full: the driver empties it and calls again
STATUS_KNOTS_FULL = 6  #: the knots buffer is full: the driver enlarges it and calls again

# ------------------------------------------- output rows (the model's history names)
OUT_T = TIMESERIES_NAMES.index("t_s")
OUT_TOP_RPM = TIMESERIES_NAMES.index("top_rpm")
OUT_BIT_RPM = TIMESERIES_NAMES.index("bit_rpm")
OUT_TOP_ANGLE = TIMESERIES_NAMES.index("top_angle_rad")
OUT_BIT_ANGLE = TIMESERIES_NAMES.index("bit_angle_rad")
OUT_TOP_TORQUE = TIMESERIES_NAMES.index("torque_top_knm")
OUT_TOB = TIMESERIES_NAMES.index("tob_knm")
OUT_WOB = TIMESERIES_NAMES.index("wob_kn")
OUT_HOOK = TIMESERIES_NAMES.index("hook_kn")
OUT_ROP = TIMESERIES_NAMES.index("rop_m_h")
OUT_PENETRATION = TIMESERIES_NAMES.index("penetration_m")
OUT_BIT_LIFT = TIMESERIES_NAMES.index("bit_lift_mm")
OUT_FRICTION = TIMESERIES_NAMES.index("friction_torque_knm")
N_OUTPUTS = len(TIMESERIES_NAMES)
#: Each output row's factor from the SI sample to its stored unit (result.HISTORY_SCALES).
OUT_SCALES = tuple(HISTORY_SCALES[name] for name in TIMESERIES_NAMES)

_BLOCK_FIELDS = (
    (MASS_DIAG, "mass", "diag"),
    (MASS_OFF, "mass", "off"),
    (STIFF_DIAG, "stiffness", "diag"),
    (STIFF_OFF, "stiffness", "off"),
    (DAMP_DIAG, "damping", "diag"),
    (DAMP_OFF, "damping", "off"),
)


@dataclass(frozen=True)
class Packed:
    """One model as the kernels read it (see the module docstring)."""

    par: np.ndarray
    coef: np.ndarray
    idx: np.ndarray
    sampled: np.ndarray


def pack(ode: DrillStringODE) -> Packed:
    """The packed arrays of a :class:`~pipeline.model.dynamics.DrillStringODE`."""
    coef, idx, sampled = pack_structure(ode)
    return Packed(pack_scalars(ode), coef, idx, sampled)


def pack_structure(ode: DrillStringODE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(coef, idx, sampled)``: what depends on the assembly only (runs may share it)."""
    a, lay = ode.assembly, ode.layout
    if a.n_torsion != a.n_axial + 1:
        raise ValueError("the kernels expect one torsional node more than axial ones")
    coef = np.zeros((a.n_torsion, N_COEFFICIENTS))
    blocks = [(AXIAL_BLOCK, a.axial), (TORSION_BLOCK, a.torsion)]
    if lay.contact:
        blocks.append((FLIGHT_BLOCK, a.axial_full))
        coef[:, IMPACT_RESPONSE] = ode.impact_response()
    for base, blk in blocks:
        for column, matrix, part in _BLOCK_FIELDS:
            values = getattr(getattr(blk, matrix), part)
            coef[: values.size, base + column] = values
        n = blk.mass.size
        inv_pivot, back = _thomas(blk.mass.diag, blk.mass.off)
        coef[:n, base + MASS_INV_PIVOT] = inv_pivot
        coef[: n - 1, base + MASS_BACK] = back
    if ode.rgd:
        held = (
            (RGD_AXIAL_INV_PIVOT, RGD_AXIAL_BACK, a.axial_full, ode.feed),
            (RGD_TORSION_INV_PIVOT, RGD_TORSION_BACK, a.torsion, ode.prescribed),
        )
        for pivot_col, back_col, blk, top_held in held:
            first = 1 if top_held else 0
            inv_pivot, back = _thomas(blk.mass.diag[first:], blk.mass.off[first:])
            coef[first:, pivot_col] = inv_pivot
            coef[first : a.n_torsion - 1, back_col] = back
    if ode.friction is not None:
        coef[:, NORMAL] = ode.friction.normal_n
        coef[:, RADIUS] = ode.friction.radius_m
    idx = np.zeros(N_SLOTS, dtype=np.int64)
    idx[AXIAL], idx[TWIST] = lay.axial.start, lay.twist.start
    idx[AXIAL_RATE], idx[TWIST_RATE] = lay.axial_rate.start, lay.twist_rate.start
    idx[PENETRATION], idx[STATE_SIZE] = lay.penetration, lay.size
    idx[N_AXIAL], idx[N_TORSION] = lay.n_axial, lay.n_torsion
    idx[BIT_AXIAL] = lay.bit_axial
    return coef, idx, sampled_components(lay, ode.friction is not None)


def pack_scalars(ode: DrillStringODE) -> np.ndarray:
    """``par``: the scalars of one run."""
    p, a = ode.params, ode.assembly
    rock, drive = ode.rock, p.top_drive
    par = np.zeros(N_SCALARS)
    par[KP], par[KI] = ode.gains  # those of top_drive.controller
    par[KD], par[TARGET] = drive.kd, drive.target_rad_s
    par[AMPLITUDE] = p.excitation.amplitude_n
    par[FREQUENCY] = p.excitation.frequency_rad_s
    par[WOB_STATIC] = rock.wob_n
    par[ROW_MASS] = a.axial_full.mass.off[-1]
    par[ROW_DAMPING] = a.axial_full.damping.off[-1]
    par[ROW_STIFFNESS] = a.axial_full.stiffness.off[-1]
    par[EPS] = rock.eps_rad_s
    par[A1], par[A2], par[A3] = rock.a1_m_s, rock.a2_m_n_s, rock.a3_m_rad
    par[A4], par[A5] = rock.a4_n_rad, rock.a5_n_m
    par[REGULARIZED] = 1.0 if rock.rop_law == "regularized" else 0.0
    par[DIVERGENCE] = p.simulation.divergence_rpm * RPM_TO_RAD_S
    par[HOOK_STATIC] = a.static_hook_load_n
    par[RESTITUTION] = p.bit.restitution
    par[REST_SPEED] = REST_SPEED_M_S
    well = p.well
    par[FRICTION] = 1.0 if ode.friction is not None else 0.0
    par[MU_STATIC], par[MU_KINETIC] = well.friction_static, well.friction_kinetic
    par[FRICTION_SPEED], par[STRIBECK_SPEED] = well.friction_speed_m_s, well.friction_stribeck_m_s
    par[PLATEAU_SPEED] = well.friction_plateau_rad_s
    bit = p.bit
    if bit.rgd:  # the static WOB is the model's: under feed that of steady drilling
        par[WOB_STATIC] = ode.static_wob_n
        par[RGD] = 1.0
        par[RGD_RADIUS], par[RGD_ZETA] = bit.radius_m, p.rock.cutting_inclination
        par[RGD_EPS], par[RGD_SIGMA] = p.rock.intrinsic_energy_pa, p.rock.contact_stress_pa
        par[RGD_WEAR], par[RGD_MU], par[RGD_GAMMA] = bit.wear_flat_m, bit.friction, bit.geometry
        par[RGD_AXIAL_SPEED] = bit.rgd_axial_speed_m_s
        par[RGD_ANGULAR_SPEED] = bit.rgd_angular_speed_rad_s
        par[BLADES] = bit.blades
        par[SURFACE_SLOPE0] = ode.depth0_m / (2.0 * np.pi)
    par[PRESCRIBED] = 1.0 if drive.prescribed else 0.0
    par[FEED] = 1.0 if drive.feed else 0.0
    return par


def sampled_components(lay: StateLayout, friction: bool = False) -> np.ndarray:
    """Indices of the state a history sample reads: the whole axial block (for the WOB),
    both ends of the twist and its rate, and the penetration; with wall friction every
    twist rate too (the friction's torque and its share in the WOB)."""
    ends = [lay.twist.start, lay.twist.stop - 1, lay.twist_rate.start, lay.twist_rate.stop - 1]
    parts = [
        np.arange(lay.axial.start, lay.axial.stop),
        np.arange(lay.axial_rate.start, lay.axial_rate.stop),
        np.array(ends + [lay.penetration]),
    ]
    if friction:
        parts.append(np.arange(lay.twist_rate.start, lay.twist_rate.stop))
    if lay.contact:
        parts.append(np.arange(lay.bit_axial, lay.size))
    return np.unique(np.concatenate(parts)).astype(np.int64)


def _thomas(diag: np.ndarray, off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse pivots and back-substitution multipliers of a symmetric tridiagonal matrix."""
    n = diag.size
    inv_pivot = np.empty(n)
    back = np.zeros(max(n - 1, 0))
    pivot = float(diag[0])
    for i in range(n):
        if i > 0:
            pivot = float(diag[i]) - float(off[i - 1]) * back[i - 1]
        inv_pivot[i] = 1.0 / pivot
        if i < n - 1:
            back[i] = float(off[i]) * inv_pivot[i]
    return inv_pivot, back
