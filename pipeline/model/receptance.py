"""The banded torsional system's imaginary-axis crossings, from the bit's receptance.

An eigenvalue ``iω`` of the string with bit slope ``c`` makes ``Z(ω) + iωc e eᵀ`` singular
(``Z = K − ω²M + iωC``, ``e`` the bit's node), that is ``d(ω) + iωc = 0`` for the last
pivot ``d`` of ``Z``'s elimination from the top drive down: ``Re d(ω) = 0`` and
``c = −Im d(ω) / ω``. Everything here is ``O(n)`` per frequency on the three
``(diagonal, off-diagonal)`` pairs of mass, damping and stiffness; the dense and
Arnoldi eigenproblems are :mod:`pipeline.model.spectrum`'s.

Two searches find the crossings, because neither finds all of them alone:

* a **frequency scan** of ``Re d`` (:func:`scan_crossings`), for crossings of modes
  whose damping spreads them over many samples (the controller mode, damped string
  modes);
* a **mode-by-mode Newton solve** (:func:`mode_crossings`) of ``d(ω) + iωc = 0`` in
  ``(ω, c)``, started at each undamped mode of ``(K, M)``: a lightly damped mode's
  ``Re d`` changes sign twice within a band about as wide as its damping, far
  narrower than any scan's spacing (the top string mode of an undamped 7-element
  string crosses within 0.05 rad/s of its 23.72 rad/s).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np

from pipeline.model.tridiagonal import Tridiagonal

#: (mass, damping, stiffness) as ``(diagonal, off-diagonal)`` pairs.
Bands = tuple[tuple[np.ndarray, np.ndarray], ...]

#: Points per mode of the frequency scan for the receptance's real-part roots.
_POINTS_PER_MODE = 6
#: Sign changes of the scan refined to a crossing: those whose rough slope is nearest 0.
_REFINED_BRACKETS = 12
#: Most iterations of the vectorized root refinement.
_ROOT_ITERATIONS = 200
#: Newton steps of a mode's crossing before it counts as not found.
_CROSSING_NEWTON_STEPS = 40
#: Relative width to which bisection pins each undamped ω² before Newton's method.
_STURM_TOLERANCE = 1e-10
#: Newton steps of :func:`polish`.
_POLISH_STEPS = 12
#: Entries of Z's diagonal held at once by :func:`last_pivots` (nodes × frequencies).
_PIVOT_BLOCK_ENTRIES = 2_000_000


def last_pivots(bands: Bands, omega: np.ndarray) -> np.ndarray:
    """``1 / e_bitᵀ Z(ω)⁻¹ e_bit`` with ``Z = K − ω²M + iωC`` (no bit slope), per ``ω``.

    The last pivot of ``Z``'s LDLᵀ elimination from the top drive down: ``n`` steps,
    each vectorized over the frequencies.
    """
    (m_d, m_o), (c_d, c_o), (k_d, k_o) = bands
    size = m_d.size
    w = np.asarray(omega, dtype=float).ravel()
    out = np.empty(w.size, dtype=complex)
    # Z's diagonal and squared off-diagonal for a block of frequencies at once, then the
    # sequential elimination in real arithmetic: numpy's complex division (Smith's
    # algorithm, with its branches) costs several times these few real operations.
    block = max(1, _PIVOT_BLOCK_ENTRIES // size)
    for start in range(0, w.size, block):
        wb = w[start : start + block]
        w2 = wb * wb
        diag_re = k_d[:, None] - w2 * m_d[:, None]
        diag_im = wb * c_d[:, None]
        off_re = k_o[:, None] - w2 * m_o[:, None]
        off_im = wb * c_o[:, None]
        sq_re = off_re * off_re - off_im * off_im
        sq_im = 2.0 * off_re * off_im
        p_re, p_im = diag_re[0].copy(), diag_im[0].copy()
        for i in range(1, size):
            norm = p_re * p_re + p_im * p_im
            q_re = (sq_re[i - 1] * p_re + sq_im[i - 1] * p_im) / norm
            q_im = (sq_im[i - 1] * p_re - sq_re[i - 1] * p_im) / norm
            p_re = diag_re[i] - q_re
            p_im = diag_im[i] - q_im
        out[start : start + block] = p_re + 1j * p_im
    return out.reshape(np.shape(omega))


def receptance(bands: Bands, lam: np.ndarray, slopes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``d(λ) + λ c`` per point, with its derivative in ``λ``: the last pivot of
    ``K + λC + λ²M`` (and its derivative, by the same recurrence) plus the bit's slope."""
    (m_d, m_o), (c_d, c_o), (k_d, k_o) = bands
    lam2 = lam * lam
    pivot = k_d[0] + lam * c_d[0] + lam2 * m_d[0]
    rate = c_d[0] + 2.0 * lam * m_d[0]
    for i in range(1, m_d.size):
        off = k_o[i - 1] + lam * c_o[i - 1] + lam2 * m_o[i - 1]
        off_rate = c_o[i - 1] + 2.0 * lam * m_o[i - 1]
        ratio = off / pivot
        rate = (c_d[i] + 2.0 * lam * m_d[i]) - ratio * (2.0 * off_rate - ratio * rate)
        pivot = (k_d[i] + lam * c_d[i] + lam2 * m_d[i]) - off * ratio
    return np.asarray(pivot + lam * slopes), np.asarray(rate + slopes)


