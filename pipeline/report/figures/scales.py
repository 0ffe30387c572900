"""Scales of maps and sweeps: where values sit on an axis, and which colour they take.

**Axis scales**: linear, logarithmic, or symmetric-log for 0 plus log-spaced. A gain
swept as ``[0, 1e3, 1.8e3, …, 1e5]`` is log-spaced but for the 0 that switches it off:
a log axis cannot show the 0 and a linear one crowds every other value into the first
tick. The symmetric-log scale is linear below the smallest positive value and
logarithmic above it, so 0 sits one decade below.

**Colour scales** that a few outlying runs do not stretch, and round contour levels in
them, shared by the maps, the sweeps, the trade-off scatter and study comparisons: a
handful of runs far from the rest (severity 6.7 where the others lie within 0.8–1.6)
would otherwise turn every other cell into one colour. Only a few: when more than
:data:`MAX_CLIPPED_SHARE` of the runs lie beyond the fences, they are a regime of their
own (the stick-slip runs of a gain map), and the scale spans them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.scale import SymmetricalLogTransform
from matplotlib.ticker import MaxNLocator, NullFormatter, NullLocator

#: Linear part of a symmetric-log axis, in decades (matplotlib's ``linscale``).
SYMLOG_LINSCALE = 1.0


def is_log_spaced(values: Sequence[float]) -> bool:
    """True for positive values evenly spaced in log but not linearly (≥ 3 distinct values).

    Values spread over more than two decades count as logarithmic as well.
    """
    v = np.unique(np.asarray(values, dtype=float))
    v = v[np.isfinite(v)]
    if len(v) < 3 or v[0] <= 0:
        return False
    diffs = np.diff(v)
    if np.allclose(diffs, diffs.mean(), rtol=1e-3):
        return False
    log_diffs = np.diff(np.log(v))
    return bool(np.allclose(log_diffs, log_diffs.mean(), rtol=1e-2) or v[-1] / v[0] > 100)


@dataclass(frozen=True)
class AxisScale:
    """How one axis is scaled: ``kind`` is "linear", "log" or "symlog" (then ``linthresh``)."""

    kind: str
    linthresh: float = 1.0

    @classmethod
    def of(cls, values: Sequence[Any]) -> AxisScale:
        """The scale that spaces ``values`` evenly enough to read every one of them."""
        try:
            v = np.unique(np.asarray(values, dtype=float))
        except (TypeError, ValueError):
            return cls("linear")
        v = v[np.isfinite(v)]
        if is_log_spaced(v.tolist()):
            return cls("log")
        positive = v[v > 0]
        if len(v) and v[0] == 0 and len(positive) >= 2 and is_log_spaced(positive.tolist()):
            return cls("symlog", float(positive[0]))
        if len(v) and v[0] == 0 and len(positive) >= 2 and positive[-1] / positive[0] > 30:
            return cls("symlog", float(positive[0]))
        return cls("linear")

    @property
    def nonlinear(self) -> bool:
        return self.kind != "linear"

    def _symlog(self) -> SymmetricalLogTransform:
        return SymmetricalLogTransform(10.0, self.linthresh, SYMLOG_LINSCALE)

    def forward(self, values: Any) -> np.ndarray:
        """Values mapped to a space where the axis is linear."""
        v = np.asarray(values, dtype=float)
        if self.kind == "log":
            return np.log10(v)
        if self.kind == "symlog":
            return np.asarray(self._symlog().transform(v.reshape(-1, 1))).reshape(v.shape)
        return v

    def inverse(self, values: Any) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        if self.kind == "log":
            return np.power(10.0, v)
        if self.kind == "symlog":
            back = self._symlog().inverted().transform(v.reshape(-1, 1))
            return np.asarray(back).reshape(v.shape)
        return v

    def edges(self, centres: Any) -> np.ndarray:
        """Cell edges halfway (in the axis' own scale) between neighbouring ``centres``."""
        c = self.forward(np.asarray(centres, dtype=float))
        if len(c) == 1:
            e = np.array([c[0] - 0.5, c[0] + 0.5])
        else:
            mid = 0.5 * (c[:-1] + c[1:])
            e = np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])
        return self.inverse(e)

    def apply(self, ax: Axes, which: str) -> None:
        """Set the scale of ``ax``'s x or y axis (``which``), no minor tick labels."""
        axis = ax.xaxis if which == "x" else ax.yaxis
        set_scale = ax.set_xscale if which == "x" else ax.set_yscale
        if self.kind == "log":
            set_scale("log")
        elif self.kind == "symlog":
            set_scale("symlog", linthresh=self.linthresh, linscale=SYMLOG_LINSCALE)
        if self.nonlinear:
            axis.set_minor_formatter(NullFormatter())
            axis.set_minor_locator(NullLocator())

    def describe(self) -> str:
        if self.kind == "log":
            return "logarithmic"
        if self.kind == "symlog":
            return f"linear up to {self.linthresh:g}, logarithmic above (symmetric-log)"
        return "linear"


