"""Linear stability of steady drilling under the RGD law, with its delay (model.md §11).

Steady drilling: the bit turns at ``Ω`` and advances at ``V``, so the depth of cut
per revolution is ``d₀ = 2π V / Ω`` and ``WOB = a ζ ε d₀ + a l σ``,
``TOB = ½ a² ε d₀ + ½ μ γ a · a l σ``. While the bit moves down and turns, the
contact forces are at their full values and do not change with small
perturbations; only the cutting forces do. With ``u`` the bit's axial and ``ψ``
its angular perturbation, linearizing ``d = n (u_b(t) − u_b(t − t_n))`` and
``φ_b(t) − φ_b(t − t_n) = 2π / n`` about ``t_n = τ = 2π / (n Ω)`` gives

    δd(t) = z(t) − z(t − τ),    z = n (u_b − R ψ_b),    R = V / Ω

and the FEM string (the same assembled matrices as :mod:`pipeline.model.stability`,
now with the bit's axial dof free) carries ``−a ζ ε δd`` at the bit's axial row
and ``−½ a² ε δd`` at its torsional row. With the bit receptances
``H(s) = e_bᵀ (M s² + D s + K)⁻¹ e_b`` of the axial and torsional blocks the
characteristic equation is

    g(s) = 1 + n (1 − e^{−sτ}) (a ζ ε H_a(s) − R ½ a² ε H_t(s)) = 0.

Its rightmost roots are found in two steps: the eigenvalues of a pseudo-spectral
(Chebyshev collocation) discretization of the delay, in which only the scalar
history of ``z`` on ``[−τ, 0]`` is discretized, give starting points; Newton on
``g`` (tridiagonal solves per step) polishes each to machine precision and
drops the discretization's spurious ones.

Top ends: a prescribed top speed (``top_drive.controller = prescribed``) holds
the top angle, a prescribed feed (``top_drive.axial = feed``) the top's axial
position; otherwise the top drive's gains (``k_p``, ``k_i``) and its axial
velocity feedback ``k_d`` act on the free top node, as in §11.

Two analyses: ``coupled`` (both blocks, the full equation above) and
``torsional`` (the bit's axial motion frozen at ``V``: ``H_a`` left out), the
one behind Aarsnes & van de Wouw's torsional stability map and the one that
decides stick-slip. Roots are named ``axial`` or ``torsional`` by where the
kinetic energy of their eigenvector lies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from pipeline.model.assembly import assemble
from pipeline.model.parameters import RPM_TO_RAD_S, ModelParams

AXIAL_MODE = "axial"
TORSIONAL_MODE = "torsional"
#: Roots nearer the origin than this share of the band are the neutral shift modes.
_NEUTRAL = 1e-9


@dataclass(frozen=True)
class Block:
    """One field's ``M q̈ + D q̇ + K q`` with the bit as the last dof (dense)."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray

    def _bands(self, s: complex) -> np.ndarray:
        """``Z(s) = M s² + D s + K`` in ``solve_banded``'s (1, 1) layout (all are tridiagonal)."""
        z = self.mass * (s * s) + self.damping * s + self.stiffness
        n = z.shape[0]
        bands = np.zeros((3, n), dtype=complex)
        bands[1] = np.diagonal(z)
        bands[0, 1:] = np.diagonal(z, 1)
        bands[2, :-1] = np.diagonal(z, -1)
        return bands

    def response(self, s: complex) -> np.ndarray:
        """``Z(s)⁻¹ e_b``: the block's shape under a unit force at the bit."""
        n = self.mass.shape[0]
        e = np.zeros(n, dtype=complex)
        e[-1] = 1.0
        return np.asarray(scipy.linalg.solve_banded((1, 1), self._bands(s), e))

    def receptance(self, s: complex) -> tuple[complex, complex]:
        """``(H(s), H'(s))`` of the bit dof: ``e_bᵀ Z⁻¹ e_b`` and its derivative in ``s``."""
        x = self.response(s)
        dz = 2.0 * s * self.mass + self.damping
        return complex(x[-1]), complex(-(x @ (dz @ x)))  # Z is symmetric: Z⁻ᵀ e = Z⁻¹ e


