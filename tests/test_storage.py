"""Storage: atomic writes, parts and their compaction, readers, repair, provenance."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pipeline.errors import PipelineError, ResultsCorruptedError
from pipeline.storage import (
    PROVENANCE_KEY,
    TIMESERIES_COLUMNS,
    CorruptPartWarning,
    ResultsNotFoundError,
    atomic_write_table,
    completed_run_ids,
    decimate,
    part_files,
    read_manifest,
    read_parts,
    read_provenance,
    read_summary,
    read_timeseries,
    repair,
    retract,
    study_dir,
    study_lock,
    timeseries_files,
    write_manifest,
    write_runs,
    write_summary,
)
from pipeline.storage import atomic as atomic_module


def _row(run_id: str, value: float, status: str = "ok") -> dict[str, object]:
    return {
        "run_id": run_id,
        "status": status,
        "error": "" if status == "ok" else "boom",
        "elapsed_s": 0.01,
        "n_steps": 10,
        "n_rhs": 20,
        "rock.wob_kn": value,
        "rop_mean_m_h": value / 10 if status == "ok" else float("nan"),
        "regime": "steady" if status == "ok" else None,
    }


def _history(n: int, offset: float = 0.0) -> dict[str, np.ndarray]:
    t = np.arange(n) * 0.1
    return {name: t + offset + i for i, name in enumerate(TIMESERIES_COLUMNS)} | {"t_s": t}


def test_study_dir_joins_and_rejects_paths(tmp_path: Path) -> None:
    """study_dir(root, "a") is root/"a"; names with a slash or ".." raise PipelineError."""
    assert study_dir(tmp_path, "a") == tmp_path / "a"
    for bad in ("", "..", "a/b"):
        with pytest.raises(PipelineError):
            study_dir(tmp_path, bad)


def test_atomic_write_leaves_old_file_on_failure(tmp_path: Path) -> None:
    """A write that fails midway leaves the previous file intact and no temporary file behind."""
    target = tmp_path / "t.parquet"
    atomic_write_table(target, pa.table({"x": [1, 2]}))

    class Boom(Exception):
        pass

    with pytest.raises(Boom), atomic_module.atomic_open(target) as handle:
        handle.write(b"partial garbage")
        raise Boom
    assert pq.read_table(target).column("x").to_pylist() == [1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.parquet"]


def test_atomic_write_is_invisible_until_replace(tmp_path: Path, monkeypatch) -> None:
    """While data is written only a hidden temp file exists; the target appears at once."""
    target = tmp_path / "parts" / "part-1.parquet"
    seen: list[list[str]] = []
    real_replace = os.replace

    def spy(src, dst):
        seen.append(sorted(p.name for p in target.parent.iterdir()))
        real_replace(src, dst)

    monkeypatch.setattr(atomic_module.os, "replace", spy)
    atomic_write_table(target, pa.table({"x": [1]}))
    assert len(seen) == 1 and len(seen[0]) == 1 and seen[0][0].startswith(".part-1.parquet.")
    assert sorted(target.parent.glob("part-*.parquet")) == [target]


def test_parts_roundtrip_and_completed_ids(tmp_path: Path) -> None:
    """Two parts of 2 and 1 rows read back as 3 rows with their values; completed ids = all 3."""
    write_runs(tmp_path, [_row("a", 100.0), _row("b", 110.0, "failed")])
    write_runs(tmp_path, [_row("c", 120.0)])
    assert completed_run_ids(tmp_path) == {"a", "b", "c"}
    frame = read_parts(tmp_path, order=["c", "a", "b"])
    assert frame["run_id"].tolist() == ["c", "a", "b"]
    assert frame["rock.wob_kn"].tolist() == [120.0, 100.0, 110.0]
    assert frame["status"].tolist() == ["ok", "ok", "failed"]
    assert list(frame.columns[:6]) == ["run_id", "status", "error", "elapsed_s", "n_steps", "n_rhs"]


def test_all_failed_part_merges_with_typed_parts(tmp_path: Path) -> None:
    """A part whose string metric is all null still compacts to a str column and a float column."""
    write_runs(tmp_path, [_row("x", 1.0, "failed")])
    write_runs(tmp_path, [_row("y", 2.0)])
    summary = write_summary(tmp_path, {"study": "s"})
    assert summary["rop_mean_m_h"].dtype == np.float64
    assert summary.set_index("run_id").loc["y", "regime"] == "steady"
    assert pd.isna(summary.set_index("run_id").loc["x", "regime"])


def test_compaction_keeps_newest_row_per_run(tmp_path: Path) -> None:
    """Run 'a' stored twice (100 then 200): the summary has it once, with the newer value 200."""
    write_runs(tmp_path, [_row("a", 100.0), _row("b", 1.0)])
    write_runs(tmp_path, [_row("a", 200.0)])
    summary = write_summary(tmp_path, {"study": "s"}, order=["b", "a"])
    assert summary["run_id"].tolist() == ["b", "a"]
    assert summary.set_index("run_id").loc["a", "rock.wob_kn"] == 200.0
    again = pd.read_parquet(tmp_path / "summary.parquet")
    pd.testing.assert_frame_equal(again, read_summary(tmp_path))
    assert again["run_id"].tolist() == ["b", "a"]


def test_provenance_in_parquet_metadata(tmp_path: Path) -> None:
    """summary.parquet key-value metadata holds the provenance JSON (b"pipeline.provenance")."""
    write_runs(tmp_path, [_row("a", 1.0)])
    provenance = {"study": "s", "package_version": "0.1.0", "counts": {"ok": 1}}
    write_summary(tmp_path, provenance)
    raw = pq.read_schema(tmp_path / "summary.parquet").metadata[PROVENANCE_KEY]
    assert json.loads(raw) == provenance
    assert read_provenance(tmp_path) == provenance


def test_corrupt_part_is_ignored_with_warning(tmp_path: Path) -> None:
    """A truncated part warns and its run ('b') is not completed; the other run ('a') still is."""
    write_runs(tmp_path, [_row("a", 1.0)])
    bad = write_runs(tmp_path, [_row("b", 2.0)])
    bad.write_bytes(bad.read_bytes()[:40])
    with pytest.warns(CorruptPartWarning):
        assert completed_run_ids(tmp_path) == {"a"}
    with pytest.warns(CorruptPartWarning):
        assert read_parts(tmp_path)["run_id"].tolist() == ["a"]
    with pytest.warns(CorruptPartWarning):
        repair(tmp_path)
    assert not bad.exists() and bad.with_name(bad.name + ".corrupt").exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert completed_run_ids(tmp_path) == {"a"}


def test_read_summary_errors(tmp_path: Path) -> None:
    """No summary → ResultsNotFoundError; a garbage summary → ResultsCorruptedError."""
    with pytest.raises(ResultsNotFoundError):
        read_summary(tmp_path)
    (tmp_path / "summary.parquet").write_bytes(b"not parquet")
    with pytest.raises(ResultsCorruptedError):
        read_summary(tmp_path)


def test_manifest_roundtrip_and_errors(tmp_path: Path) -> None:
    """write_manifest/read_manifest round-trip a dict; missing → NotFound, bad JSON → Corrupted."""
    with pytest.raises(ResultsNotFoundError):
        read_manifest(tmp_path)
    write_manifest(tmp_path, {"study": "s", "counts": {"ok": 3}})
    assert read_manifest(tmp_path) == {"study": "s", "counts": {"ok": 3}}
    (tmp_path / "manifest.json").write_text("{oops")
    with pytest.raises(ResultsCorruptedError):
        read_manifest(tmp_path)


def test_decimate_picks_samples() -> None:
    """Decimating 0.01 s samples to 0.1 s keeps every 10th sample exactly (no averaging)."""
    t = np.arange(101) * 0.01
    series = {"t_s": t, "bit_rpm": t**2, "top_angle_rad": t}
    out = decimate(series, output_dt_s=0.01, timeseries_dt_s=0.1)
    assert set(out) == {"t_s", "bit_rpm"}
    np.testing.assert_array_equal(out["t_s"], t[::10])
    np.testing.assert_array_equal(out["bit_rpm"], (t**2)[::10])
    assert len(decimate(series, 0.01, 0.001)["t_s"]) == 101


def test_timeseries_roundtrip_and_filter(tmp_path: Path) -> None:
    """Histories of runs a (5 samples) and b (3) read back; filtering by ['b'] gives b's 3 rows."""
    write_runs(tmp_path, [_row("a", 1.0)], {"a": _history(5)})
    write_runs(tmp_path, [_row("b", 2.0)], {"b": _history(3, 10.0)})
    frame = read_timeseries(tmp_path)
    assert list(frame.columns) == ["run_id", *TIMESERIES_COLUMNS]
    assert frame.groupby("run_id").size().to_dict() == {"a": 5, "b": 3}
    only_b = read_timeseries(tmp_path, ["b"])
    assert only_b["run_id"].unique().tolist() == ["b"]
    np.testing.assert_allclose(only_b["bit_rpm"], np.arange(3) * 0.1 + 12.0)
    assert read_timeseries(tmp_path, []).empty


