"""Arrow columns built from buffers (:mod:`pipeline.storage.arrays`) equal ``pa.array``'s.

They exist so that a study's parent never imports pandas; a test here runs a study
in a fresh interpreter and checks just that.
"""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from pipeline.storage.arrays import (
    column_array,
    float_array,
    integers_as_floats,
    repeated_strings,
    table_of,
)
from pipeline.storage.parts import compacted_parts, rows_table
from pipeline.storage.timeseries import timeseries_table

NAN = math.nan
COLUMNS = [
    [None, None],
    [],
    [True, False, None, True],
    [False] * 9 + [None] * 8 + [True] * 3,  # bitmaps across byte boundaries
    [1, 2, None, -(2**63), 2**63 - 1],
    [1, 2.5, None],
    [NAN, 1.0, None, -0.0],
    ["a", None, "ü — Ω", ""],
    ["", ""],
    [0.1 * k for k in range(37)],
]


@pytest.mark.parametrize("values", COLUMNS, ids=range(len(COLUMNS)))
def test_column_array_is_pa_array(values: list[object]) -> None:
    """Same type, same nulls, same values (NaN a value, not a null) as ``pa.array``."""
    got, want = column_array(values), pa.array(values)
    got.validate(full=True)
    assert got.type == want.type
    assert got.null_count == want.null_count
    assert got.is_null().to_pylist() == want.is_null().to_pylist()
    assert repr(got.to_pylist()) == repr(want.to_pylist())  # repr: NaN == NaN, -0.0 kept


@pytest.mark.parametrize(
    "values", [[1, True], [2**64, 1], [np.float64(1.0), 2.0], [1, "a"]], ids=range(4)
)
def test_column_array_hands_other_mixes_to_pyarrow(values: list[object]) -> None:
    """Mixes outside the fast path behave exactly as ``pa.array`` (its result or its error)."""
    try:
        want = pa.array(values)
    except (pa.ArrowException, OverflowError, TypeError) as error:
        with pytest.raises(type(error)):
            column_array(values)
    else:
        assert column_array(values).equals(want)


def test_repeated_strings_and_float_array() -> None:
    got = repeated_strings(["ab", "c", "", "Ω"], [2, 0, 3, 1])
    got.validate(full=True)
    assert got.type == pa.string()
    assert got.to_pylist() == ["ab", "ab", "", "", "", "Ω"]
    values = np.array([1.0, NAN, -2.5])
    floats = float_array(values[::-1])  # a non-contiguous view is copied
    assert floats.type == pa.float64() and floats.null_count == 0
    assert repr(floats.to_pylist()) == repr([-2.5, NAN, 1.0])


def test_integers_as_floats_keeps_offsets_and_nulls() -> None:
    column = pa.chunked_array([pa.array([1, None, 3], pa.int64()), pa.array([None, 7], pa.int64())])
    got = integers_as_floats(column.slice(1, 3))
    assert repr(got.to_pylist()) == repr([NAN, 3.0, NAN])
    assert integers_as_floats(pa.chunked_array([pa.array([5], pa.int32())])).to_pylist() == [5.0]


def test_tables_of_rows_and_histories_are_unchanged() -> None:
    """The run-row and history tables equal what ``pa.array`` / ``pa.table`` built."""
    rows = [
        {"run_id": "a", "status": "ok", "error": "", "elapsed_s": 0.5, "n_steps": 10,
         "n_rhs": 60, "rock.wob_kn": 100, "regime": "smooth", "valid": True, "x": NAN},
        {"run_id": "b", "status": "failed", "error": "boom", "elapsed_s": 0.1, "n_steps": None,
         "n_rhs": None, "rock.wob_kn": 120.5, "regime": None, "valid": None},
    ]  # fmt: skip
    names = list(dict.fromkeys(k for row in rows for k in row))
    want = pa.table({n: pa.array([row.get(n) for row in rows]) for n in names})
    got = rows_table(rows)
    assert got.schema == want.schema
    assert repr(got.to_pylist()) == repr(want.to_pylist())  # repr: NaN == NaN
    histories = {"r1": {"t_s": np.arange(3.0)}, "r2": {"t_s": np.arange(2.0) + 5}}
    table = timeseries_table(histories)
    assert table.column("run_id").to_pylist() == ["r1", "r1", "r1", "r2", "r2"]
    assert table.column("t_s").to_pylist() == [0.0, 1.0, 2.0, 5.0, 6.0]
    assert table_of({"a": float_array(np.zeros(2))}).column_names == ["a"]


