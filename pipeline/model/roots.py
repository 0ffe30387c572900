"""The leading eigenvalues of the torsional system at many bit slopes at once: a stability
study's points that share one torsional system, without an eigenproblem per point.

The whole spectrum is solved at a few sampled slopes (:mod:`pipeline.model.spectrum`);
every point's roots are then polished by Newton's method on the bit's receptance
(:mod:`pipeline.model.receptance`), ``O(n)`` per point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.model.receptance import polish
from pipeline.model.spectrum import CONTROLLER_MODE, Spectrum, TorsionalSystem, spectra, spectrum

#: Slopes at which :func:`leading_roots` solves the whole eigenproblem before polishing
#: every point's roots, and the bisections that close in on a change of leading mode.
ROOT_SAMPLES = 129
ROOT_SWITCH_BISECTIONS = 12


@dataclass(frozen=True)
class LeadingRoots:
    """Per bit slope: the leading eigenvalue and its mode, and the controller mode's."""

    leading: np.ndarray  #: (P,) complex [1/s]
    leading_mode: tuple[str, ...]
    controller: np.ndarray  #: (P,) complex [1/s]; its real part is the mode's growth rate


def leading_roots(system: TorsionalSystem, slopes: np.ndarray) -> LeadingRoots:
    """:func:`spectrum`'s leading eigenvalue, its mode, and the controller mode's
    eigenvalue at every bit slope of ``slopes``, without an eigenproblem per slope.

    The whole spectrum is solved at :data:`ROOT_SAMPLES` slopes over their range (and,
    where the leading mode changes between two, bisected until the change is pinned to
    2⁻¹² of the interval). Each point's roots start from the samples' roots interpolated
    in ``c`` and are polished by Newton's method on the bit's receptance,
    ``d(λ) + λ c = 0`` (``d`` the last pivot of ``K + λC + λ²M``, O(n) a point): exact
    to round-off. A point whose Newton step fails, or that lies where the leading mode
    changes, gets its own eigenproblem.
    """
    slopes = np.asarray(slopes, dtype=float)
    low, high = float(np.min(slopes)), float(np.max(slopes))
    samples = np.unique(np.linspace(low, high, ROOT_SAMPLES)) if high > low else np.array([low])
    found = dict(zip(samples.tolist(), spectra(system, samples), strict=True))

    def lead_name(c: float) -> str:
        return found[c].modes[0]

    # Pin each change of leading mode between neighbouring samples.
    for _ in range(ROOT_SWITCH_BISECTIONS):
        ordered = sorted(found)
        mids = [0.5 * (a + b) for a, b in zip(ordered[:-1], ordered[1:], strict=True)
                if lead_name(a) != lead_name(b)]  # fmt: skip
        if not mids:
            break
        found.update(zip(mids, spectra(system, np.array(mids)), strict=True))
    keys = np.array(sorted(found))
    lead = np.array([found[float(c)].eigenvalues[0] for c in keys])
    control = np.array([_controller_root(found[float(c)]) for c in keys])
    names = [lead_name(float(c)) for c in keys]

    right = np.clip(np.searchsorted(keys, slopes), 1, max(keys.size - 1, 1))
    left = right - 1 if keys.size > 1 else np.zeros_like(right)
    right = right if keys.size > 1 else np.zeros_like(right)
    span = np.where(keys[right] > keys[left], keys[right] - keys[left], 1.0)
    weight = np.clip((slopes - keys[left]) / span, 0.0, 1.0)

    def guess(values: np.ndarray) -> np.ndarray:
        return values[left] * (1.0 - weight) + values[right] * weight

    same = np.array([names[i] == names[j] for i, j in zip(left, right, strict=True)])
    lead_roots, lead_ok = polish(system.tridiagonal, guess(lead), slopes)
    control_roots, control_ok = polish(system.tridiagonal, guess(control), slopes)
    mode = [names[i] if w < 0.5 else names[j] for i, j, w in zip(left, right, weight, strict=True)]
    for p in np.flatnonzero(~(same & lead_ok & control_ok)):  # the few left: solve them whole
        exact = spectrum(system, float(slopes[p]))
        lead_roots[p], mode[p] = exact.eigenvalues[0], exact.modes[0]
        control_roots[p] = _controller_root(exact)
    return LeadingRoots(lead_roots, tuple(mode), control_roots)


def _controller_root(found: Spectrum) -> complex:
    """The controller mode's eigenvalue of largest real part (upper half-plane on ties)."""
    picked = [lam for lam, m in zip(found.eigenvalues, found.modes, strict=True)
              if m == CONTROLLER_MODE]  # fmt: skip
    if not picked:
        return complex(-math.inf, 0.0)
    best = max(picked, key=lambda lam: (lam.real, lam.imag))
    return complex(best.real, abs(best.imag))