def test_orphan_timeseries_ignored_and_repaired(tmp_path: Path) -> None:
    """A timeseries file without its part (kill between the two writes) is unseen, then deleted."""
    write_runs(tmp_path, [_row("a", 1.0)], {"a": _history(4)})
    orphan = tmp_path / "timeseries" / "part-00000000000000000001-1-abcd.parquet"
    atomic_write_table(orphan, pa.table({"run_id": ["z"], "t_s": [0.0]}))
    (tmp_path / "parts" / ".part-x.parquet.1.ab.tmp").write_bytes(b"half")
    assert read_timeseries(tmp_path)["run_id"].unique().tolist() == ["a"]
    assert orphan not in timeseries_files(tmp_path)
    repair(tmp_path)
    assert not orphan.exists()
    assert not list((tmp_path / "parts").glob(".*.tmp"))


def test_retract_forgets_runs_and_their_histories(tmp_path: Path) -> None:
    """Retracting 'a' from a part {a, b} leaves b's row and history; a part {c} alone is deleted."""
    write_runs(tmp_path, [_row("a", 1.0), _row("b", 2.0)], {"a": _history(2), "b": _history(3)})
    write_runs(tmp_path, [_row("c", 3.0)], {"c": _history(2)})
    assert retract(tmp_path, ["a", "c"]) == 2
    assert completed_run_ids(tmp_path) == {"b"}
    assert len(part_files(tmp_path)) == 1
    assert read_timeseries(tmp_path).groupby("run_id").size().to_dict() == {"b": 3}
    assert len(list((tmp_path / "timeseries").glob("*.parquet"))) == 1


