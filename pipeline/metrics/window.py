"""The analysis window: the part of a run's histories that every metric reduces."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, wraps
from typing import Any, TypeVar

import numpy as np

from pipeline.metrics.cycles import tapered_weights
from pipeline.metrics.integrals import IntervalIntegrals, half_steps, readonly_floats, reductions
from pipeline.metrics.oscillation import visible_period_s
from pipeline.metrics.transient import transient_end_s
from pipeline.model.parameters import ModelParams
from pipeline.model.result import TIMESERIES_NAMES, SimulationResult, no_contact_events

#: A sample belongs to the window when ``t >= window_start_s - _START_TOL * output_dt_s``,
#: so a start that falls on a sample time keeps that sample despite rounding in ``t_s``.
_START_TOL = 1e-6


@dataclass(frozen=True)
class Window:
    """Read-only views of one run's histories over the analysis window, to the end of the run.

    The window starts at :func:`analysis_start_s` (the later of
    ``metrics.window_start_s`` and ``metrics.window_start_fraction`` of the run,
    or where the transient ends with ``metrics.window = "auto"``). Every array
    is 1-D with the same length ``n_samples`` (possibly 0) and is sampled
    uniformly in time; units are those of :data:`TIMESERIES_NAMES`.
    """

    params: ModelParams
    t_s: np.ndarray
    top_rpm: np.ndarray
    bit_rpm: np.ndarray
    top_angle_rad: np.ndarray
    bit_angle_rad: np.ndarray
    torque_top_knm: np.ndarray
    tob_knm: np.ndarray
    wob_kn: np.ndarray
    hook_kn: np.ndarray
    rop_m_h: np.ndarray
    penetration_m: np.ndarray
    bit_lift_mm: np.ndarray
    friction_torque_knm: np.ndarray
    #: all the run's contact events, the window's and those before it, which give the
    #: phase at its start (``result.CONTACT_EVENT_COLUMNS``)
    contact_events: np.ndarray = field(default_factory=no_contact_events)
    #: values of :func:`per_window` functions already computed on this window
    _memo: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def from_result(cls, result: SimulationResult) -> Window:
        """Cut the histories of ``result`` to its analysis window.

        Raises
        ------
        ValueError
            If a history of :data:`TIMESERIES_NAMES` is missing, not 1-D, or of
            another length than ``t_s`` (a broken result, not a user error).
        """
        series = dict(result.timeseries)
        if "bit_lift_mm" not in series and "t_s" in series:  # histories from before lift-off
            series["bit_lift_mm"] = np.zeros_like(np.asarray(series["t_s"], dtype=float))
        if "friction_torque_knm" not in series and "t_s" in series:  # from before the wall
            series["friction_torque_knm"] = np.zeros_like(np.asarray(series["t_s"], dtype=float))
        missing = [name for name in TIMESERIES_NAMES if name not in series]
        if missing:
            raise ValueError(f"simulation result lacks the histories {', '.join(missing)}")
        # contiguous, as the compiled reductions read them
        arrays = {
            name: np.ascontiguousarray(series[name], dtype=float) for name in TIMESERIES_NAMES
        }
        n = arrays["t_s"].shape
        bad = [name for name, a in arrays.items() if a.ndim != 1 or a.shape != n]
        if bad:
            raise ValueError(
                f"histories {', '.join(bad)} are not 1-D arrays of the length of t_s ({n})"
            )
        start_s = analysis_start_s(result.params, arrays["t_s"], arrays["bit_rpm"])
        tol_s = _START_TOL * result.params.simulation.output_dt_s
        # Index of the first sample inside the window; t_s is increasing.
        first = int(np.searchsorted(arrays["t_s"], start_s - tol_s, side="left"))
        views = {}
        for name, a in arrays.items():
            view = a[first:]
            view.setflags(write=False)  # metrics must not alter the result they read
            views[name] = view
        events = np.asarray(result.contact_events, dtype=float)
        return cls(params=result.params, contact_events=events, **views)

    @property
    def n_samples(self) -> int:
        """Number of samples in the window."""
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample [s] (0 for fewer than two samples)."""
        if self.t_s.size < 2:
            return 0.0
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def dt_s(self) -> float:
        """Mean sample spacing [s] (NaN for fewer than two samples)."""
        if self.t_s.size < 2:
            return float("nan")
        return self.duration_s / (self.t_s.size - 1)

    @cached_property
    def period_s(self) -> float:
        """Period of the dominant visible bit-speed oscillation [s], NaN if there is none.

        Unlike the ``oscillation_period_s`` metric it is not blanked for smooth
        runs: whole-cycle means use it whenever the speed oscillates at all.
        """
        lowest, highest, mean = self.summary("bit_rpm")
        return visible_period_s(self.bit_rpm, self.dt_s, extremes=(lowest, highest), mean=mean)

    def summary(self, name: str) -> tuple[float, float, float]:
        """Smallest, largest and mean value of the history ``name`` over the window: the
        values of ``np.min``, ``np.max`` and ``np.mean`` (NaN if the window is empty; the
        extremes NaN if a sample is), from one compiled pass, remembered for the window."""
        key = ("summary", name)
        found = self._memo.get(key)
        if found is None:
            x = readonly_floats(getattr(self, name))  # (a Window built by hand, too)
            lowest, highest, total = reductions().range_and_sum(x)
            found = self._memo[key] = (lowest, highest, total / x.size if x.size else math.nan)
        return found

    def moments(self, name: str) -> tuple[float, float]:
        """Mean and variance of the history ``name`` over the window: ``np.mean`` and
        ``np.var``, bit for bit (NaN if the window is empty)."""
        key = ("moments", name)
        found = self._memo.get(key)
        if found is None:
            mean = self.summary(name)[2]
            x = readonly_floats(getattr(self, name))
            variance = reductions().squared_deviations(x, mean) / x.size if x.size else math.nan
            found = self._memo[key] = (mean, variance)
        return found

    @cached_property
    def half_steps_s(self) -> np.ndarray:
        """Half of each sample interval [s] (:func:`~pipeline.metrics.integrals.half_steps`):
        the trapezoidal weights every integral over the window shares."""
        half = half_steps(self.t_s)
        half.flags.writeable = False
        return half

    @cached_property
    def tapered_weights(self) -> np.ndarray:
        """The tapered long-run mean's weights over the window's samples
        (:func:`~pipeline.metrics.cycles.tapered_weights`), shared by its long-run means."""
        weights = tapered_weights(readonly_floats(self.t_s))
        weights.flags.writeable = False
        return weights

    @cached_property
    def bit_rpm_integrals(self) -> IntervalIntegrals:
        """Running integrals of the bit speed and its square, shared by whole-cycle means
        and the settled test."""
        return IntervalIntegrals(self.t_s, self.bit_rpm, self.half_steps_s)


