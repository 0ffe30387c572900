"""First-order state-space form of the drill string, its Jacobian and its output quantities.

State ``y = [v, φ, v̇, φ̇, p]``: axial displacements around the static
configuration at nodes ``0 … N−1`` (the bit's axial dof is locked), twist
angles at nodes ``0 … N``, their rates, and the penetration ``p`` [m].
The axial block is linear and driven only by the top-drive force; it feeds the
torsional block through the dynamic WOB (the bit-row reaction force, docs/model.md §5).

Under ``bit.law = "rgd"`` the same three entries carry the bit's free axial dof (the
phase stays 1.0): the rock force follows the RGD law from the depth of cut against the
rock surface the blades left, which the integrator records as it goes
(:mod:`pipeline.model.rgd_dynamics`, :attr:`DrillStringODE.surface`). A prescribed top rotation
(``top_drive.controller = "prescribed"``) or feed (``top_drive.axial = "feed"``) holds
the top node's acceleration at 0 and solves the other rows; the top's torque or force
is then the top row's reaction.

Under ``bit.contact = "unilateral"`` three entries follow: the bit's axial
displacement ``u_b`` and velocity (around the hole bottom, so ``u_b < 0`` is
above it) and the contact phase, 1.0 on bottom and 0.0 in flight. The phase is
constant between events (its rate is 0); the events that switch it are located
by the integrators (:mod:`pipeline.model.contact`, docs/model.md §10). On bottom ``u_b = u̇_b = 0``
and the equations are those of the locked bit; in flight the bit row joins the
axial block with no rock force, and the bit neither cuts nor feels torque.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pipeline.errors import ParameterError
from pipeline.model.assembly import StringAssembly, assemble
from pipeline.model.bit_rock import (
    acting_rock,
    bit_torque,
    bit_torque_derivatives,
    rate_of_penetration,
    rate_of_penetration_derivatives,
)
from pipeline.model.control import axial_top_force, drive_torque
from pipeline.model.controllers import controller_gains
from pipeline.model.parameters import ModelParams
from pipeline.model.result import HISTORY_SCALES
from pipeline.model.rgd import TWO_PI, RockSurface
from pipeline.model.rgd_dynamics import RgdBit, rgd_rates, steady_start
from pipeline.model.tridiagonal import Tridiagonal
from pipeline.model.wall_friction import (
    friction_law,
    friction_law_derivatives,
    law_coefficients,
)

#: Half-bandwidth kept of the inverse consistent mass in the Jacobian. Its entries
#: decay like (2 − √3)^k ≈ 0.27^k away from the diagonal, so the dropped part is
#: below 1e-11 of the kept one: the Jacobian is banded and exact to round-off.
INVERSE_MASS_HALF_BANDWIDTH = 20


class _MassSolver:
    """Solves ``M x = b`` for a fixed tridiagonal mass, O(n) per solve."""

    def __init__(self, mass: Tridiagonal) -> None:
        self._lumped = not mass.off.any()
        self._diag = mass.diag
        self._mass = mass
        # Both built on first use (the fast path, one per run, uses neither).
        self._lu: spla.SuperLU | None = None
        self._bands: np.ndarray | None = None

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self._lumped:
            return b / (self._diag if b.ndim == 1 else self._diag[:, None])
        if b.ndim == 2:  # many right-hand sides: LAPACK's banded solver beats SuperLU's loop
            if self._bands is None:
                self._bands = np.zeros((3, self._diag.size))
                self._bands[0, 1:] = self._mass.off
                self._bands[1] = self._diag
                self._bands[2, :-1] = self._mass.off
            return scipy.linalg.solve_banded((1, 1), self._bands, b, check_finite=False)
        if self._lu is None:
            self._lu = spla.splu(self._mass.to_sparse())
        return self._lu.solve(b)

    def banded_inverse(self, half_bandwidth: int) -> sp.csr_matrix:
        n = self._diag.size
        if self._lumped:
            return sp.diags(1.0 / self._diag, format="csr")
        inverse = self.solve(np.eye(n))
        rows, cols = np.indices((n, n))
        inverse[np.abs(rows - cols) > half_bandwidth] = 0.0
        return sp.csr_matrix(inverse)


@dataclass(frozen=True)
class StateLayout:
    """Index ranges of the state vector's parts."""

    n_axial: int
    n_torsion: int
    contact: bool = False  #: the bit's axial dof and contact phase follow (unilateral)

    @property
    def size(self) -> int:
        return self.penetration + 1 + (3 if self.contact else 0)

    @property
    def axial(self) -> slice:
        return slice(0, self.n_axial)

    @property
    def twist(self) -> slice:
        return slice(self.n_axial, self.n_axial + self.n_torsion)

    @property
    def axial_rate(self) -> slice:
        start = self.n_axial + self.n_torsion
        return slice(start, start + self.n_axial)

    @property
    def twist_rate(self) -> slice:
        start = 2 * self.n_axial + self.n_torsion
        return slice(start, start + self.n_torsion)

    @property
    def penetration(self) -> int:
        return 2 * (self.n_axial + self.n_torsion)

    @property
    def bit_axial(self) -> int:
        """Index of the bit's axial displacement (unilateral contact; then its velocity, the
        phase); -1 for a locked bit."""
        return self.penetration + 1 if self.contact else -1

    @property
    def bit_axial_rate(self) -> int:
        return self.bit_axial + 1 if self.contact else -1

    @property
    def phase(self) -> int:
        """Index of the contact phase: 1.0 on bottom, 0.0 in flight."""
        return self.bit_axial + 2 if self.contact else -1


