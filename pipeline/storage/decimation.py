"""Which history samples a study stores: decimation, without Parquet or pandas.

Decimation keeps every k-th stored sample, ``k = round(timeseries_dt_s / output_dt_s)``
(at least 1). The study's workers decimate each run's histories before sending them
back, so this module imports numpy only: a worker that loaded the whole storage room
would pay for pandas and pyarrow at every start.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pipeline.model.result import TIMESERIES_NAMES  # a name the model owns

#: Histories of a result that studies do not store: the angles grow without bound and
#: say nothing a map or a history plot shows that the speeds do not.
UNSTORED_NAMES = ("top_angle_rad", "bit_angle_rad")
#: Columns of the stored histories (besides ``run_id``), in the model's order.
TIMESERIES_COLUMNS = tuple(name for name in TIMESERIES_NAMES if name not in UNSTORED_NAMES)


def decimation_step(output_dt_s: float, timeseries_dt_s: float) -> int:
    """How many output samples one stored sample stands for (>= 1)."""
    return max(1, round(timeseries_dt_s / output_dt_s))


def decimate(
    timeseries: Mapping[str, np.ndarray], output_dt_s: float, timeseries_dt_s: float
) -> dict[str, np.ndarray]:
    """Keep every k-th sample of the :data:`TIMESERIES_COLUMNS` histories (see module doc).

    Parameters
    ----------
    timeseries
        Histories sampled every ``output_dt_s`` [s], all of one length; extra keys are dropped.
    output_dt_s, timeseries_dt_s
        The simulation's output step and the wanted stored step [s].

    Returns
    -------
    dict
        ``column -> float64 array`` for each of :data:`TIMESERIES_COLUMNS` present.
    """
    step = decimation_step(output_dt_s, timeseries_dt_s)
    return {
        name: np.ascontiguousarray(np.asarray(timeseries[name], dtype=np.float64)[::step])
        for name in TIMESERIES_COLUMNS
        if name in timeseries
    }