def test_compaction_orders_rows_as_take_did(tmp_path: Path) -> None:
    """Newest row per run id, in the given order, then the others sorted, as ``take`` gave."""
    from pipeline.storage import write_runs

    def row(run_id: str, value: float) -> dict[str, object]:
        return {"run_id": run_id, "status": "ok", "error": "", "elapsed_s": value,
                "n_steps": None if value > 5 else 1, "n_rhs": 1}  # fmt: skip

    write_runs(tmp_path, [row("c", 1.0), row("a", 2.0), row("b", 3.0)])
    write_runs(tmp_path, [row("a", 9.0), row("z", 4.0)])
    table = compacted_parts(tmp_path, order=["b", "a", "c"])
    assert table.column("run_id").to_pylist() == ["b", "a", "c", "z"]
    assert table.column("elapsed_s").to_pylist() == [3.0, 9.0, 1.0, 4.0]
    assert table.schema.field("n_steps").type == pa.float64()  # an integer column with nulls
    assert repr(table.column("n_steps").to_pylist()) == repr([1.0, NAN, 1.0, 1.0])


def test_a_study_parent_never_imports_pandas(tmp_path: Path) -> None:
    """Writing parts, histories and the summary of a real study loads no pandas or
    pyarrow.compute into the parent (half a second of CPU the workers need)."""
    study = tmp_path / "tiny.yaml"
    study.write_text(
        textwrap.dedent(
            """\
            name: tiny
            description: two short runs
            base: {simulation.duration_s: 4, string.n_elements: 3}
            grid: {rock.wob_kn: [90, 110]}
            """
        )
    )
    code = textwrap.dedent(
        f"""\
        import sys
        from pipeline.cli import main
        status = main(["study", {str(study)!r}, "--results", {str(tmp_path / "results")!r},
                       "--jobs", "1", "--quiet"])
        print(status, sorted(m for m in ("pandas", "pyarrow.compute") if m in sys.modules))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True
    )
    assert done.stdout.split("\n")[-2] == "0 []", done.stdout + done.stderr


def test_summary_statuses_only_while_the_summary_is_current(tmp_path: Path) -> None:
    """The index reads run statuses from the summary while no part is newer, and from the
    parts (``run_statuses``) once one is: the same answer, from one file instead of all."""
    import os

    from pipeline.storage import run_statuses, summary_statuses, write_runs, write_summary_table

    def row(run_id: str, status: str) -> dict[str, object]:
        return {"run_id": run_id, "status": status, "error": "" if status == "ok" else "x",
                "elapsed_s": 0.1, "n_steps": 1, "n_rhs": 1}  # fmt: skip

    assert summary_statuses(tmp_path) is None  # nothing stored
    write_runs(tmp_path, [row("a", "ok"), row("b", "failed")])
    assert summary_statuses(tmp_path) is None  # parts, no summary yet
    write_summary_table(tmp_path, {"study": "t"})
    assert summary_statuses(tmp_path) == run_statuses(tmp_path) == {"a": "ok", "b": "failed"}
    newer = write_runs(tmp_path, [row("b", "ok")])  # a resumed run, after the summary
    stamp = os.stat(newer).st_mtime_ns + 10**9
    os.utime(newer, ns=(stamp, stamp))
    assert summary_statuses(tmp_path) is None
    assert run_statuses(tmp_path) == {"a": "ok", "b": "ok"}