def frequency_bound(bands: Bands) -> float:
    """An upper bound [rad/s] of the undamped frequencies of ``(K, M)`` (Gershgorin rows
    over the mass's diagonally dominant lumped rows), with a margin of half."""
    (m_d, m_o), _, (k_d, k_o) = bands
    rows = np.abs(k_d).copy()
    rows[:-1] += np.abs(k_o)
    rows[1:] += np.abs(k_o)
    lumped = m_d.copy()
    lumped[:-1] -= np.abs(m_o)
    lumped[1:] -= np.abs(m_o)
    return 1.5 * math.sqrt(float(np.max(rows / np.maximum(lumped, 1e-300))))


def _illinois(bands: Bands, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Roots of ``Re d(ω)`` in each bracket ``[low, high]`` at once (Illinois regula falsi)."""
    f_low = last_pivots(bands, low).real
    f_high = last_pivots(bands, high).real
    root = low.copy()
    side = np.zeros(low.size)
    for _ in range(_ROOT_ITERATIONS):
        root = (low * f_high - high * f_low) / (f_high - f_low)
        root = np.where(np.isfinite(root), np.clip(root, low, high), 0.5 * (low + high))
        f_root = last_pivots(bands, root).real
        left = np.sign(f_root) == np.sign(f_low)
        low, f_low = np.where(left, root, low), np.where(left, f_root, f_low)
        high, f_high = np.where(left, high, root), np.where(left, f_high, f_root)
        # Illinois: halve the value at the end that stayed, so both ends converge
        f_high = np.where(left & (side > 0), 0.5 * f_high, f_high)
        f_low = np.where(~left & (side < 0), 0.5 * f_low, f_low)
        side = np.where(left, 1.0, -1.0)
        if np.all(high - low <= 1e-13 * high):
            break
    return np.asarray(root)


def _top_value(value: float, n: int) -> np.ndarray:
    out = np.zeros(n)
    out[0] = value
    return out


def scan_crossings(bands: Bands, modes: np.ndarray, ki: float) -> list[tuple[float, float]]:
    """``(−c, ω)`` of the crossings the frequency scan of ``Re d`` finds, nearest ``c = 0``
    first: :data:`_POINTS_PER_MODE` points per mode spaced as a uniform bar's modes are,
    and finely between the lowest free–free frequencies (those of ``modes``, the lowest
    mass-normalized mode shapes; ``ki`` the integral gain in ``K``'s top entry)."""
    (m_d, m_o), (c_d, c_o), (k_d, k_o) = bands
    n = m_d.size
    theta = np.linspace(0.0, math.pi, _POINTS_PER_MODE * n + 1)[1:]
    omega = frequency_bound(bands) * np.sin(theta / 2.0)
    # The end bodies pull the lowest modes far below a uniform bar's: sample between the
    # lowest free–free frequencies too, finely.
    free_stiffness = Tridiagonal(k_d - _top_value(ki, n), k_o)
    k_modes = modes.T @ free_stiffness.matvec(modes)
    low = np.sqrt(np.maximum(np.diag(k_modes), 0.0))
    knots = np.concatenate([[0.0], np.sort(low), [1.5 * float(np.max(low))]])
    fine = [np.linspace(a, b, 8 * _POINTS_PER_MODE, endpoint=False)
            for a, b in zip(knots[:-1], knots[1:], strict=True)]  # fmt: skip
    omega = np.unique(np.concatenate([*fine, omega]))
    omega = omega[omega > 0.0]
    pivots = last_pivots(bands, omega)
    real = pivots.real
    brackets = np.flatnonzero(np.sign(real[:-1]) * np.sign(real[1:]) < 0)
    # c = −Im d / ω at the bracket's ends: a pole's bracket has |c| huge, a root's near
    # its value. Only the brackets nearest c = 0 are refined.
    ends = -np.stack([pivots[brackets].imag / omega[brackets],
                      pivots[brackets + 1].imag / omega[brackets + 1]])  # fmt: skip
    rough = np.where(np.all(ends < 0.0, axis=0), np.max(ends, axis=0), -np.inf)
    order = np.argsort(-rough)[:_REFINED_BRACKETS]
    picked = brackets[order][np.isfinite(rough[order])]
    roots = _illinois(bands, omega[picked], omega[picked + 1])
    pivots = last_pivots(bands, roots)
    slopes = -pivots.imag / roots
    genuine = (np.abs(pivots.real) <= 1e-6 * np.abs(pivots)) & (slopes < 0.0)  # not poles
    pairs = zip(slopes[genuine], roots[genuine], strict=True)
    return sorted((float(-c), float(w)) for c, w in pairs)


def _mode_crossings_kernel(
    m_d: np.ndarray,
    m_o: np.ndarray,
    c_d: np.ndarray,
    c_o: np.ndarray,
    k_d: np.ndarray,
    k_o: np.ndarray,
    top: float,
    steps: int,
    tolerance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per undamped mode ``k`` of ``(K, M)``: ``(c_k, ω_k, converged)`` of Newton's method
    on ``d(ω) + iωc = 0`` in the real unknowns ``(ω, c)``, from the mode's frequency and
    ``c = −Im d / ω`` there. The frequencies come from Sturm counts: the negative pivots
    of ``K − σM`` number the eigenvalues below ``σ`` (Sylvester's law of inertia), so
    bisection pins each one to ``tolerance`` between 0 and ``top``, an upper bound of
    them all (:func:`frequency_bound`). Written for numba: plain loops, no numpy calls
    but ``empty``."""
    n = m_d.size
    squared = np.empty(n)
    low = 0.0
    for k in range(n):
        lo, hi = low, top
        while hi - lo > tolerance * hi:
            mid = 0.5 * (lo + hi)
            count = 0
            p = k_d[0] - mid * m_d[0]
            count += p < 0.0
            for i in range(1, n):
                off = k_o[i - 1] - mid * m_o[i - 1]
                p = (k_d[i] - mid * m_d[i]) - off * off / (p if p != 0.0 else 1e-300)
                count += p < 0.0
            if count > k:
                hi = mid
            else:
                lo = mid
        squared[k] = 0.5 * (lo + hi)
        low = lo  # the next eigenvalue lies above this one
    slopes = np.empty(n)
    omegas = np.empty(n)
    converged = np.empty(n, dtype=np.bool_)
    for k in range(n):
        w = math.sqrt(max(squared[k], 0.0))
        c = 0.0
        done = False
        for step in range(steps):
            if not w > 0.0:
                break
            lam = 1j * w
            lam2 = lam * lam
            pivot = k_d[0] + lam * c_d[0] + lam2 * m_d[0]
            rate = c_d[0] + 2.0 * lam * m_d[0]
            for i in range(1, n):
                off = k_o[i - 1] + lam * c_o[i - 1] + lam2 * m_o[i - 1]
                off_rate = c_o[i - 1] + 2.0 * lam * m_o[i - 1]
                ratio = off / pivot
                rate = (c_d[i] + 2.0 * lam * m_d[i]) - ratio * (2.0 * off_rate - ratio * rate)
                pivot = (k_d[i] + lam * c_d[i] + lam2 * m_d[i]) - off * ratio
            if step == 0:
                c = -pivot.imag / w
            residual = pivot + lam * c
            # ∂/∂ω = i (d' + c), ∂/∂c = i ω: a lower-triangular 2 × 2 system in (Re, Im).
            d_re = -rate.imag
            if d_re == 0.0:
                break
            dw = -residual.real / d_re
            dc = (-residual.imag - (rate.real + c) * dw) / w
            w += dw
            c += dc
            if abs(dw) <= 1e-12 * abs(w) and abs(dc) <= 1e-9 * abs(c) + 1e-300:
                done = True
                break
        slopes[k] = c
        omegas[k] = w
        converged[k] = done and w > 0.0
    return slopes, omegas, converged


@functools.cache
def _compiled_kernel() -> Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The kernel compiled by numba: ``O(n²)`` in all,
    some 0.1 s at 1 000 elements, where the same loops in numpy take seconds."""
    import numba

    # numba's own cache: beside this file, else in the user's cache folder (the kernels'
    # folder, pipeline.model.fast.cache, when they configured it first).
    return numba.njit(cache=True)(_mode_crossings_kernel)


def mode_crossings(bands: Bands) -> list[tuple[float, float]]:
    """``(−c, ω)`` of the crossings found mode by mode (Newton from each undamped mode),
    nearest ``c = 0`` first; each one checked to be a root of ``d(ω) + iωc``."""
    (m_d, m_o), (c_d, c_o), (k_d, k_o) = bands
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (m_d, m_o, c_d, c_o, k_d, k_o)]
    top = frequency_bound(bands) ** 2
    slopes, omegas, converged = _compiled_kernel()(
        *arrays, top, _CROSSING_NEWTON_STEPS, _STURM_TOLERANCE
    )
    keep = converged & (slopes < 0.0) & np.isfinite(slopes)
    slopes, omegas = slopes[keep], omegas[keep]
    residual, rate = receptance(bands, 1j * omegas, slopes)
    # Near the top of the spectrum ``d`` is a difference of terms up to 1e8 times larger,
    # so a converged root's residual is round-off of those; measured against the change
    # a step in ω makes (|∂/∂ω| = |d' + c|), a root's is tiny and a stalled step's not.
    genuine = np.abs(residual) <= 1e-8 * omegas * np.abs(rate)
    pairs = zip(slopes[genuine], omegas[genuine], strict=True)
    return sorted((float(-c), float(w)) for c, w in pairs)


def crossings(bands: Bands, modes: np.ndarray, ki: float) -> list[tuple[float, float]]:
    """``(−c, ω)`` of every imaginary-axis crossing at a bit slope ``c < 0`` that either
    search finds, nearest ``c = 0`` first."""
    return sorted({*scan_crossings(bands, modes, ki), *mode_crossings(bands)})


def banded_critical_slope(
    bands: Bands,
    modes: np.ndarray,
    found: list[tuple[float, float]],
    ki: float,
    mode: str | None,
    controller: str,
) -> float:
    """The critical slope of ``mode`` (None: any mode; ``controller``: the controller
    mode's name) from the crossings ``found`` (:func:`crossings`), with ``modes`` the
    lowest free–free mode shapes (rigid rotation first) and ``ki`` the integral gain.

    Without integral action the rigid rotation's real eigenvalue also crosses, at
    ``c = −1ᵀC1``. A crossing's eigenvector ``Z(ω)⁻¹e`` names its mode: the controller
    mode when the rigid rotation holds the largest share of it.
    """
    import scipy.linalg

    (m_d, m_o), (c_d, c_o), (k_d, k_o) = bands
    n = m_d.size
    candidates = list(found)
    if ki == 0.0 and mode in (None, controller):
        drag = float(np.sum(c_d) + 2.0 * np.sum(c_o))  # 1ᵀC1
        candidates = sorted([*candidates, (drag, 0.0)])
    if mode is None:
        return -candidates[0][0] if candidates else math.nan
    mass = Tridiagonal(m_d, m_o)
    rigid = np.ones(n) / math.sqrt(float(np.sum(m_d) + 2.0 * np.sum(m_o)))
    for neg_slope, w in candidates:  # nearest c = 0 first: the first the mode owns
        if w == 0.0:
            return -neg_slope  # the rigid rotation itself
        off = k_o - w**2 * m_o + 1j * w * c_o
        rhs = np.zeros(n, dtype=complex)
        rhs[-1] = 1.0
        banded = np.zeros((3, n), dtype=complex)
        banded[0, 1:], banded[1], banded[2, :-1] = off, k_d - w**2 * m_d + 1j * w * c_d, off
        shape = scipy.linalg.solve_banded((1, 1), banded, rhs)  # Z(ω)⁻¹ e: the eigenvector
        weighted = mass.matvec(shape)
        total = float(np.real(np.vdot(shape, weighted)))
        shares = np.abs(modes.T @ weighted) ** 2 / max(total, 1e-300)
        rest = 1.0 - float(np.sum(shares))  # the modes above the lowest few, together
        rigid_share = abs(rigid @ weighted) ** 2 / max(total, 1e-300)
        if rigid_share >= max(float(np.max(shares[1:])), rest):
            return -neg_slope
    return math.nan


def polish(bands: Bands, start: np.ndarray, slopes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Newton's method on :func:`receptance` from ``start``: the roots, and where it
    converged (its last step within 1e-10 of the root's size, the next one then at
    round-off; within a tenth of it from the start)."""
    lam = np.asarray(start, dtype=complex).copy()
    finite = np.isfinite(lam)
    lam[~finite] = 0.0
    done = np.zeros(lam.size, dtype=bool)
    for _ in range(_POLISH_STEPS):
        f, slope = receptance(bands, lam, slopes)
        step = np.where(slope != 0.0, f / np.where(slope != 0.0, slope, 1.0), 0.0)
        lam = np.where(done, lam, lam - step)
        done |= np.abs(step) <= 1e-10 * np.maximum(1.0, np.abs(lam))  # round-off: 1e-12
        if np.all(done):
            break
    near = np.abs(lam - start) <= 0.1 * np.maximum(1.0, np.abs(start))
    return lam, done & near & finite