def tick_values(values: Sequence[Any], max_ticks: int) -> list[int]:
    """Indices of every k-th of ``values``, so at most ``max_ticks`` labels, first and last kept."""
    n = len(values)
    if n <= max_ticks:
        return list(range(n))
    step = -(-n // max_ticks)
    picked = list(range(0, n, step))
    if picked[-1] != n - 1 and n - 1 - picked[-1] >= step / 2:
        picked.append(n - 1)
    return picked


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


#: A colour scale spans at least this share of the magnitude of its values' mean: a map
#: whose runs differ by 1 % must not read as hot and cold spots.
MIN_SPAN_SHARE = 0.1


def widened(lo: float, hi: float, values: np.ndarray) -> tuple[float, float, bool]:
    """(low, high, widened) of a scale spanning at least :data:`MIN_SPAN_SHARE` of the
    magnitude of the mean of ``values``, widened about its middle (not below 0 when every
    value is at or above 0); ``widened`` says whether it had to be."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    need = MIN_SPAN_SHARE * abs(float(v.mean())) if len(v) else 0.0
    if hi - lo >= need or need <= 0:
        return lo, hi, False
    middle = 0.5 * (lo + hi)
    new_lo, new_hi = middle - 0.5 * need, middle + 0.5 * need
    if new_lo < 0.0 <= float(v.min()):
        new_lo, new_hi = 0.0, need
    return new_lo, new_hi, True


def contour_levels(norm: Normalize) -> list[float]:
    """Round iso-severity levels strictly inside the colour range."""
    lo, hi = float(norm.vmin or 0.0), float(norm.vmax or 0.0)
    levels = MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    return [float(v) for v in levels if lo < v < hi]


def valid_limits(values: np.ndarray, valid: np.ndarray) -> tuple[float, float] | None:
    """Axis limits (5 % margin) fitted to the ``valid`` values: within their fences, at
    least :data:`MIN_SPAN_SHARE` of their mean wide; None when matplotlib's own limits
    (every value) do as well (nothing lies beyond and no widening was needed)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    ok = np.asarray(valid, dtype=float)
    ok = ok[np.isfinite(ok)]
    if len(v) < MIN_FIT_VALUES:
        return None
    lo, hi, clipped = robust_range(v, within=ok if len(ok) >= MIN_FIT_VALUES else None)
    lo, hi, wide = widened(lo, hi, ok if len(ok) >= MIN_FIT_VALUES else v)
    if clipped == "neither" and not wide:
        return None
    pad = 0.05 * (hi - lo)
    return lo - pad, hi + pad


def mark_beyond(
    ax: Axes, which: str, x: Any, y: Any, limits: tuple[float, float], **style: Any
) -> int:
    """Markers at the edge of ``ax`` for the points (x, y) beyond ``limits`` along ``which``
    ("x" or "y"): a triangle pointing out, drawn outside the clip. Returns how many."""
    from matplotlib.transforms import blended_transform_factory

    px, py = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    along = py if which == "y" else px
    # A point beyond both limits sits in the corner: the other coordinate is held inside.
    if which == "y":
        lo, hi = sorted(ax.get_xlim())
        px = np.clip(px, lo, hi)
    else:
        lo, hi = sorted(ax.get_ylim())
        py = np.clip(py, lo, hi)
    count = 0
    for edge, out, marker in ((1.0, along > limits[1], "^>"), (0.0, along < limits[0], "v<")):
        if not out.any():
            continue
        count += int(out.sum())
        if which == "y":
            edge_tf = blended_transform_factory(ax.transData, ax.transAxes)
            (line,) = ax.plot(px[out], np.full(out.sum(), edge), linestyle="none",
                              marker=marker[0], transform=edge_tf, clip_on=False, zorder=6,
                              **style)  # fmt: skip
        else:
            edge_tf = blended_transform_factory(ax.transAxes, ax.transData)
            (line,) = ax.plot(np.full(out.sum(), edge), py[out], linestyle="none",
                              marker=marker[1], transform=edge_tf, clip_on=False, zorder=6,
                              **style)  # fmt: skip
        line.set_in_layout(False)  # on the spine: the layout need not make room for it
    return count