_R = TypeVar("_R")


def per_window(function: Callable[[Window], _R]) -> Callable[[Window], _R]:
    """Compute ``function(window)`` once per window and return that value afterwards.

    Metrics call one another (the severity needs the long-run mean, the regime the
    severity, the stick fraction and the stall test, ...): each shared value is
    computed once per row, not once per metric that needs it. The window is
    read-only, so a remembered value cannot go stale.
    """

    @wraps(function)
    def remembered(w: Window) -> _R:
        memo = w._memo
        if function not in memo:
            memo[function] = function(w)
        value: _R = memo[function]
        return value

    return remembered


def analysis_start_s(params: ModelParams, t_s: np.ndarray, bit_rpm: np.ndarray) -> float:
    """Where the analysis window of a run with these histories starts [s].

    ``metrics.window = "fixed"``: the later of ``metrics.window_start_s`` and
    ``metrics.window_start_fraction × simulation.duration_s``. ``"auto"``: the
    end of the start-up transient found by
    :func:`pipeline.metrics.transient.transient_end_s`, searched from
    ``metrics.window_start_s`` on.
    """
    m = params.metrics
    if m.window == "auto":
        tol_s = _START_TOL * params.simulation.output_dt_s
        first = int(np.searchsorted(t_s, m.window_start_s - tol_s, side="left"))
        if first >= t_s.size:
            return m.window_start_s
        return transient_end_s(
            t_s[first:], bit_rpm[first:], params.top_drive.target_rpm, m.settle_tolerance
        )
    return max(m.window_start_s, m.window_start_fraction * params.simulation.duration_s)
