"""One run's outcome as the runner stores it, and how a run becomes one (never raising)."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from pipeline.metrics import METRIC_NAMES, failed_metrics
from pipeline.model.parameters import ModelParams
from pipeline.storage import decimate
from pipeline.study.run import RunSpec

if TYPE_CHECKING:  # the worker imports the model only when it runs one
    from pipeline.execution.point import PointResult


class SimulateFn(Protocol):
    """What the runner calls for each run: the model, or a test's stand-in.

    :func:`pipeline.execution.point.simulate_params` is the real one; it must stop
    by itself once ``time_limit_s`` [s] have passed and report failures in the
    result rather than raise (an exception is recorded as a failed run all the same).
    """

    def __call__(
        self, params: ModelParams, *, time_limit_s: float | None = None
    ) -> PointResult: ...


@dataclass(frozen=True)
class RunRecord:
    """A finished run: status, why it failed, cost, parameters set by the study, metrics.

    ``timeseries`` holds the decimated histories of an ok run when the study keeps
    them, else None.
    """

    run_id: str
    status: str  #: "ok" | "failed"
    error: str  #: "" when ok
    elapsed_s: float
    n_steps: int
    n_rhs: int
    overrides: dict[str, float | int | str]
    metrics: dict[str, float | str | None]
    timeseries: dict[str, np.ndarray] | None = field(default=None, compare=False)
    #: columns stored after the run columns (a sequential sweep's place and state)
    extra: dict[str, object] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickle compactly (a worker sends each record to the study's process): the metric
        values without their names when they are :data:`METRIC_NAMES` in order, and the
        histories as one 2-D array rather than one pickled array per column (half the
        time to pickle and to unpickle, on warm caches). Unpickled, the record is equal
        and its histories are the same columns, in the same order, as rows of that array."""
        names: tuple[str, ...] | None = tuple(self.metrics)
        metrics: Any = tuple(self.metrics.values())
        if names == METRIC_NAMES:
            names = None
        histories = _packed(self.timeseries)
        fields = (self.run_id, self.status, self.error, self.elapsed_s, self.n_steps, self.n_rhs)
        return _unpickle_record, (fields, self.overrides, names, metrics, histories, self.extra)

    def row(self) -> dict[str, object]:
        """The stored row: run columns, then the study's parameters, then the metrics."""
        return {
            "run_id": self.run_id,
            "status": self.status,
            "error": self.error,
            "elapsed_s": self.elapsed_s,
            "n_steps": self.n_steps,
            "n_rhs": self.n_rhs,
            **self.extra,
            **self.overrides,
            **self.metrics,
        }


def _packed(histories: dict[str, np.ndarray] | None) -> Any:
    """``(names, 2-D array)`` of histories that are 1-D float arrays of one length, else
    the histories as they are."""
    if not histories:
        return histories
    columns = list(histories.values())
    shape = columns[0].shape
    if len(shape) != 1 or not all(
        type(c) is np.ndarray and c.dtype == np.float64 and c.shape == shape for c in columns
    ):
        return histories
    return tuple(histories), np.stack(columns)


def _unpickle_record(
    fields: tuple[str, str, str, float, int, int],
    overrides: dict[str, float | int | str],
    names: tuple[str, ...] | None,
    metrics: tuple[float | str | None, ...],
    histories: Any,
    extra: dict[str, object],
) -> RunRecord:
    """The record :meth:`RunRecord.__reduce__` packed."""
    if isinstance(histories, tuple):
        columns, block = histories
        histories = dict(zip(columns, block, strict=True))
    run_id, status, error, elapsed_s, n_steps, n_rhs = fields
    return RunRecord(
        run_id=run_id,
        status=status,
        error=error,
        elapsed_s=elapsed_s,
        n_steps=n_steps,
        n_rhs=n_rhs,
        overrides=overrides,
        metrics=dict(zip(METRIC_NAMES if names is None else names, metrics, strict=True)),
        timeseries=histories,
        extra=extra,
    )


def default_simulate() -> SimulateFn:
    """The real simulation, imported only when a run needs it (in the worker)."""
    from pipeline.execution.point import simulate_params

    return simulate_params


#: Types of metric values stored as they are (numpy scalars become Python floats).
_PLAIN = frozenset((float, int, bool, str, type(None)))
_FLOATS = (float, np.floating)


