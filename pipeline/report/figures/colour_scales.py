"""Colour scales that a few outlying runs do not stretch, and round contour levels in them.

Shared by the maps, the sweeps, the trade-off scatter and study comparisons: a handful
of runs far from the rest (severity 6.7 where the others lie within 0.8–1.6) would
otherwise turn every other cell into one colour. Only a few: when more than
:data:`MAX_CLIPPED_SHARE` of the runs lie beyond the fences, they are a regime of their
own (the stick-slip runs of a gain map), and the scale spans them.
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.ticker import MaxNLocator

#: Colour scales end at Tukey's far fences: this many interquartile ranges beyond the quartiles.
FENCE_IQR = 3.0


#: Runs beyond the fences are left out of a scale only while they are at most this share
#: of the runs it is fitted to.
MAX_CLIPPED_SHARE = 0.05
#: A scale is fitted to the values asked for (``within``) only when this many are finite.
MIN_FIT_VALUES = 4


def robust_range(values: np.ndarray, within: np.ndarray | None = None) -> tuple[float, float, str]:
    """(low, high, clipped end) of a colour scale that a few outliers do not stretch.

    The scale spans the values inside Tukey's far fences (:data:`FENCE_IQR` times
    the interquartile range beyond the quartiles) while at most
    :data:`MAX_CLIPPED_SHARE` of them lie outside, else every value; runs outside take
    the end colour. ``within``: the values to fit the scale to (a map's valid runs),
    when at least :data:`MIN_FIT_VALUES` are finite; default ``values``. ``clipped`` is matplotlib's
    colour-bar ``extend`` ("neither", "min", "max", "both"): which ends of ``values``
    lie beyond the scale.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    fit = v if within is None else np.asarray(within, dtype=float)
    fit = fit[np.isfinite(fit)]
    if len(fit) < MIN_FIT_VALUES:
        fit = v
    q1, q3 = (float(q) for q in np.quantile(fit, (0.25, 0.75)))
    spread = q3 - q1
    inside = fit[(fit >= q1 - FENCE_IQR * spread) & (fit <= q3 + FENCE_IQR * spread)]
    if spread <= 0 or not len(inside) or len(fit) - len(inside) > MAX_CLIPPED_SHARE * len(fit):
        inside = fit
    lo, hi = float(inside.min()), float(inside.max())
    clip_lo, clip_hi = bool(v.min() < lo), bool(v.max() > hi)
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    clipped = {(False, False): "neither", (True, False): "min", (False, True): "max"}
    return lo, hi, clipped.get((clip_lo, clip_hi), "both")


def contour_levels(norm: Normalize) -> list[float]:
    """Round iso-severity levels strictly inside the colour range."""
    lo, hi = float(norm.vmin or 0.0), float(norm.vmax or 0.0)
    levels = MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    return [float(v) for v in levels if lo < v < hi]
