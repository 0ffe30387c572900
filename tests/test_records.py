"""A run's record: the metric row it stores, and the compact pickle a worker sends back."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from pipeline.execution.records import RunRecord, _ordered_metrics, failed_record, run_one
from pipeline.metrics import METRIC_NAMES
from pipeline.model.parameters import build_params
from pipeline.study.hashing import run_id_for
from pipeline.study.types import RunSpec
from tests._fakes import fake_simulate


def _run(**overrides: float) -> RunSpec:
    params = build_params({"simulation.duration_s": 2.0, **overrides})
    return RunSpec(run_id_for(params), dict(overrides), params)


def _same(a: RunRecord, b: RunRecord) -> None:
    """Equal records (NaN metrics equal), metrics in the same order with the same types,
    equal histories."""
    assert a.row().keys() == b.row().keys()
    for (name, x), y in zip(a.row().items(), b.row().values(), strict=True):
        assert type(x) is type(y), name
        assert x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y)), name
    assert a.extra == b.extra
    if a.timeseries is None:
        assert b.timeseries is None
        return
    assert b.timeseries is not None and list(a.timeseries) == list(b.timeseries)
    for name, values in a.timeseries.items():
        np.testing.assert_array_equal(b.timeseries[name], values)
        assert b.timeseries[name].dtype == values.dtype


@pytest.mark.parametrize("keep", [False, True])
def test_a_record_survives_pickling(keep):
    """An ok run's record, with and without its histories, unpickles equal: every field, the
    metrics in order with their types, the histories column by column."""
    record = run_one(_run(**{"rock.wob_kn": 120.0}), simulate=fake_simulate, keep_timeseries=keep)
    assert record.ok and (record.timeseries is not None) == keep
    _same(record, pickle.loads(pickle.dumps(record, protocol=pickle.HIGHEST_PROTOCOL)))


def test_unusual_records_survive_pickling():
    """A failed record; metrics not in the registry's order, with an extra key; histories
    of unequal lengths or of integers; extra columns: each unpickles equal."""
    run = _run(**{"rock.wob_kn": 120.0})
    records = [
        failed_record(run, "worker died"),
        RunRecord("a", "ok", "", 0.5, 3, 9, {"x": 1.0}, {"regime": "smooth", "rop_mean_m_h": 1.5}),
        RunRecord(
            "b",
            "ok",
            "",
            0.5,
            3,
            9,
            {},
            _ordered_metrics({"z": 2.0}),
            timeseries={"t_s": np.arange(3.0), "bit_rpm": np.arange(4.0)},
            extra={"sweep_index": 4},
        ),  # fmt: skip
        RunRecord(
            "c",
            "ok",
            "",
            0.5,
            3,
            9,
            {},
            {},
            timeseries={"t_s": np.arange(3.0), "n": np.arange(3)},
        ),  # fmt: skip
        RunRecord("d", "ok", "", 0.5, 3, 9, {}, {}, timeseries={}),
    ]
    for record in records:
        _same(record, pickle.loads(pickle.dumps(record)))


def test_ordered_metrics():
    """Every metric name in order (missing ones None), extra names after, numpy numbers as
    Python floats, other values untouched."""
    row = _ordered_metrics({"extra": np.int64(3), "rop_mean_m_h": np.float32(1.5), "regime": "x"})
    assert list(row)[: len(METRIC_NAMES)] == list(METRIC_NAMES)
    assert list(row)[len(METRIC_NAMES) :] == ["extra"]
    assert row["rop_mean_m_h"] == 1.5 and type(row["rop_mean_m_h"]) is float
    assert row["extra"] == 3.0 and type(row["extra"]) is float
    assert row["regime"] == "x" and row["bit_rpm_mean"] is None
    full = {name: np.float64(k) for k, name in enumerate(METRIC_NAMES)}
    converted = _ordered_metrics(full)
    assert list(converted) == list(METRIC_NAMES)
    assert all(type(v) is float and v == full[k] for k, v in converted.items())
    assert math.isnan(_ordered_metrics({"rop_mean_m_h": math.nan})["rop_mean_m_h"])