def _ordered_metrics(metrics: Mapping[str, Any]) -> dict[str, float | str | None]:
    """The metrics in :data:`METRIC_NAMES` order (missing ones None, extra ones after),
    numpy numbers as Python floats."""
    if tuple(metrics) == METRIC_NAMES:  # compute_metrics' own row: nothing to reorder
        ordered = dict(metrics)
    else:
        ordered = {name: metrics.get(name) for name in METRIC_NAMES}
        ordered.update({k: v for k, v in metrics.items() if k not in ordered})
    for k, v in ordered.items():
        if type(v) not in _PLAIN and isinstance(v, np.floating | np.integer):
            ordered[k] = float(v)
    return ordered


def _non_finite(result: PointResult) -> str:
    """Why an ok result's metrics cannot be trusted ("" if they can): an infinite metric.

    (Non-finite states and the time limit are the model's to detect: it fails the run.)
    """
    for name, value in result.metrics.items():
        if isinstance(value, _FLOATS) and math.isinf(value):
            return f"non-finite metric {name!r} = {value}"
    return ""


def _failed(
    run: RunSpec, message: str, elapsed_s: float, n_steps: int = 0, n_rhs: int = 0
) -> RunRecord:
    return RunRecord(
        run_id=run.run_id,
        status="failed",
        error=message or "failed (no message)",
        elapsed_s=elapsed_s,
        n_steps=n_steps,
        n_rhs=n_rhs,
        overrides=dict(run.overrides),
        metrics=_ordered_metrics(failed_metrics()),
    )


def run_one(
    run: RunSpec,
    *,
    time_limit_s: float | None = None,
    simulate: SimulateFn | None = None,
    keep_timeseries: bool = False,
    timeseries_dt_s: float = 0.1,
) -> RunRecord:
    """Simulate one run and record it; never raises (except KeyboardInterrupt).

    An exception, a failed simulation (its own message: solver failure, non-finite
    state, time limit) and an infinite metric give a ``failed`` record whose ``error``
    says why. An ok simulation is never failed afterwards for the time its metrics took.

    Parameters
    ----------
    run
        The run to simulate.
    time_limit_s
        Wall-clock budget [s] passed to ``simulate``, which enforces it.
    simulate
        A :class:`SimulateFn`; default the real model.
    keep_timeseries, timeseries_dt_s
        Keep the histories of an ok run, decimated to ``timeseries_dt_s`` [s].
    """
    started = time.perf_counter()
    try:
        function = simulate if simulate is not None else default_simulate()
        result = function(run.params, time_limit_s=time_limit_s)
        elapsed_s = time.perf_counter() - started
        n_steps, n_rhs = int(result.n_steps), int(result.n_rhs)
        if result.status != "ok":
            message = str(result.message) or f"solver status {result.status!r}"
            return _failed(run, message, elapsed_s, n_steps, n_rhs)
        problem = _non_finite(result)
        if problem:
            return _failed(run, problem, elapsed_s, n_steps, n_rhs)
        histories = None
        if keep_timeseries:
            output_dt_s = run.params.simulation.output_dt_s
            histories = decimate(result.timeseries, output_dt_s, timeseries_dt_s)
        return RunRecord(
            run_id=run.run_id,
            status="ok",
            error="",
            elapsed_s=elapsed_s,
            n_steps=n_steps,
            n_rhs=n_rhs,
            overrides=dict(run.overrides),
            metrics=_ordered_metrics(result.metrics),
            timeseries=histories,
        )
    except Exception as error:  # a failed run is a row, not a crash
        message = f"{type(error).__name__}: {error}".rstrip(": ")
        return _failed(run, message, time.perf_counter() - started)


def failed_record(run: RunSpec, message: str) -> RunRecord:
    """The record of a run that could not even report its own failure (its worker died)."""
    return _failed(run, message, 0.0)


def run_chunk(
    runs: list[RunSpec],
    time_limit_s: float | None,
    simulate: SimulateFn | None,
    keep_timeseries: bool,
    timeseries_dt_s: float,
    stop_on_failure: bool = False,
    parent_pid: int | None = None,
) -> list[RunRecord]:
    """Run several runs in one worker task (amortizes the task overhead of fast runs).

    With ``stop_on_failure`` the chunk ends after its first failed run. In a worker
    process, ``parent_pid`` (the study's process) makes the worker exit when it dies.
    """
    if parent_pid is not None:
        from pipeline.execution.supervise import exit_with_parent

        exit_with_parent(parent_pid)
    function = simulate
    if function is None:
        try:
            function = default_simulate()
        except Exception:  # every run will record the import error
            function = None
    records = []
    for run in runs:
        record = run_one(
            run,
            time_limit_s=time_limit_s,
            simulate=function,
            keep_timeseries=keep_timeseries,
            timeseries_dt_s=timeseries_dt_s,
        )
        records.append(record)
        if stop_on_failure and not record.ok:
            break
    return records