def _below_top(mass: Tridiagonal) -> Tridiagonal:
    """The rows and columns of a block below its top node."""
    return Tridiagonal(mass.diag[1:].copy(), mass.off[1:].copy())


class DrillStringODE:
    """Right-hand side ``ẏ = f(t, y)``, its banded Jacobian and the derived outputs."""

    def __init__(self, params: ModelParams, assembly: StringAssembly | None = None) -> None:
        self.params = params
        bit, rock, drive = params.bit, params.rock, params.top_drive
        self.rgd = bit.rgd
        #: RGD: depth of cut per revolution of the steady drilling the run starts from [m]
        self.depth0_m = 0.0
        wob_static_n = rock.wob_n
        if self.rgd:
            start = steady_start(params)
            self.depth0_m, wob_static_n = start.depth_of_cut_m, start.wob_n
            if drive.feed and assembly is None:  # static: steady drilling at the feed rate
                steady = dataclasses.replace(rock, wob_kn=wob_static_n / 1e3)
                assembly = assemble(dataclasses.replace(params, rock=steady))
        self.assembly = assembly if assembly is not None else assemble(params)
        a = self.assembly
        self.layout = StateLayout(a.n_axial, a.n_torsion, params.bit.free_axial)
        lay = self.layout
        #: RGD: the bit's law and the rock surface it cuts (:mod:`pipeline.model.rgd_dynamics`)
        self.rgd_bit_model: RgdBit | None = (
            RgdBit(
                params,
                self.depth0_m,
                lay.twist.stop - 1,
                lay.twist_rate.stop - 1,
                lay.bit_axial,
                lay.bit_axial_rate,
            )
            if self.rgd
            else None
        )
        self._axial_mass = _MassSolver(a.axial.mass)
        self._axial_full_mass = _MassSolver(a.axial_full.mass)
        self._torsion_mass = _MassSolver(a.torsion.mass)
        # Bit row of the full axial equations, coupling node N − 1 to the locked bit dof.
        self._bit_row_mass = float(a.axial_full.mass.off[-1])
        self._bit_row_damping = float(a.axial_full.damping.off[-1])
        self._bit_row_stiffness = float(a.axial_full.stiffness.off[-1])
        #: the rock law the bit feels (all zero off bottom)
        self.rock = acting_rock(params)
        self._wob_static_n = wob_static_n if params.bit.on_bottom else 0.0
        #: wall friction: each node's normal force [N] and contact radius [m], or None
        self.friction: WallFriction | None = (
            WallFriction.of(params, self.assembly) if params.well.friction else None
        )
        #: ``(k_p, k_i)`` of ``top_drive.controller``.
        self.gains = controller_gains(params)
        self._jacobian_constant: sp.csr_matrix | None = None
        self.prescribed = drive.prescribed
        self.feed = drive.feed
        # Mass solvers of the rows below the top, for a prescribed top (its acceleration 0).
        self._torsion_below_top = _MassSolver(_below_top(a.torsion.mass))
        self._flight_below_top = _MassSolver(_below_top(a.axial_full.mass))
        self._axial_below_top = _MassSolver(_below_top(a.axial.mass))

    @property
    def static_wob_n(self) -> float:
        """The WOB the static configuration carries [N] (under RGD feed: steady drilling's)."""
        return self._wob_static_n

    # ----------------------------------------------------------------- state
    def initial_state(self) -> np.ndarray:
        """Static configuration, no twist, every node turning at ``simulation.initial_rpm``
        (a prescribed top at its target). Under RGD the string moves down at the rate of
        steady drilling: the feed rate, or the initial depth of cut at the bit's speed."""
        if self.params.simulation.start == "steady":
            return self.steady_start_state()
        y0 = np.zeros(self.layout.size)
        y0[self.layout.twist_rate] = self.params.simulation.initial_rad_s
        if self.prescribed:
            y0[self.layout.twist_rate.start] = self.params.top_drive.target_rad_s
        if self.layout.contact:
            y0[self.layout.phase] = 1.0
        if self.rgd:
            if self.feed:
                rate = self.params.top_drive.feed_rate_m_s
            else:
                rate = self.depth0_m * max(self.params.simulation.initial_rad_s, 0.0) / TWO_PI
            y0[self.layout.axial_rate] = rate
            y0[self.layout.bit_axial_rate] = rate
        return y0

    def steady_start_state(self) -> np.ndarray:
        """``simulation.start = steady``: steady drilling at the target speed, kicked.

        Every node turns at the target, twisted so that the string carries the steady bit
        torque and the drag its damping puts on a uniform rotation (the top at its held
        angle, or at the angle whose integral action supplies that torque); axially the
        static configuration (under RGD: steady drilling at the feed or at the static WOB's
        depth of cut, the string moving down at that rate). Then every node below the top
        is given ``simulation.start_kick`` of the target speed more: a small disturbance
        that a linearly unstable steady state grows from and a stable one damps out (an
        exact steady state would stay put). Aarsnes & van de Wouw's runs start so too,
        their disturbance a unit WOB pulse over the first 15 travel times. Under the
        Tucker–Wang law the bit torque is the law's at the target speed and static WOB.
        """
        p = self.params
        kick = p.simulation.start_kick
        if p.well.friction:
            raise ParameterError(
                "simulation.start = steady does not take wall friction (well.friction) yet; "
                "use simulation.start = default"
            )
        if self.rgd:
            from pipeline.model.stability_rgd import steady

            bit_nm = steady(p).tob_n_m
        else:
            bit_nm = float(bit_torque(p.top_drive.target_rad_s, self.rock.wob_n, self.rock))
        lay, omega = self.layout, p.top_drive.target_rad_s
        tor = self.assembly.torsion
        stiffness, damping = tor.stiffness.to_dense(), tor.damping.to_dense()
        load = -damping @ np.full(damping.shape[0], omega)
        load[-1] -= bit_nm
        top_torque = -float(load.sum())  # K·1 = 0: the top carries the rest
        if self.prescribed:
            top_angle = 0.0
        else:
            ki = self.gains[1]
            if ki <= 0.0:
                raise ParameterError(
                    "simulation.start = steady needs integral action (k_i > 0) or a "
                    f"prescribed top; {p.top_drive.controller} has k_i = {ki}"
                )
            top_angle = -top_torque / ki  # k_i (Ω_r t − φ_top) at t = 0 supplies it
        twist = np.full(damping.shape[0], top_angle)
        twist[1:] += np.linalg.solve(stiffness[1:, 1:], load[1:])
        y0 = np.zeros(lay.size)
        y0[lay.twist] = twist
        y0[lay.twist_rate] = omega
        y0[lay.twist_rate.start + 1 : lay.twist_rate.stop] *= 1.0 + kick
        if lay.contact:
            y0[lay.phase] = 1.0
        if self.rgd:
            rate = p.top_drive.feed_rate_m_s if self.feed else self.depth0_m * omega / TWO_PI
            y0[lay.axial_rate] = rate
            y0[lay.bit_axial_rate] = rate
        return y0

    # ------------------------------------------------------------------- RGD
    @property
    def surface(self) -> RockSurface | None:
        """RGD: the rock surface the integrator has recorded (None before :meth:`start_surface`)."""
        return self.rgd_bit_model.surface if self.rgd_bit_model is not None else None

    def _rgd(self) -> RgdBit:
        if self.rgd_bit_model is None:
            raise RuntimeError("not an RGD model (bit.law = rgd)")
        return self.rgd_bit_model

    def start_surface(self, t: float, y: np.ndarray) -> None:
        """Begin the rock surface at state ``y`` (RGD): steady drilling at ``depth0_m`` before."""
        self._rgd().start(t, y, self.rhs)

    def record_surface(self, t: float, y: np.ndarray) -> None:
        """Record an accepted step's end in the rock surface (RGD)."""
        self._rgd().record(t, y, self.rhs)

    def rgd_bit(self, y: np.ndarray) -> tuple[float, float, float]:
        """``(d [m], WOB [N], TOB [N m])`` of the RGD law at state ``y``."""
        return self._rgd().forces(y)

    def _free_axial_acceleration(self, t: float, y: np.ndarray, rock_n: float) -> np.ndarray:
        """Axial accelerations of nodes ``0 … N`` with the bit dof free and the rock's force
        ``rock_n`` on it (a fed top's acceleration 0)."""
        lay, blk = self.layout, self.assembly.axial_full
        u = np.concatenate([y[lay.axial], y[lay.bit_axial : lay.bit_axial + 1]])
        ud = np.concatenate([y[lay.axial_rate], y[lay.bit_axial_rate : lay.bit_axial_rate + 1]])
        force = -blk.stiffness.matvec(u) - blk.damping.matvec(ud)
        force[-1] += self._wob_static_n - rock_n
        if self.feed:
            return self._below_top_solve(self._flight_below_top, force)
        force[0] += axial_top_force(t, ud[0], self.params.top_drive, self.params.excitation)
        return np.asarray(self._axial_full_mass.solve(force))

    def _twist_acceleration(self, t: float, y: np.ndarray, bit_torque_nm: float) -> np.ndarray:
        """Torsional accelerations with the bit torque given (a prescribed top's 0)."""
        lay, blk, p = self.layout, self.assembly.torsion, self.params
        phi, phid = y[lay.twist], y[lay.twist_rate]
        torque = -blk.stiffness.matvec(phi) - blk.damping.matvec(phid)
        torque[-1] -= bit_torque_nm
        if self.prescribed:
            return self._below_top_solve(self._torsion_below_top, torque)
        torque[0] += float(drive_torque(t, phi[0], phid[0], p.top_drive, self.gains))
        return np.asarray(self._torsion_mass.solve(torque))

    def _rhs_rgd(self, t: float, y: np.ndarray) -> np.ndarray:
        return rgd_rates(
            t, y, self.layout, self._rgd(), self._free_axial_acceleration, self._twist_acceleration
        )

    def top_reactions(self, t: float, y: np.ndarray) -> tuple[float, float]:
        """``(axial force [N] down, torque [N m])`` the top applies beyond the static hook
        load: the controller's and the excitation's, or a prescribed top's row reaction."""
        lay, a, p = self.layout, self.assembly, self.params
        f = self.rhs(t, y)
        if self.prescribed:
            blk = a.torsion
            row = (
                blk.mass.diag[0] * f[lay.twist_rate.start]
                + blk.mass.off[0] * f[lay.twist_rate.start + 1]
            )
            phi, phid = y[lay.twist], y[lay.twist_rate]
            torque = float(row + blk.stiffness.matvec(phi)[0] + blk.damping.matvec(phid)[0])
        else:
            torque = float(
                drive_torque(
                    t, y[lay.twist.start], y[lay.twist_rate.start], p.top_drive, self.gains
                )
            )
        if self.feed:
            free = self.rgd or not bool(self.on_bottom(y))
            blk = a.axial_full if free else a.axial
            u, ud = y[lay.axial], y[lay.axial_rate]
            if free:
                u, ud = np.r_[u, y[lay.bit_axial]], np.r_[ud, y[lay.bit_axial_rate]]
            accelerations = (
                np.r_[f[lay.axial_rate], f[lay.bit_axial_rate]] if free else f[lay.axial_rate]
            )
            acc1 = accelerations[1] if accelerations.size > 1 else 0.0
            row = blk.mass.diag[0] * f[lay.axial_rate.start] + blk.mass.off[0] * acc1
            force = float(row + blk.stiffness.matvec(u)[0] + blk.damping.matvec(ud)[0])
        else:
            force = float(axial_top_force(t, y[lay.axial_rate.start], p.top_drive, p.excitation))
        return force, torque

    def wob_n(self, y: np.ndarray, axial_acceleration: np.ndarray) -> np.ndarray:
        """Dynamic WOB [N], compression positive: minus the reaction at the locked bit dof."""
        lay = self.layout
        v_last = y[lay.axial.stop - 1]
        vd_last = y[lay.axial_rate.stop - 1]
        return self._wob_static_n - (
            self._bit_row_mass * axial_acceleration[-1]
            + self._bit_row_damping * vd_last
            + self._bit_row_stiffness * v_last
        )

    def axial_acceleration(self, t: np.ndarray | float, y: np.ndarray) -> np.ndarray:
        """``v̈`` of shape (n_axial,) or (n_axial, m) for states of shape (n,) or (n, m)."""
        lay, blk = self.layout, self.assembly.axial
        v, vd = y[lay.axial], y[lay.axial_rate]
        force = -blk.stiffness.matvec(v) - blk.damping.matvec(vd)
        if self.feed:  # the fed top's acceleration 0 (its slow relative motion: see rhs)
            return self._below_top_solve(self._axial_below_top, force)
        force[0] += axial_top_force(t, vd[0], self.params.top_drive, self.params.excitation)
        if self.friction is not None:
            force += self.friction.forces(vd, y[lay.twist_rate][: lay.n_axial])[0]
        return self._axial_mass.solve(force)

    @staticmethod
    def _below_top_solve(solver: _MassSolver, force: np.ndarray) -> np.ndarray:
        """Accelerations with the top node's held at 0 and the other rows solved."""
        acc = np.zeros_like(force)
        if force.shape[0] > 1:
            acc[1:] = solver.solve(force[1:])
        return acc

    def on_bottom(self, y: np.ndarray) -> bool | np.ndarray:
        """True where the bit is on the rock (always, for a locked bit)."""
        if not self.layout.contact:
            return True if y.ndim == 1 else np.ones(y.shape[1], dtype=bool)
        return y[self.layout.phase] >= 0.5

    def flight_acceleration(self, t: np.ndarray | float, y: np.ndarray) -> np.ndarray:
        """Axial accelerations of nodes ``0 … N`` with the bit off bottom (no rock force):
        the full axial block, loaded at the bit by the static WOB the rock no longer carries."""
        lay, blk = self.layout, self.assembly.axial_full
        u = np.concatenate([y[lay.axial], y[lay.bit_axial : lay.bit_axial + 1]])
        ud = np.concatenate([y[lay.axial_rate], y[lay.bit_axial_rate : lay.bit_axial_rate + 1]])
        force = -blk.stiffness.matvec(u) - blk.damping.matvec(ud)
        force[0] += axial_top_force(t, ud[0], self.params.top_drive, self.params.excitation)
        force[-1] += self._wob_static_n
        if self.feed:
            return self._below_top_solve(self._flight_below_top, force)
        return self._axial_full_mass.solve(force)

    def contact_force_n(self, t: float, y: np.ndarray) -> float:
        """The rock's force on the bit [N], compression positive; 0 in flight."""
        if not bool(self.on_bottom(y)):
            return 0.0
        return float(self.wob_n(y, self.axial_acceleration(t, y)))

    def impact_response(self) -> np.ndarray:
        """``M⁻¹ e_b`` of the full axial mass (nodes ``0 … N``): the velocity change per unit
        impulse on the bit dof [1/kg]; its last entry is ``e_bᵀ M⁻¹ e_b``."""
        unit = np.zeros(self.layout.n_axial + 1)
        unit[-1] = 1.0
        return np.asarray(self._axial_full_mass.solve(unit))

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """``ẏ`` at time ``t`` [s]."""
        if self.rgd:
            return self._rhs_rgd(t, y)
        p, lay, blk = self.params, self.layout, self.assembly.torsion
        dydt = np.empty_like(y)
        flying = not bool(self.on_bottom(y))
        if flying:
            acc = self.flight_acceleration(t, y)
            vdd = acc[:-1]
            wob = 0.0
        else:
            vdd = self.axial_acceleration(t, y)
            wob = float(self.wob_n(y, vdd))
        phi, phid = y[lay.twist], y[lay.twist_rate]
        w = float(phid[-1])
        if self.prescribed:
            tob = 0.0 if flying else float(bit_torque(w, wob, self.rock))
            dydt[lay.twist_rate] = self._twist_acceleration(t, y, tob)
        else:
            torque = -blk.stiffness.matvec(phi) - blk.damping.matvec(phid)
            torque[0] += float(drive_torque(t, phi[0], phid[0], p.top_drive, self.gains))
            if not flying:
                torque[-1] -= float(bit_torque(w, wob, self.rock))
            if self.friction is not None:
                torque += self.friction.torques(y[lay.axial_rate], phid)
            dydt[lay.twist_rate] = self._torsion_mass.solve(torque)
        dydt[lay.axial] = y[lay.axial_rate]
        dydt[lay.twist] = phid
        dydt[lay.axial_rate] = vdd
        dydt[lay.penetration] = 0.0 if flying else float(rate_of_penetration(w, wob, self.rock))
        if self.feed:  # the top's displacement from the hole bottom: feed minus ROP
            dydt[lay.axial.start] = p.top_drive.feed_rate_m_s - dydt[lay.penetration]
        if lay.contact:
            dydt[lay.bit_axial] = y[lay.bit_axial_rate]
            dydt[lay.bit_axial_rate] = acc[-1] if flying else 0.0
            dydt[lay.phase] = 0.0
        return dydt

    # --------------------------------------------------------------- jacobian
    def _constant_jacobian(self) -> sp.csr_matrix:
        if self._jacobian_constant is None:
            lay, p = self.layout, self.params
            bw = INVERSE_MASS_HALF_BANDWIDTH
            inv_a = self._axial_mass.banded_inverse(bw)
            inv_t = self._torsion_mass.banded_inverse(bw)
            na, nt = lay.n_axial, lay.n_torsion
            e0_a = sp.csr_matrix(([1.0], ([0], [0])), shape=(na, na))
            e0_t = sp.csr_matrix(([1.0], ([0], [0])), shape=(nt, nt))
            ax, tor = self.assembly.axial, self.assembly.torsion
            blocks = [[None] * 5 for _ in range(5)]
            blocks[0][2] = sp.identity(na)
            blocks[1][3] = sp.identity(nt)
            blocks[2][0] = -(inv_a @ ax.stiffness.to_sparse())
            blocks[2][2] = -(inv_a @ (ax.damping.to_sparse() + p.top_drive.kd * e0_a))
            blocks[3][1] = -(inv_t @ (tor.stiffness.to_sparse() + self.gains[1] * e0_t))
            blocks[3][3] = -(inv_t @ (tor.damping.to_sparse() + self.gains[0] * e0_t))
            blocks[4][4] = sp.csr_matrix((1, 1))
            self._jacobian_constant = sp.bmat(blocks, format="csr")
            self._inverse_axial, self._inverse_torsion = inv_a, inv_t
            self._inverse_torsion_last_column = inv_t[:, [nt - 1]].toarray().ravel()
        return self._jacobian_constant

    def jacobian(self, t: float, y: np.ndarray) -> sp.csr_matrix:
        """Banded ``∂f/∂y``: constant linear part plus the bit's nonlinear rank-one terms."""
        lay, rock = self.layout, self.rock
        constant = self._constant_jacobian()
        if self.friction is not None:
            constant = constant + self._friction_jacobian(y)
        vdd = self.axial_acceleration(t, y)
        wob = float(self.wob_n(y, vdd))
        w = float(y[lay.twist_rate.stop - 1])
        # ∂WOB/∂(v, v̇, φ̇): through v̈_{N−1} (a row of the linear and friction part) and
        # directly; the twist rates enter only through the wall friction.
        states = np.r_[
            np.arange(lay.axial.start, lay.axial.stop),
            np.arange(lay.axial_rate.start, lay.axial_rate.stop),
            np.arange(lay.twist_rate.start, lay.twist_rate.stop - 1)
            if self.friction is not None
            else np.arange(0),
        ]
        acc_row = constant[lay.axial_rate.stop - 1][:, states].toarray().ravel()
        d_wob = -self._bit_row_mass * acc_row
        d_wob[lay.n_axial - 1] -= self._bit_row_stiffness
        d_wob[2 * lay.n_axial - 1] -= self._bit_row_damping
        dt_dw, dt_dwob = bit_torque_derivatives(w, wob, rock)
        drop_dw, drop_dwob = rate_of_penetration_derivatives(w, wob, rock)
        row_cols = np.r_[states, lay.twist_rate.stop - 1]
        torque_row = np.r_[dt_dwob * d_wob, dt_dw]
        rop_row = np.r_[drop_dwob * d_wob, drop_dw]
        column = -self._inverse_torsion_last_column
        rows_t = np.nonzero(column)[0]
        outer = np.outer(column[rows_t], torque_row)
        rr = np.repeat(rows_t + lay.twist_rate.start, row_cols.size)
        cc = np.tile(row_cols, rows_t.size)
        r_all = np.r_[rr, np.full(row_cols.size, lay.penetration)]
        c_all = np.r_[cc, row_cols]
        v_all = np.r_[outer.ravel(), rop_row]
        update = sp.csr_matrix((v_all, (r_all, c_all)), shape=constant.shape)
        return constant + update

    def _friction_jacobian(self, y: np.ndarray) -> sp.csr_matrix:
        """The wall friction's part of ``∂f/∂y``: per node a 2 × 2 block in (u̇_i, φ̇_i),
        spread by the inverse masses into the rows of the accelerations."""
        lay = self.layout
        assert self.friction is not None
        self._constant_jacobian()  # sets the banded inverses
        na, nt = lay.n_axial, lay.n_torsion
        d_aa, d_at, d_ta, d_tt = self.friction.derivatives(y[lay.axial_rate], y[lay.twist_rate])
        rows_a = sp.csr_matrix((d_aa[:na], (np.arange(na), np.arange(na))), shape=(na, na))
        cross_a = sp.csr_matrix((d_at[:na], (np.arange(na), np.arange(na))), shape=(na, nt))
        cross_t = sp.csr_matrix((d_ta[:na], (np.arange(na), np.arange(na))), shape=(nt, na))
        rows_t = sp.csr_matrix((d_tt, (np.arange(nt), np.arange(nt))), shape=(nt, nt))
        inv_a, inv_t = self._inverse_axial, self._inverse_torsion
        blocks: list[list[sp.csr_matrix | None]] = [[None] * 5 for _ in range(5)]
        blocks[0][0] = sp.csr_matrix((na, na))
        blocks[1][1] = sp.csr_matrix((nt, nt))
        blocks[2][2] = inv_a @ rows_a
        blocks[2][3] = inv_a @ cross_a
        blocks[3][2] = inv_t @ cross_t
        blocks[3][3] = inv_t @ rows_t
        blocks[4][4] = sp.csr_matrix((lay.size - lay.penetration, lay.size - lay.penetration))
        return sp.bmat(blocks, format="csr")

    def friction_torque_n_m(self, states: np.ndarray) -> np.ndarray:
        """The wall's friction torque on the whole string [N m], positive against a forward
        rotation: the part of the surface torque the wall takes; 0 without friction."""
        lay = self.layout
        if self.friction is None:
            return np.zeros(states.shape[1:]) if states.ndim > 1 else np.zeros(())
        torques = self.friction.torques(states[lay.axial_rate], states[lay.twist_rate])
        return np.asarray(-np.sum(torques, axis=0))

    # ---------------------------------------------------------------- outputs
    def outputs(
        self, t_s: np.ndarray, states: np.ndarray, *, plain: bool = False
    ) -> dict[str, np.ndarray]:
        """Reported histories for states of shape (n, m) at times ``t_s`` (m,), in their
        stored units (the SI samples scaled by :data:`~pipeline.model.result.HISTORY_SCALES`,
        as the compiled kernels scale theirs).

        ``plain``: the Tucker–Wang histories as a PI top reports them (the prescribed top's
        torque and the fed top's hook load are then :meth:`_outputs_general`'s)."""
        if not plain and (self.rgd or self.prescribed or self.feed):
            return self._outputs_general(t_s, states)
        p, lay = self.params, self.layout
        vdd = self.axial_acceleration(t_s, states)
        on_bottom = self.on_bottom(states) & p.bit.on_bottom
        wob = np.where(on_bottom, self.wob_n(states, vdd), 0.0)
        lift_m = (
            np.where(on_bottom, 0.0, np.maximum(-states[lay.bit_axial], 0.0))
            if lay.contact
            else np.zeros(np.shape(t_s))
        )
        top_angle, top_speed = states[lay.twist.start], states[lay.twist_rate.start]
        bit_angle, bit_speed = states[lay.twist.stop - 1], states[lay.twist_rate.stop - 1]
        top_force = axial_top_force(t_s, states[lay.axial_rate.start], p.top_drive, p.excitation)
        samples = {  # SI: rad/s, N m, N, m/s, m
            "t_s": np.asarray(t_s, dtype=float),
            "top_rpm": top_speed,
            "bit_rpm": bit_speed,
            "top_angle_rad": top_angle,
            "bit_angle_rad": bit_angle,
            "torque_top_knm": drive_torque(t_s, top_angle, top_speed, p.top_drive, self.gains),
            "tob_knm": np.where(on_bottom, bit_torque(bit_speed, wob, self.rock), 0.0),
            "wob_kn": wob,
            "hook_kn": self.assembly.static_hook_load_n - top_force,
            "rop_m_h": np.where(on_bottom, rate_of_penetration(bit_speed, wob, self.rock), 0.0),
            "penetration_m": states[lay.penetration],
            "bit_lift_mm": lift_m,
            "friction_torque_knm": self.friction_torque_n_m(states),
        }
        return {name: value * HISTORY_SCALES[name] for name, value in samples.items()}

    def _outputs_general(self, t_s: np.ndarray, states: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`outputs` sample by sample: under RGD (the bit's forces from the surface) or
        a prescribed top (its torque the top row's reaction)."""
        p, lay = self.params, self.layout
        t_s = np.asarray(t_s, dtype=float)
        m = t_s.size
        wob, tob, rop, lift = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
        top_force, top_torque = np.zeros(m), np.zeros(m)
        tw = self.outputs_tucker_wang(t_s, states) if not self.rgd else None
        for k in range(m):
            y = states[:, k]
            top_force[k], top_torque[k] = self.top_reactions(float(t_s[k]), y)
            if self.rgd:
                d, wob[k], tob[k] = self.rgd_bit(y)
                rop[k] = y[lay.bit_axial_rate]
                lift[k] = max(-d / p.bit.blades, 0.0)
        samples = {  # SI: rad/s, N m, N, m/s, m
            "t_s": t_s,
            "top_rpm": states[lay.twist_rate.start],
            "bit_rpm": states[lay.twist_rate.stop - 1],
            "top_angle_rad": states[lay.twist.start],
            "bit_angle_rad": states[lay.twist.stop - 1],
            "torque_top_knm": top_torque,
            "tob_knm": tob,
            "wob_kn": wob,
            "hook_kn": self.assembly.static_hook_load_n - top_force,
            "rop_m_h": rop,
            "penetration_m": states[lay.penetration],
            "bit_lift_mm": lift,
            "friction_torque_knm": self.friction_torque_n_m(states),
        }
        series = {name: value * HISTORY_SCALES[name] for name, value in samples.items()}
        if tw is not None:
            for name in ("tob_knm", "wob_kn", "rop_m_h", "bit_lift_mm"):
                series[name] = tw[name]
            if not self.feed:
                series["hook_kn"] = tw["hook_kn"]
        return series

    def outputs_tucker_wang(self, t_s: np.ndarray, states: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`outputs` of the Tucker–Wang law, whatever the top's boundary."""
        return self.outputs(t_s, states, plain=True)

    def energy_j(self, y: np.ndarray) -> float:
        """Kinetic plus strain energy of both blocks around the static configuration [J].

        Under unilateral contact the bit's axial dof joins the axial block, with the
        potential ``−WOB u_b`` of the static WOB that the rock carries only on bottom
        (``u_b = 0`` there): conserved through flights without damping, friction or
        control, and changed only by impacts.
        """
        lay, a = self.layout, self.assembly
        v, vd = y[lay.axial], y[lay.axial_rate]
        phi, phid = y[lay.twist], y[lay.twist_rate]
        if lay.contact:
            u = np.r_[v, y[lay.bit_axial]]
            ud = np.r_[vd, y[lay.bit_axial_rate]]
            full = a.axial_full
            return 0.5 * float(
                ud @ full.mass.matvec(ud)
                + u @ full.stiffness.matvec(u)
                + phid @ a.torsion.mass.matvec(phid)
                + phi @ a.torsion.stiffness.matvec(phi)
            ) - self._wob_static_n * float(y[lay.bit_axial])
        return 0.5 * float(
            vd @ a.axial.mass.matvec(vd)
            + v @ a.axial.stiffness.matvec(v)
            + phid @ a.torsion.mass.matvec(phid)
            + phi @ a.torsion.stiffness.matvec(phi)
        )


@dataclass(frozen=True)
class WallFriction:
    """The wall friction on each node (:mod:`pipeline.model.wall_friction`), vectorized.

    Node ``N`` (the bit) slides only in rotation when the bit is held axially: callers
    pass the axial rates of nodes ``0 … N − 1`` and the missing last one counts as 0.
    """

    normal_n: np.ndarray  #: (N + 1,) each node's share of the normal force [N]
    radius_m: np.ndarray  #: (N + 1,) contact radius [m]
    mu_static: float
    mu_kinetic: float
    speed_m_s: float  #: regularization speed v_s [m/s]
    stribeck_m_s: float  #: Stribeck speed v_st [m/s]
    plateau_rad_s: float  #: angular speed ending the static plateau ω_p (0: none) [rad/s]

    @staticmethod
    def of(params: ModelParams, assembly: StringAssembly) -> WallFriction:
        return WallFriction(
            assembly.wall_normal_n, assembly.node_contact_radius_m, *law_coefficients(params.well)
        )

    def _args(self, axial_rate: np.ndarray, twist_rate: np.ndarray):
        n = twist_rate.shape[0]
        shape = (n,) + (1,) * (twist_rate.ndim - 1)
        ud = np.zeros_like(twist_rate)
        ud[: axial_rate.shape[0]] = axial_rate
        return (
            ud,
            twist_rate,
            self.normal_n[:n].reshape(shape),
            self.radius_m[:n].reshape(shape),
            self.mu_static,
            self.mu_kinetic,
            self.speed_m_s,
            self.stribeck_m_s,
            self.plateau_rad_s,
        )

    def forces(self, axial_rate: np.ndarray, twist_rate: np.ndarray):
        """``(axial forces, torques)`` on the nodes of ``twist_rate`` (its first axis)."""
        return friction_law(*self._args(axial_rate, twist_rate))

    def torques(self, axial_rate: np.ndarray, twist_rate: np.ndarray) -> np.ndarray:
        return np.asarray(friction_law(*self._args(axial_rate, twist_rate))[1])

    def derivatives(self, axial_rate: np.ndarray, twist_rate: np.ndarray):
        """``(∂F/∂u̇, ∂F/∂φ̇, ∂T/∂u̇, ∂T/∂φ̇)`` per node."""
        return friction_law_derivatives(*self._args(axial_rate, twist_rate))