@dataclass(frozen=True)
class RgdSteady:
    """Steady drilling under RGD."""

    speed_rad_s: float  #: Ω
    rop_m_s: float  #: V
    depth_of_cut_m: float  #: d₀ per revolution
    wob_n: float
    tob_n_m: float
    drilling: bool  #: False when the WOB does not exceed the contact force (no cutting)


@dataclass(frozen=True)
class RgdSystem:
    """The linear delayed system of steady RGD drilling."""

    axial: Block
    torsion: Block
    blades: int
    cut_force_n_m: float  #: a ζ ε: cutting force per depth of cut per revolution [N/m]
    cut_torque_n: float  #: ½ a² ε: cutting torque per depth of cut per revolution [N m/m]
    ratio_m_rad: float  #: R = V / Ω [m/rad]
    delay_s: float  #: τ = 2π / (n Ω) [s]
    coupled: bool = True  #: False: the bit's axial motion is frozen (torsional analysis)

    def loop(self, s: complex) -> tuple[complex, complex]:
        """``(Q, Q')`` with ``g(s) = 1 + n (1 − e^{−sτ}) Q(s)``."""
        ht, dht = self.torsion.receptance(s)
        q = -self.ratio_m_rad * self.cut_torque_n * ht
        dq = -self.ratio_m_rad * self.cut_torque_n * dht
        if self.coupled:
            ha, dha = self.axial.receptance(s)
            q += self.cut_force_n_m * ha
            dq += self.cut_force_n_m * dha
        return q, dq

    def characteristic(self, s: complex) -> tuple[complex, complex]:
        """``(g(s), g'(s))`` of the characteristic equation."""
        q, dq = self.loop(s)
        e = np.exp(-s * self.delay_s)
        n = self.blades
        return 1.0 + n * (1.0 - e) * q, n * (self.delay_s * e * q + (1.0 - e) * dq)

    def state_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C)`` of ``ẋ = A x + B (C x(t) − C x(t − τ))``, ``x = [q, q̇]``."""
        blocks = [self.torsion] + ([self.axial] if self.coupled else [])
        sizes = [b.mass.shape[0] for b in blocks]
        m = sum(sizes)
        mass = scipy.linalg.block_diag(*[b.mass for b in blocks])
        damping = scipy.linalg.block_diag(*[b.damping for b in blocks])
        stiffness = scipy.linalg.block_diag(*[b.stiffness for b in blocks])
        force = np.zeros(m)  # the bit loads per unit δd
        force[sizes[0] - 1] = -self.cut_torque_n
        pick = np.zeros(m)  # z = n (u_b − R ψ_b)
        pick[sizes[0] - 1] = -self.blades * self.ratio_m_rad
        if self.coupled:
            force[-1] = -self.cut_force_n_m
            pick[-1] = self.blades
        solved = scipy.linalg.solve(mass, np.column_stack([stiffness, damping, force]))
        a = np.zeros((2 * m, 2 * m))
        a[:m, m:] = np.eye(m)
        a[m:, :m] = -solved[:, :m]
        a[m:, m:] = -solved[:, m : 2 * m]
        b = np.concatenate([np.zeros(m), solved[:, -1]])
        c = np.concatenate([pick, np.zeros(m)])
        return a, b, c

    def kinetic_shares(self, s: complex) -> tuple[float, float]:
        """``(axial, torsional)`` shares of the kinetic energy of the root ``s``'s eigenvector."""
        torsion = self.torsion.response(s) * self.cut_torque_n
        t = float(np.real(np.conj(torsion) @ self.torsion.mass @ torsion))
        if not self.coupled:
            return 0.0, 1.0
        axial = self.axial.response(s) * self.cut_force_n_m
        u = float(np.real(np.conj(axial) @ self.axial.mass @ axial))
        total = max(u + t, 1e-300)
        return u / total, t / total