def test_unreadable_timeseries_moves_part_aside(tmp_path: Path) -> None:
    """A corrupt timeseries file: repair moves it and its part aside, so run 'a' is recomputed."""
    write_runs(tmp_path, [_row("a", 1.0)], {"a": _history(2)})
    (ts,) = (tmp_path / "timeseries").glob("part-*.parquet")
    ts.write_bytes(b"PAR1 broken")
    with pytest.raises(ResultsCorruptedError):
        read_timeseries(tmp_path)
    with pytest.warns(CorruptPartWarning):
        repair(tmp_path)
    assert completed_run_ids(tmp_path) == set()


def test_study_lock_is_exclusive(tmp_path: Path) -> None:
    """A second lock on the same study directory raises PipelineError while the first is held."""
    with study_lock(tmp_path):
        import subprocess
        import sys

        code = (
            "import sys; from pathlib import Path; from pipeline.storage import study_lock\n"
            "try:\n    study_lock(Path(sys.argv[1])).__enter__()\nexcept Exception as e:\n"
            "    print(type(e).__name__)\n"
        )
        out = subprocess.run(
            [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, check=True
        )
        assert out.stdout.strip() == "PipelineError"
    with study_lock(tmp_path):
        pass


def test_timeseries_of_a_run_stored_twice_come_from_the_newest_part(tmp_path: Path) -> None:
    """Run 'a' in two parts (4 then 2 samples): read_timeseries gives the newer 2 samples only."""
    write_runs(tmp_path, [_row("a", 1.0)], {"a": _history(4)})
    write_runs(tmp_path, [_row("a", 2.0)], {"a": _history(2)})
    assert len(read_timeseries(tmp_path)) == 2
    assert len(read_timeseries(tmp_path, ["a"])) == 2


def test_newest_part_without_histories_hides_older_ones(tmp_path: Path) -> None:
    """Run 'a' ok with histories, then stored again failed (no histories): no rows for 'a'."""
    write_runs(tmp_path, [_row("a", 1.0)], {"a": _history(4)})
    write_runs(tmp_path, [_row("a", 1.0, "failed")])
    assert read_timeseries(tmp_path).empty


def test_query_views_over_parts_and_summary(tmp_path: Path) -> None:
    """DuckDB views: without a summary `runs` is the deduplicated parts (2 runs, a = 200);
    after compaction it is summary.parquet; `timeseries` counts 4 + 3 rows; bad SQL is one line."""
    from pipeline.storage import find_results, query_results

    directory = tmp_path / "s"
    write_runs(directory, [_row("a", 100.0), _row("b", 1.0)], {"b": _history(3)})
    write_runs(directory, [_row("a", 200.0)], {"a": _history(4)})
    assert find_results("s", tmp_path) == directory
    sql = 'SELECT run_id, "rock.wob_kn" AS wob FROM runs ORDER BY run_id'
    assert query_results(directory, sql).values.tolist() == [["a", 200.0], ["b", 1.0]]
    write_summary(directory, {"study": "s"})
    assert query_results(directory, sql).values.tolist() == [["a", 200.0], ["b", 1.0]]
    counts = query_results(
        directory, "SELECT run_id, count(*) FROM timeseries GROUP BY 1 ORDER BY 1"
    )
    assert counts.values.tolist() == [["a", 4], ["b", 3]]
    with pytest.raises(PipelineError, match=r"^SQL: .*nope") as error:
        query_results(directory, "SELECT nope FROM runs")
    assert "\n" not in str(error.value)
    with pytest.raises(ResultsNotFoundError):
        find_results("missing", tmp_path)


def test_sessions_keep_the_first_invocation_and_add_each_resumption() -> None:
    """A manifest from before sessions existed becomes the first session; each later
    invocation is appended; the start stays the first one's, the end is the latest."""
    from pipeline.storage import with_sessions

    legacy = {"started_utc": "A0", "finished_utc": "A1", "state": "interrupted",
              "force": False, "counts": {"computed": 3}}  # fmt: skip
    second = with_sessions(legacy, {"started_utc": "B0", "finished_utc": "B1",
                                    "state": "finished", "force": False,
                                    "counts": {"computed": 4}})  # fmt: skip
    assert second["started_utc"] == "A0" and second["finished_utc"] == "B1"
    assert [(s["started_utc"], s["computed"], s["state"]) for s in second["sessions"]] == [
        ("A0", 3, "interrupted"),
        ("B0", 4, "finished"),
    ]
    third = with_sessions(second, {"started_utc": "C0", "finished_utc": "C1", "state": "error",
                                   "force": True, "counts": {"computed": 0}})  # fmt: skip
    assert [s["started_utc"] for s in third["sessions"]] == ["A0", "B0", "C0"]
    assert third["started_utc"] == "A0" and third["sessions"][2]["force"] is True
    assert (
        with_sessions(None, {"started_utc": "D0", "counts": {}})["sessions"][0]["started_utc"]
        == "D0"
    )


def test_runs_and_params_carry_every_parameter_of_every_run(tmp_path: Path) -> None:
    """Whole state points from what is stored: rows that set only ``rock.wob_kn`` answer a
    query on ``top_drive.target_rpm`` (its default, 100) in ``runs`` and ``params``; a
    stored NULL reads as the default; the manifest's recorded defaults win over the
    caller's (results of an older model keep theirs); without a manifest (older results)
    the caller's defaults serve. The stored columns keep their order, the others follow."""
    from pipeline.storage import query_results, write_manifest

    directory = tmp_path / "s"
    write_runs(directory, [_row("a", 100.0), _row("b", float("nan"), status="failed")])
    write_runs(directory, [{**_row("c", 1.0), "rock.wob_kn": None}])
    defaults = {"rock.wob_kn": 120.0, "top_drive.target_rpm": 100.0, "rock.rop_law": "linear"}
    sql = 'SELECT "top_drive.target_rpm", "rock.rop_law", count(*) FROM runs GROUP BY 1, 2'
    assert query_results(directory, sql, defaults=defaults).values.tolist() == [
        [100.0, "linear", 3]
    ]
    params = query_results(directory, "SELECT * FROM params ORDER BY run_id", defaults=defaults)
    assert list(params.columns) == ["run_id", *defaults]
    assert params["rock.wob_kn"].tolist()[::2] == [100.0, 120.0]  # c's NULL is the default
    columns = query_results(directory, "SELECT * FROM runs LIMIT 0", defaults=defaults).columns
    assert list(columns[:3]) == ["run_id", "status", "error"]
    assert list(columns[-2:]) == ["top_drive.target_rpm", "rock.rop_law"]
    write_manifest(directory, {"parameter_defaults": {"top_drive.target_rpm": 60.0}})
    assert query_results(directory, sql, defaults=defaults).values.tolist() == [[60.0, "linear", 3]]
    with pytest.raises(PipelineError, match="params"):  # without defaults: the stored rows only
        query_results(directory, "SELECT * FROM params")


def test_the_lazy_names_agree_with_their_typed_imports() -> None:
    """``pipeline.storage.__all__`` is exactly what its TYPE_CHECKING block imports, and each
    name resolves to the object of the module that defines it."""
    import ast
    import importlib
    import inspect

    import pipeline.storage as package

    tree = ast.parse(inspect.getsource(package))
    block = next(node for node in tree.body if isinstance(node, ast.If))
    imported = {
        alias.name: node.module
        for node in block.body
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
    }
    assert sorted(imported) == sorted(package.__all__)
    for name, module in imported.items():
        assert getattr(package, name) is getattr(importlib.import_module(str(module)), name)
