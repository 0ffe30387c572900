"""The query sandbox: no statement writes, attaches, installs or reads outside the views,
however it is wrapped; one statement at a time; a time limit; an interrupt stops it."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import PipelineError
from pipeline.storage import TIMESERIES_COLUMNS, query_results, write_runs, write_summary


def _study(directory: Path, rows: int = 4) -> Path:
    t = np.arange(50) * 0.1
    runs = [
        {"run_id": f"r{i}", "status": "ok", "error": "", "elapsed_s": 0.1, "n_steps": 1,
         "n_rhs": 1, "rock.wob_kn": float(i)}
        for i in range(rows)
    ]  # fmt: skip
    history = {name: t + j for j, name in enumerate(TIMESERIES_COLUMNS)} | {"t_s": t}
    write_runs(directory, runs, {row["run_id"]: history for row in runs})
    write_summary(directory, {"study": "s"})
    return directory


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


@pytest.fixture
def study(tmp_path: Path) -> Path:
    return _study(tmp_path / "results" / "s")


def _refused(directory: Path, sql: str) -> str:
    with pytest.raises(PipelineError) as error:
        query_results(directory, sql)
    message = str(error.value)
    assert message.startswith("SQL: ") and "\n" not in message
    return message


#: Each way the battery (and a few more) tried to write, attach, install or read elsewhere.
HOSTILE = [
    "COPY (SELECT * FROM runs LIMIT 1) TO '{summary}' (FORMAT parquet)",
    "EXPLAIN ANALYZE COPY (SELECT * FROM runs LIMIT 1) TO '{summary}' (FORMAT parquet)",
    "EXPLAIN COPY (SELECT * FROM runs LIMIT 1) TO '{summary}' (FORMAT parquet)",
    "/* hi */ EXPLAIN /* there */ ANALYZE CREATE TABLE t AS SELECT 1",
    "EXPLAIN (FORMAT json) CREATE TABLE t AS SELECT 1",
    "EXPLAIN ANALYZE INSERT INTO runs VALUES (1)",
    "CREATE TABLE t AS SELECT * FROM runs",
    "CREATE VIEW v AS SELECT 1",
    "INSERT INTO runs SELECT * FROM runs",
    "DROP VIEW runs",
    "PREPARE p AS COPY (SELECT 1) TO '{outside}'",
    "EXECUTE p",
    "PIVOT runs ON status USING count(*)",
    "COPY (PIVOT runs ON status IN ('ok') USING count(*)) TO '{outside}'",
    "ATTACH '{outside}' AS other",
    "INSTALL httpfs",
    "LOAD httpfs",
    "SET enable_external_access = true",
    "SET temp_directory = '{tmp}'",
    "RESET lock_configuration",
    "PRAGMA enable_profiling",
    "CALL pragma_version()",
    "EXPORT DATABASE '{tmp}'",
    "WITH x AS (SELECT 1) SELECT * FROM x; COPY (SELECT 1) TO '{outside}'",
    "SELECT 1; SELECT 2",
    "USE memory",
    "CHECKPOINT",
    "VACUUM",
    "BEGIN TRANSACTION",
]
#: Reading statements that must still fail when they name a file beyond the views.
OUTSIDE_READS = [
    "SELECT * FROM read_csv('{outside}')",
    "SELECT * FROM read_text('{manifest}')",
    "SELECT * FROM read_parquet('{tmp}/*.parquet')",
    "SELECT * FROM glob('{tmp}/*')",
    "WITH x AS (SELECT * FROM read_csv('{outside}')) SELECT * FROM x",
    "EXPLAIN ANALYZE SELECT * FROM read_csv('{outside}')",
    "SELECT * FROM '{outside}'",
]


@pytest.mark.parametrize("template", HOSTILE)
def test_no_statement_writes_or_escapes_however_wrapped(study: Path, template: str) -> None:
    """Each hostile statement is refused on one line, and no file anywhere changes."""
    root = study.parent.parent
    outside = root / "outside.csv"
    outside.write_text("a\n1\n")
    sql = template.format(summary=study / "summary.parquet", outside=outside, tmp=root)
    before = _snapshot(root)
    _refused(study, sql)
    assert _snapshot(root) == before
    assert query_results(study, "SELECT count(*) FROM runs").iloc[0, 0] == 4


@pytest.mark.parametrize("template", OUTSIDE_READS)
def test_reads_reach_only_the_views_files(study: Path, template: str) -> None:
    """A file beside the study (or its own manifest) cannot be read through any wrapper."""
    root = study.parent.parent
    outside = root / "outside.csv"
    outside.write_text("secret\n1\n")
    (study / "manifest.json").write_text('{"x": 1}')
    sql = template.format(outside=outside, manifest=study / "manifest.json", tmp=root)
    _refused(study, sql)
    assert not (Path.cwd() / ".tmp").exists() or (Path.cwd() / ".tmp").is_dir()


@pytest.mark.parametrize(
    "sql",
    [
        "SELECT count(*) FROM runs",
        "WITH x AS (SELECT * FROM runs) SELECT count(*) FROM x",
        "FROM runs SELECT count(*)",
        "DESCRIBE runs",
        'SUMMARIZE SELECT "rock.wob_kn" FROM runs',
        "SHOW TABLES",
        "PIVOT runs ON status IN ('ok') USING count(*)",
        "EXPLAIN SELECT count(*) FROM timeseries",
        "/* c */ EXPLAIN ANALYZE SELECT count(*) FROM timeseries",
        "EXPLAIN (FORMAT json) SELECT 1",
        "SELECT count(*) FROM read_parquet('{summary}')",
    ],
)
def test_reading_statements_still_run(study: Path, sql: str) -> None:
    """The sandbox keeps every reading form: each returns rows."""
    frame = query_results(study, sql.format(summary=study / "summary.parquet"))
    assert frame is not None and len(frame) >= 1


def test_several_statements_are_refused_naming_the_count(study: Path) -> None:
    """'SELECT 1; SELECT 2' ran both and printed the second: now one line, nothing run."""
    assert "2 statements" in _refused(study, "SELECT 1; SELECT 2")


def test_a_query_past_its_time_limit_is_stopped(study: Path) -> None:
    """A cross join of 10⁸ × 10⁸ rows stops at a 0.5-s limit, within a few seconds."""
    sql = "SELECT count(*) FROM range(100000000) a, range(100000000) b WHERE a.range + b.range < 0"
    started = time.monotonic()
    with pytest.raises(PipelineError, match=r"^SQL: the query ran longer than its limit of 0.5 s"):
        query_results(study, sql, timeout_s=0.5)
    assert time.monotonic() - started < 5.0


def test_an_interrupt_stops_a_running_query(study: Path) -> None:
    """KeyboardInterrupt in the waiting thread interrupts DuckDB and propagates."""
    import _thread

    sql = "SELECT count(*) FROM range(100000000) a, range(100000000) b WHERE a.range + b.range < 0"
    threading.Timer(0.5, _thread.interrupt_main).start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        query_results(study, sql, timeout_s=None)
    assert time.monotonic() - started < 3.0


@pytest.mark.slow
def test_ctrl_c_stops_pipeline_query_within_a_second(study: Path) -> None:
    """SIGINT to `pipeline query` on a long query: exit 130 within 1 s of the signal."""
    import signal

    sql = "SELECT count(*) FROM range(100000000) a, range(100000000) b WHERE a.range + b.range < 0"
    process = subprocess.Popen(
        [sys.executable, "-m", "pipeline", "query", str(study), sql],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(4.0)  # imports and the views
    assert process.poll() is None
    sent = time.monotonic()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=10)
    assert time.monotonic() - sent < 1.0
    assert process.returncode == 130 and "Interrupted (SIGINT)" in err, (
        process.returncode,
        err[-2000:],
    )
