"""Trapezoidal time means and spreads of a sampled signal over intervals of its window.

The integral of ``x`` from ``start`` to ``end`` is ``F(end) − F(start)``, with ``F``
the trapezoidal running integral of ``x`` over the samples, taken as linear between
samples (as ``np.interp`` of ``F`` has it), so an interval may start and end between
samples. Two ways compute it, with the same values to round-off:

- :class:`IntervalIntegrals` sums each interval's trapezoids directly (two dot
  products of the samples with the half steps): the cheaper for the few intervals
  of one window's metrics (a whole-cycle mean, the settled test's halves);
- :class:`RunningIntegrals` computes ``F`` once (a cumulative sum, a sequential pass
  that costs about ten times a dot product) and interpolates it at each end: the
  cheaper for many intervals of one signal (the transient search's blocks).
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import numpy as np

_DRIVER: list[ModuleType] = []


def reductions() -> Any:
    """The compiled reductions (:mod:`pipeline.model.fast.reductions`), from the kernels'
    module or numba's dispatchers as the driver loads them.

    The driver is imported at the first call, not with the metrics: a study file's
    validation and the report import the metrics' names, and the model's compiled
    path (scipy, its cache folder) would cost them most of a second.
    """
    if not _DRIVER:
        from pipeline.model.fast import driver

        _DRIVER.append(driver)
    return _DRIVER[0].compiled_functions()


def readonly_floats(a: np.ndarray) -> np.ndarray:
    """``a`` as the compiled reductions read it: a contiguous, read-only float64 array (a
    view, not a copy, when ``a`` is contiguous float64 already)."""
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous:
        if not a.flags.writeable:
            return a
        view = a.view()
    else:
        view = np.ascontiguousarray(a, dtype=np.float64)
    view.flags.writeable = False
    return view


def half_steps(t_s: np.ndarray) -> np.ndarray:
    """Half of each sample interval, ``0.5 * np.diff(t_s)`` [s]: the trapezoidal weights."""
    half = t_s[1:] - t_s[:-1]  # np.diff(t_s)
    half *= 0.5
    return half


def _cumulative(t_s: np.ndarray, x: np.ndarray, half_s: np.ndarray | None = None) -> np.ndarray:
    """Trapezoidal running integral of ``x`` over ``t_s``, starting at 0.

    ``half_s``: :func:`half_steps` of ``t_s`` if the caller has them (a window shares
    them). Halving is exact, so each step is the value of ``0.5 * (x[i + 1] + x[i]) * dt``.
    """
    if x.size < 2:
        return np.zeros(1)
    area = x[1:] + x[:-1]
    area *= half_steps(t_s) if half_s is None else half_s
    out = np.empty(x.size)
    out[0] = 0.0
    np.cumsum(area, out=out[1:])
    return out


class IntervalIntegrals:
    """Time means and spreads of ``x`` over intervals of ``t_s``, each summed directly.

    ``half_s``: :func:`half_steps` of ``t_s`` if known (a window shares them); ``x²``
    is formed when a spread is first asked for.
    """

    def __init__(self, t_s: np.ndarray, x: np.ndarray, half_s: np.ndarray | None = None) -> None:
        self.t_s = readonly_floats(t_s)
        self._x = readonly_floats(x)
        self._half_s = None if half_s is None else readonly_floats(half_s)
        self._square: np.ndarray | None = None

    @property
    def _half(self) -> np.ndarray:
        if self._half_s is None:
            self._half_s = readonly_floats(half_steps(self.t_s))
        return self._half_s

    def _integral(self, x: np.ndarray, start_s: float, end_s: float) -> float:
        """``F(end_s) − F(start_s)`` for the signal ``x`` (``x`` or ``x²``) on ``t_s``:
        the whole trapezoids between, then the parts of those at the ends, placed as
        ``np.interp`` places them (compiled:
        :func:`pipeline.model.fast.reductions.interval_integral`)."""
        return float(reductions().interval_integral(self.t_s, self._half, x, start_s, end_s))

    def mean(self, start_s: float, end_s: float) -> float:
        """Time mean over ``[start_s, end_s]``; NaN if empty."""
        length = end_s - start_s
        if self.t_s.size < 2 or not length > 0:
            return math.nan
        return self._integral(self._x, start_s, end_s) / length

    def moments(self, start_s: float, end_s: float) -> tuple[float, float]:
        """Time mean and standard deviation over ``[start_s, end_s]``; NaN if empty."""
        length = end_s - start_s
        if self.t_s.size < 2 or not length > 0:
            return math.nan, math.nan
        if self._square is None:
            self._square = readonly_floats(self._x * self._x)
        mean = self._integral(self._x, start_s, end_s) / length
        variance = self._integral(self._square, start_s, end_s) / length - mean * mean
        return mean, math.sqrt(max(variance, 0.0))


class RunningIntegrals(IntervalIntegrals):
    """:class:`IntervalIntegrals` from running integrals of ``x`` and ``x²``, computed once.

    Means and spreads over many intervals of one signal (the transient search's
    blocks) then cost two interpolations each, not passes over the signal. Each
    running integral is computed when first needed (a mean needs none of ``x²``).
    """

    def __init__(self, t_s: np.ndarray, x: np.ndarray, half_s: np.ndarray | None = None) -> None:
        super().__init__(t_s, x, half_s)
        self._first: np.ndarray | None = None
        self._second: np.ndarray | None = None

    @property
    def first(self) -> np.ndarray:
        """Running integral of ``x``, from 0 at the first sample."""
        if self._first is None:
            self._first = _cumulative(self.t_s, self._x, self._half)
        return self._first

    @property
    def second(self) -> np.ndarray:
        """Running integral of ``x²``, from 0 at the first sample."""
        if self._second is None:
            self._second = _cumulative(self.t_s, self._x * self._x, self._half)
        return self._second

    def mean(self, start_s: float, end_s: float) -> float:
        """Time mean over ``[start_s, end_s]``; NaN if empty."""
        length = end_s - start_s
        if self.t_s.size < 2 or not length > 0:
            return math.nan
        first = np.interp([start_s, end_s], self.t_s, self.first)
        return float(first[1] - first[0]) / length

    def moments(self, start_s: float, end_s: float) -> tuple[float, float]:
        """Time mean and standard deviation over ``[start_s, end_s]``; NaN if empty."""
        length = end_s - start_s
        if self.t_s.size < 2 or not length > 0:
            return math.nan, math.nan
        first = np.interp([start_s, end_s], self.t_s, self.first)
        second = np.interp([start_s, end_s], self.t_s, self.second)
        mean = float(first[1] - first[0]) / length
        variance = float(second[1] - second[0]) / length - mean * mean
        return mean, math.sqrt(max(variance, 0.0))


def interval_moments(
    t_s: np.ndarray, x: np.ndarray, start_s: float, end_s: float
) -> tuple[float, float]:
    """Time mean and standard deviation of ``x`` over ``[start_s, end_s]`` (trapezoidal).

    The ends may fall between samples; the running integral is interpolated there.
    """
    return IntervalIntegrals(t_s, x).moments(start_s, end_s)
