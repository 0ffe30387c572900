"""The RGD law in the reference path's right-hand side (docs/model.md §13).

Under ``bit.law = rgd`` the bit's axial dof is free: the rock's force and torque follow
the RGD law (:mod:`pipeline.model.rgd`) from the depth of cut against the rock surface
the blades left, which the integrator records as it goes (:meth:`RgdBit.record`), and
the state's rates are those of the string under them (:func:`rgd_rates`). The string's
own mechanics (its free axial block, the torsional block below a prescribed top) are
:class:`~pipeline.model.dynamics.DrillStringODE`'s, handed in as functions, so this
module needs none of it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pipeline.model.parameters import ModelParams
from pipeline.model.rgd import TWO_PI, RockSurface, rgd_forces, steady_depth_of_cut, steady_wob

#: The reference right-hand side: ``f(t, y)``.
Rates = Callable[[float, np.ndarray], np.ndarray]


class _Layout(Protocol):
    """The parts of :class:`~pipeline.model.dynamics.StateLayout` the rates are written to."""

    @property
    def axial(self) -> slice: ...
    @property
    def twist(self) -> slice: ...
    @property
    def axial_rate(self) -> slice: ...
    @property
    def twist_rate(self) -> slice: ...
    @property
    def penetration(self) -> int: ...
    @property
    def bit_axial(self) -> int: ...
    @property
    def bit_axial_rate(self) -> int: ...
    @property
    def phase(self) -> int: ...


@dataclass(frozen=True)
class SteadyStart:
    """The steady drilling an RGD run starts from."""

    depth_of_cut_m: float  #: depth of cut per revolution d₀ [m]
    wob_n: float  #: its WOB [N], the static configuration's


def steady_start(params: ModelParams) -> SteadyStart:
    """Under feed, steady drilling at the feed rate and target speed (``d₀ = 2πV/Ω``, its
    WOB from the closed form); under hook load, the static WOB's depth of cut."""
    bit, rock, drive = params.bit, params.rock, params.top_drive
    law = (bit.radius_m, rock.cutting_inclination, rock.intrinsic_energy_pa)
    flats = (rock.contact_stress_pa, bit.wear_flat_m)
    if drive.feed:
        depth = TWO_PI * drive.feed_rate_m_s / drive.target_rad_s
        return SteadyStart(depth, steady_wob(depth, *law, *flats))
    return SteadyStart(steady_depth_of_cut(rock.wob_n, *law, *flats), rock.wob_n)


class RgdBit:
    """The bit under RGD on the reference path: the rock surface it cuts and its forces.

    ``angle``, ``rate``, ``axial``, ``axial_rate``: where the bit's angle, angular speed,
    axial position and velocity sit in the state vector.
    """

    def __init__(
        self,
        params: ModelParams,
        depth0_m: float,
        angle: int,
        rate: int,
        axial: int,
        axial_rate: int,
    ) -> None:
        bit, rock = params.bit, params.rock
        self._law = (
            bit.radius_m,
            rock.cutting_inclination,
            rock.intrinsic_energy_pa,
            rock.contact_stress_pa,
            bit.wear_flat_m,
            bit.friction,
            bit.geometry,
            bit.rgd_axial_speed_m_s,
            bit.rgd_angular_speed_rad_s,
        )
        self._blades = bit.blades
        self._depth0_m = depth0_m
        self._angle, self._rate, self._axial, self._axial_rate = angle, rate, axial, axial_rate
        #: the rock surface under the bit, recorded by the integrator (start, record)
        self.surface: RockSurface | None = None

    def start(self, t: float, y: np.ndarray, rhs: Rates) -> None:
        """Begin the rock surface at state ``y``: steady drilling at ``d₀`` before it. The
        first knot's accelerations are ``rhs``'s at ``y`` on that surface."""
        knot = (t, y[self._angle], y[self._rate], 0.0)
        axial = (y[self._axial], y[self._axial_rate], 0.0)
        self.surface = RockSurface(self._blades, (*knot, *axial), self._depth0_m)
        f = rhs(t, y)
        knot = (*knot[:3], f[self._rate])
        axial = (*axial[:2], f[self._axial_rate])
        self.surface = RockSurface(self._blades, (*knot, *axial), self._depth0_m)

    def record(self, t: float, y: np.ndarray, rhs: Rates) -> None:
        """Record an accepted step's end ``y`` in the rock surface (when it passes the
        largest bit angle so far; ``rhs`` gives its accelerations)."""
        surface = self.surface
        if surface is None:
            raise RuntimeError("the RGD rock surface is not started (start)")
        angle = float(y[self._angle])
        if angle <= surface.last_angle:
            return
        f = rhs(t, y)
        surface.record(
            t,
            angle,
            float(y[self._rate]),
            float(f[self._rate]),
            float(y[self._axial]),
            float(y[self._axial_rate]),
            float(f[self._axial_rate]),
        )

    def forces(self, y: np.ndarray) -> tuple[float, float, float]:
        """``(d [m], WOB [N], TOB [N m])`` of the RGD law at state ``y``."""
        surface = self.surface
        if surface is None:
            raise RuntimeError("the RGD rock surface is not started (start)")
        d = surface.depth_of_cut(float(y[self._angle]), float(y[self._axial]))
        wob, tob = rgd_forces(d, float(y[self._axial_rate]), float(y[self._rate]), *self._law)
        return d, wob, tob


def rgd_rates(
    t: float,
    y: np.ndarray,
    lay: _Layout,
    bit: RgdBit,
    free_axial_acceleration: Callable[[float, np.ndarray, float], np.ndarray],
    twist_acceleration: Callable[[float, np.ndarray, float], np.ndarray],
) -> np.ndarray:
    """``ẏ`` under RGD: the string's accelerations under the bit's WOB and TOB (nodes
    ``0 … N`` axially, the last the bit's free dof), the penetration the bit's advance."""
    _, wob, tob = bit.forces(y)
    acc = free_axial_acceleration(t, y, wob)
    dydt = np.empty_like(y)
    dydt[lay.axial] = y[lay.axial_rate]
    dydt[lay.twist] = y[lay.twist_rate]
    dydt[lay.axial_rate] = acc[:-1]
    dydt[lay.twist_rate] = twist_acceleration(t, y, tob)
    dydt[lay.penetration] = y[lay.bit_axial_rate]
    dydt[lay.bit_axial] = y[lay.bit_axial_rate]
    dydt[lay.bit_axial_rate] = acc[-1]
    dydt[lay.phase] = 0.0
    return dydt
