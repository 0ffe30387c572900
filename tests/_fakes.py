"""A fast, deterministic stand-in for the simulation, and studies built on it.

``fake_simulate`` behaves by ``rock.wob_kn``: 13 raises ValueError, 66 returns a
failed status, 77 fails as the model does on a non-finite state, 99 needs 0.3 s (and,
as the model does, fails with the time-limit message when its budget is shorter),
3 raises KeyboardInterrupt (``killing_simulate`` adds 55: it kills its own process with
SIGKILL, as the out-of-memory killer does); any other value succeeds with
``rop_mean_m_h = wob / 10`` and histories of ``simulation.duration_s`` sampled
every ``simulation.output_dt_s``.
"""

from __future__ import annotations

import os
import signal
import time

import numpy as np

from pipeline.execution.point import PointResult
from pipeline.model.parameters import ModelParams, build_params
from pipeline.model.result import TIMESERIES_NAMES, Deadline, SimulationResult
from pipeline.study.hashing import run_id_for
from pipeline.study.types import RunSpec, StudySpec


def _result(status: str, message: str, metrics: dict, series: dict, params: ModelParams,
            n_steps: int, n_rhs: int) -> PointResult:  # fmt: skip
    simulation = SimulationResult(params, series, status, message, n_steps=n_steps, n_rhs=n_rhs)
    return PointResult(simulation, metrics)


#: The pid of the process the tests run studies from (a worker's parent).
STUDY_PID = [os.getpid()]


def fake_simulate(params: ModelParams, *, time_limit_s: float | None = None) -> PointResult:
    wob = params.rock.wob_kn
    if wob == 13:
        raise ValueError("unlucky 13")
    if wob == 3:  # Ctrl-C: SIGINT reaches the study's process (a worker ignores it)
        if os.getppid() == STUDY_PID[0]:
            time.sleep(0.5)  # the runs before this one are committed by then
            os.kill(os.getppid(), signal.SIGINT)
            time.sleep(5.0)
        raise KeyboardInterrupt
    failure = ""
    if wob == 99:
        budget = Deadline(time_limit_s)
        time.sleep(min(0.3, max(budget.remaining_s(), 0.0)))
        failure = budget.message if budget.expired() else ""
    dt = params.simulation.output_dt_s
    t = np.arange(round(params.simulation.duration_s / dt) + 1) * dt
    series = {name: np.sin(t * (i + 1)) * wob for i, name in enumerate(TIMESERIES_NAMES)}
    series["t_s"] = t
    if wob == 77:
        failure = "non-finite state"
    if wob == 66:
        failure = "solver diverged"
    if failure:
        nan = float("nan")
        return _result(
            "failed", failure, {"rop_mean_m_h": nan, "regime": None}, series, params, 5, 7
        )
    metrics = {
        "rop_mean_m_h": wob / 10,
        "bit_rpm_max": float(series["bit_rpm"].max()),
        "regime": "steady" if wob < 150 else "stick-slip",
    }
    return _result("ok", "", metrics, series, params, len(t), 2 * len(t))


def killing_simulate(params: ModelParams, *, time_limit_s: float | None = None) -> PointResult:
    """``fake_simulate``, except that WOB 55 SIGKILLs its own process (a worker's)."""
    if params.rock.wob_kn == 55:
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_simulate(params, time_limit_s=time_limit_s)


def no_simulate(params: ModelParams, *, time_limit_s: float | None = None) -> PointResult:
    raise AssertionError("a resumed study must not simulate anything")


def make_spec(
    wobs: list[float], name: str = "fake", *, timeseries: bool = True, duration_s: float = 2.0
) -> StudySpec:
    """A study varying ``rock.wob_kn`` over ``wobs`` (2 s runs, 0.01 s output)."""
    runs = []
    for wob in wobs:
        overrides = {"rock.wob_kn": float(wob), "simulation.duration_s": duration_s}
        params = build_params(overrides)
        runs.append(RunSpec(run_id_for(params), overrides, params))
    source = f"name: {name}\nbase:\n  simulation.duration_s: {duration_s}\n"
    source += f"grid:\n  rock.wob_kn: {list(map(float, wobs))}\n"
    return StudySpec(
        name=name,
        description="fake study",
        path=None,
        source_text=source,
        base={"simulation.duration_s": duration_s},
        axes={"rock.wob_kn": tuple(float(w) for w in wobs)},
        runs=tuple(runs),
        timeseries=timeseries,
        timeseries_dt_s=0.1,
    )
