"""The analysis window: the part of a run's histories that every metric reduces."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.model.parameters import ModelParams
from pipeline.model.result import TIMESERIES_NAMES, SimulationResult

#: A sample belongs to the window when ``t >= window_start_s - _START_TOL * output_dt_s``,
#: so a start that falls on a sample time keeps that sample despite rounding in ``t_s``.
_START_TOL = 1e-6


@dataclass(frozen=True)
class Window:
    """Read-only views of one run's histories over ``[metrics.window_start_s, end of run]``.

    Every array is 1-D with the same length ``n_samples`` (possibly 0) and is
    sampled uniformly in time; units are those of :data:`TIMESERIES_NAMES`.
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

    @classmethod
    def from_result(cls, result: SimulationResult) -> Window:
        """Cut the histories of ``result`` to its analysis window.

        Raises
        ------
        ValueError
            If a history of :data:`TIMESERIES_NAMES` is missing, not 1-D, or of
            another length than ``t_s`` (a broken result, not a user error).
        """
        series = result.timeseries
        missing = [name for name in TIMESERIES_NAMES if name not in series]
        if missing:
            raise ValueError(f"simulation result lacks the histories {', '.join(missing)}")
        arrays = {name: np.asarray(series[name], dtype=float) for name in TIMESERIES_NAMES}
        n = arrays["t_s"].shape
        bad = [name for name, a in arrays.items() if a.ndim != 1 or a.shape != n]
        if bad:
            raise ValueError(
                f"histories {', '.join(bad)} are not 1-D arrays of the length of t_s ({n})"
            )
        start_s = result.params.metrics.window_start_s
        tol_s = _START_TOL * result.params.simulation.output_dt_s
        # Index of the first sample inside the window; t_s is increasing.
        first = int(np.searchsorted(arrays["t_s"], start_s - tol_s, side="left"))
        views = {}
        for name, a in arrays.items():
            view = a[first:]
            view.flags.writeable = False  # metrics must not alter the result they read
            views[name] = view
        return cls(params=result.params, **views)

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
