"""Axis scales of maps and sweeps: linear, logarithmic, or symmetric-log for 0 plus log-spaced.

A gain swept as ``[0, 1e3, 1.8e3, …, 1e5]`` is log-spaced but for the 0 that
switches it off: a log axis cannot show the 0 and a linear one crowds every
other value into the first tick. The symmetric-log scale is linear below the
smallest positive value and logarithmic above it, so 0 sits one decade below.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.scale import SymmetricalLogTransform
from matplotlib.ticker import NullFormatter, NullLocator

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
