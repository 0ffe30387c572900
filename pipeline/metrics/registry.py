"""The metrics registry and the one call that reduces a simulation result to a row."""

from __future__ import annotations

import math
from collections.abc import Callable

from pipeline.metrics import contact as _c
from pipeline.metrics import definitions as _d
from pipeline.metrics import validity as _v
from pipeline.metrics import wall as _w
from pipeline.metrics.names import BOOL_METRICS, METRIC_NAMES, TEXT_METRICS
from pipeline.metrics.window import Window
from pipeline.model.result import SimulationResult

#: A metric's value: a float (NaN when undefined), a flag, or a label (None when undefined).
MetricValue = float | bool | str | None

#: The modules that define the metric functions, each named as its metric.
_DEFINED_IN = (_d, _v, _c, _w)


def _metric(name: str) -> Callable[[Window], MetricValue]:
    """The one function named ``name`` in :data:`_DEFINED_IN` (an ImportError if none or two)."""
    found = [
        getattr(module, name) for module in _DEFINED_IN if callable(getattr(module, name, None))
    ]
    if len(found) != 1:
        where = ", ".join(m.__name__ for m in _DEFINED_IN)
        raise ImportError(
            f"pipeline.metrics: metric {name!r} is defined {len(found)} times in {where}"
        )
    return found[0]


#: Every metric, by name, in the column order of the results table: the one list of
#: names (:data:`pipeline.metrics.names.METRIC_NAMES`, which the other rooms may read),
#: each the function of that name. All take a :class:`Window` and return a
#: :data:`MetricValue`. A new metric: its function in ``definitions.py`` (or the module of
#: its kind) and its name in ``names.py``.
METRICS: dict[str, Callable[[Window], MetricValue]] = {name: _metric(name) for name in METRIC_NAMES}


def failed_metrics() -> dict[str, MetricValue]:
    """The row of a run without a usable history: NaN for numbers, None for flags and labels."""
    return {
        name: None if name in TEXT_METRICS or name in BOOL_METRICS else math.nan
        for name in METRIC_NAMES
    }


_FLAGS = frozenset(BOOL_METRICS)


def compute_metrics(result: SimulationResult) -> dict[str, MetricValue]:
    """Every metric of ``result`` over its analysis window, keyed and ordered as METRIC_NAMES.

    A failed run, or one without a sample in its window, gives
    :func:`failed_metrics`. Numbers are plain Python floats, flags plain ``bool``.
    """
    if not result.ok:
        return failed_metrics()
    window = Window.from_result(result)
    if window.n_samples == 0:
        return failed_metrics()
    row: dict[str, MetricValue] = {}
    for name, metric in METRICS.items():
        value = metric(window)
        if name in _FLAGS:
            row[name] = None if value is None else bool(value)
        else:
            row[name] = value if value is None or isinstance(value, str) else float(value)
    return row