def chebyshev(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev points ``x_k = cos(kπ/m)`` and the differentiation matrix (Trefethen)."""
    k = np.arange(m + 1)
    x = np.cos(np.pi * k / m)
    c = np.where((k == 0) | (k == m), 2.0, 1.0) * (-1.0) ** k
    dx = x[:, None] - x[None, :]
    d = np.outer(c, 1.0 / c) / (dx + np.eye(m + 1))
    d -= np.diag(d.sum(axis=1))
    return x, d


def generator_eigenvalues(system: RgdSystem, points: int) -> np.ndarray:
    """Eigenvalues of the pseudo-spectral discretization with ``points`` history nodes.

    Unknowns: the state ``x`` and ``w_k = z(t + θ_k)`` at the Chebyshev nodes
    ``θ_k = τ (x_k − 1) / 2``, ``k = 1 … points`` (``w_0 = C x``); the history obeys
    the transport ``∂_t w = ∂_θ w``.
    """
    a, b, c = system.state_matrices()
    _, d = chebyshev(points)
    d = d * (2.0 / system.delay_s)
    n = a.shape[0]
    big = np.zeros((n + points, n + points))
    big[:n, :n] = a + np.outer(b, c)
    big[:n, -1] = -b  # w_M = z(t − τ)
    big[n:, :n] = np.outer(d[1:, 0], c)
    big[n:, n:] = d[1:, 1:]
    return np.asarray(scipy.linalg.eigvals(big))


def newton(system: RgdSystem, s0: complex, iterations: int = 40) -> complex | None:
    """A root of ``g`` from ``s0`` (None when Newton does not converge)."""
    s = complex(s0)
    scale = max(abs(s0), 1.0 / system.delay_s)
    for _ in range(iterations):
        try:
            g, dg = system.characteristic(s)
        except np.linalg.LinAlgError:  # on a pole of the receptances (the rigid shift, s = 0)
            return None
        if not np.isfinite(g) or dg == 0 or not np.isfinite(dg):
            return None
        step = g / dg
        if abs(step) > 0.5 * scale:
            step *= 0.5 * scale / abs(step)
        s -= step
        if abs(step) < 1e-11 * scale:
            return s
    try:
        g, _ = system.characteristic(s)
    except np.linalg.LinAlgError:
        return None
    return s if abs(g) < 1e-7 else None  # converged to the round-off of the receptances


def rightmost_roots(system: RgdSystem, band_rad_s: float, count: int = 8) -> np.ndarray:
    """The ``count`` rightmost roots of ``g`` with ``0 ≤ Im s ≤ band_rad_s``, rightmost first.

    Starting points from the pseudo-spectral discretization with enough nodes to
    resolve the band over the delay (about ``band τ / 2 + 24``); each polished by
    Newton, duplicates and the neutral root at ``s = 0`` dropped.
    """
    points = int(min(400, max(24, math.ceil(0.6 * band_rad_s * system.delay_s) + 24)))
    seeds = generator_eigenvalues(system, points)
    seeds = seeds[(seeds.imag >= -1e-9) & (seeds.imag <= 1.2 * band_rad_s)]
    seeds = seeds[np.argsort(-seeds.real)][: max(4 * count, 24)]
    found: list[complex] = []
    for seed in seeds:
        if abs(seed) < _NEUTRAL * max(band_rad_s, 1.0):
            continue
        root = newton(system, complex(seed.real, abs(seed.imag)))
        if root is None or root.imag < -1e-9 or root.imag > band_rad_s:
            continue
        if abs(root) < _NEUTRAL * max(band_rad_s, 1.0):
            continue
        root = complex(root.real, abs(root.imag))
        if all(abs(root - r) > 1e-7 * max(1.0, abs(r)) for r in found):
            found.append(root)
    found.sort(key=lambda r: -r.real)
    return np.array(found[:count], dtype=complex)


def steady(params: ModelParams) -> RgdSteady:
    """Steady RGD drilling at the target speed: ROP from the feed, or the depth of cut from
    the WOB (``top_drive.axial = hook_load``)."""
    bit, rock, td = params.bit, params.rock, params.top_drive
    a = 0.5 * bit.diameter_m
    omega = td.target_rpm * RPM_TO_RAD_S
    contact = a * bit.wear_flat_m * rock.contact_stress_pa
    cut = a * rock.cutting_inclination * rock.intrinsic_energy_pa
    if td.axial == "feed":
        rop = td.feed_rate_m_h / 3600.0
        depth = 2.0 * math.pi * rop / omega
        wob = cut * depth + contact
    else:
        wob = rock.wob_n
        depth = max(wob - contact, 0.0) / cut
        rop = depth * omega / (2.0 * math.pi)
    tob = 0.5 * a * a * rock.intrinsic_energy_pa * depth + 0.5 * bit.friction * bit.geometry * a * (
        min(wob, contact)
    )
    return RgdSteady(omega, rop, depth, wob, tob, depth > 0.0)


def blocks(params: ModelParams) -> tuple[Block, Block]:
    """The axial (bit free) and torsional blocks with their top ends, bit dof last."""
    from pipeline.model.controllers import controller_gains

    assembly = assemble(params)
    td = params.top_drive
    full = assembly.axial_full
    ma, da, ka = (m.to_dense() for m in (full.mass, full.damping, full.stiffness))
    tor = assembly.torsion
    mt, dt, kt = (m.to_dense() for m in (tor.mass, tor.damping, tor.stiffness))
    if td.axial == "feed":
        ma, da, ka = ma[1:, 1:], da[1:, 1:], ka[1:, 1:]
    else:
        da[0, 0] += td.kd
    if td.controller == "prescribed":
        mt, dt, kt = mt[1:, 1:], dt[1:, 1:], kt[1:, 1:]
    else:
        kp, ki = controller_gains(params)
        dt[0, 0] += kp
        kt[0, 0] += ki
    return Block(ma, da, ka), Block(mt, dt, kt)


def rgd_system(
    params: ModelParams, *, coupled: bool = True, ratio_m_rad: float | None = None
) -> RgdSystem:
    """The delayed linear system of ``params`` at its steady state (or at ``R = ratio_m_rad``)."""
    axial, torsion = blocks(params)
    st = steady(params)
    bit, rock = params.bit, params.rock
    a = 0.5 * bit.diameter_m
    ratio = st.rop_m_s / st.speed_rad_s if ratio_m_rad is None else ratio_m_rad
    return RgdSystem(
        axial=axial,
        torsion=torsion,
        blades=bit.blades,
        cut_force_n_m=a * rock.cutting_inclination * rock.intrinsic_energy_pa,
        cut_torque_n=0.5 * a * a * rock.intrinsic_energy_pa,
        ratio_m_rad=ratio,
        delay_s=2.0 * math.pi / (bit.blades * st.speed_rad_s),
        coupled=coupled,
    )


def band(params: ModelParams) -> float:
    """The frequency band searched [rad/s]: 20π torsional travel times⁻¹ (the band of
    Aarsnes & van de Wouw's frequency-domain maps), capped by what the mesh resolves."""
    s = params.string
    travel = s.length_m / math.sqrt(s.shear_modulus_pa / s.density_kg_m3)
    return 20.0 * math.pi / travel


def growth_rate(system: RgdSystem, band_rad_s: float) -> tuple[float, float]:
    """``(growth rate [1/s], frequency [rad/s])`` of the rightmost root (−inf, 0 if none)."""
    roots = rightmost_roots(system, band_rad_s, count=1)
    if roots.size == 0:
        return -math.inf, 0.0
    return float(roots[0].real), float(roots[0].imag)


def critical_ratio(system: RgdSystem, band_rad_s: float, upper: float) -> float | None:
    """The smallest ``R`` in ``[0, upper]`` at which the system turns unstable (0 if it
    already is at ``R = 0``; None if it stays stable)."""

    def rate(r: float) -> float:
        return growth_rate(_with_ratio(system, r), band_rad_s)[0]

    low = 0.0
    if rate(low) >= 0.0:
        return 0.0
    grid = upper * np.geomspace(1e-3, 1.0, 16)
    for r in grid:
        if rate(float(r)) >= 0.0:
            high = float(r)
            for _ in range(30):
                mid = 0.5 * (low + high)
                if rate(mid) >= 0.0:
                    high = mid
                else:
                    low = mid
                if high - low < 1e-6 * high:
                    break
            return high
        low = float(r)
    return None


def _with_ratio(system: RgdSystem, ratio: float) -> RgdSystem:
    from dataclasses import replace

    return replace(system, ratio_m_rad=ratio)


@dataclass(frozen=True)
class RgdStability:
    """The delayed linear analysis of one parameter set (the keys of ``pipeline stability``)."""

    params: ModelParams
    steady: RgdSteady
    roots: np.ndarray  #: rightmost roots of the coupled equation [1/s]
    modes: tuple[str, ...]
    torsional_growth_rate_1_s: float  #: rightmost root with the bit's axial motion frozen
    critical_wob_kn: float | None  #: WOB where the torsional analysis turns unstable
    critical_wob_any_kn: float | None  #: WOB where the coupled analysis does

    @property
    def growth_rate_1_s(self) -> float:
        return float(self.roots[0].real) if self.roots.size else -math.inf

    @property
    def frequency_rad_s(self) -> float:
        return float(abs(self.roots[0].imag)) if self.roots.size else 0.0

    @property
    def mode(self) -> str:
        return self.modes[0] if self.modes else TORSIONAL_MODE

    @property
    def stable(self) -> bool:
        return self.growth_rate_1_s < 0.0

    def as_dict(self) -> dict[str, object]:
        """The JSON document of ``pipeline stability --json`` under ``bit.law = rgd``."""
        return {
            "stable": self.stable,
            "growth_rate_1_s": self.growth_rate_1_s,
            "frequency_rad_s": self.frequency_rad_s,
            "mode": self.mode,
            "critical_wob_kn": self.critical_wob_kn,
            "critical_wob_any_kn": self.critical_wob_any_kn,
            "torsional_growth_rate_1_s": self.torsional_growth_rate_1_s,
            "eigenvalues": [[float(r.real), float(r.imag)] for r in self.roots],
            "modes": list(self.modes),
        }


def analyze_rgd(params: ModelParams, *, critical: bool = True) -> RgdStability:
    """Rightmost roots at the steady state of ``params`` and the critical WOBs at its speed.

    The critical WOBs search ``R = V/Ω`` (so the depth of cut and the WOB) up to ten
    times the steady value or 1 mm/rad; without ``critical`` they are None.
    """
    st = steady(params)
    coupled = rgd_system(params)
    width = band(params)
    roots = rightmost_roots(coupled, width)
    modes = tuple(
        AXIAL_MODE if coupled.kinetic_shares(r)[0] > 0.5 else TORSIONAL_MODE for r in roots
    )
    torsional = _with_ratio(coupled, coupled.ratio_m_rad)
    torsional = RgdSystem(**{**torsional.__dict__, "coupled": False})
    torsional_rate, _ = growth_rate(torsional, width)
    wobs: list[float | None] = [None, None]
    if critical:
        upper = max(10.0 * coupled.ratio_m_rad, 1e-3)
        for i, system in enumerate((torsional, coupled)):
            r = critical_ratio(system, width, upper)
            if r is not None:
                wobs[i] = _wob_of_ratio(params, r) / 1e3
    return RgdStability(params, st, roots, modes, torsional_rate, wobs[0], wobs[1])


def _wob_of_ratio(params: ModelParams, ratio: float) -> float:
    """The steady WOB [N] at ``R = V/Ω = ratio`` (depth of cut ``2π R``)."""
    bit, rock = params.bit, params.rock
    a = 0.5 * bit.diameter_m
    return a * rock.cutting_inclination * rock.intrinsic_energy_pa * 2.0 * math.pi * ratio + (
        a * bit.wear_flat_m * rock.contact_stress_pa
    )


def torsional_growth_rate(params: ModelParams) -> float:
    """Growth rate [1/s] of the torsional analysis (bit's axial motion frozen) of ``params``."""
    system = rgd_system(params, coupled=False)
    return growth_rate(system, band(params))[0]


def growth_map_rgd(
    params: ModelParams, x_name: str, xs: np.ndarray, y_name: str, ys: np.ndarray
) -> np.ndarray:
    """Torsional growth rate [1/s] at every ``(y, x)`` (shape ``(len(ys), len(xs))``)."""
    out = np.empty((ys.size, xs.size))
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            point = params.with_overrides({x_name: float(x), y_name: float(y)})
            out[i, j] = torsional_growth_rate(point)
    return out
