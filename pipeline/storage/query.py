"""SQL over a study's results with DuckDB: the views ``runs``, ``params`` and ``timeseries``.

A stored row holds the parameters its study set (``base`` and the varied ones); every
other parameter of the run sat at its default. Given those defaults, ``runs`` carries
every parameter of every run (the ones the study never set as constant columns after
the stored ones) and ``params`` is ``run_id`` with every resolved parameter: a run's
whole state point, from what is stored already (no extra file, so results stored
before this view existed answer the same). The defaults are those the study's
manifest recorded when it ran (``parameter_defaults``), else the caller's (the model's
current ones).
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.errors import PipelineError
from pipeline.storage.decimation import TIMESERIES_COLUMNS
from pipeline.storage.layout import (
    ResultsNotFoundError,
    part_files,
    study_dir,
    summary_path,
    timeseries_dir,
    timeseries_files,
)
from pipeline.storage.parts import CorruptPartWarning, read_parts, scan_parts
from pipeline.storage.summary import summary_is_current

if TYPE_CHECKING:  # pandas when a query runs: finding a study's results needs none
    import pandas as pd


def _has_results(directory: Path) -> bool:
    return summary_path(directory).is_file() or bool(part_files(directory))


def studies_with_results(results_root: Path) -> list[str]:
    """Names of the study directories under ``results_root`` that hold results."""
    root = Path(results_root)
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if p.is_dir() and _has_results(p))


def find_results(name: str, results_root: Path) -> Path:
    """``results_root/NAME``, or NAME itself when it is a directory holding results.

    The one resolution of a study argument, shared by ``pipeline report`` and
    ``pipeline query``: an existing directory with results wins; a name with a path
    separator must be such a directory; anything else is a study name.

    Raises
    ------
    ResultsNotFoundError
        If there is neither a summary nor a part there (the message lists the studies
        that have results).
    """
    candidate = Path(name)
    if candidate.is_dir() and _has_results(candidate):
        return candidate
    if "/" in name or "\\" in name:
        raise ResultsNotFoundError(f"{name} holds no study results (no summary.parquet, no parts)")
    directory = study_dir(results_root, name)
    if not _has_results(directory) and _has_results(study_dir(results_root, name.lower())):
        directory = study_dir(results_root, name.lower())  # study names are lower case
    if not _has_results(directory):
        known = studies_with_results(results_root)
        hint = f"; studies with results: {', '.join(known)}" if known else ""
        raise ResultsNotFoundError(
            f"no results for study {name!r} in {results_root}/; run `pipeline study {name}` "
            f"first{hint}"
        )
    return directory


def _sql_list(paths: list[Path]) -> str:
    quoted = ", ".join("'" + str(p).replace("'", "''") + "'" for p in paths)
    return f"[{quoted}]"


#: Statement kinds a sandboxed query may run: reading only (DuckDB files DESCRIBE, SHOW,
#: SUMMARIZE, VALUES, FROM-first and PIVOT with its values listed under SELECT). EXPLAIN
#: runs when the statement it explains is one of these.
READ_ONLY_STATEMENTS = ("SELECT",)
#: Seconds a query may run before it is stopped (``pipeline query --timeout``).
DEFAULT_TIMEOUT_S = 60.0


def _readable(path: Path) -> bool:
    """Whether a Parquet file's footer can be read; warns naming it when not."""
    try:
        pq.read_metadata(path)
    except (OSError, pa.ArrowException, ValueError) as error:
        warnings.warn(f"skipping unreadable file {path}: {error}", CorruptPartWarning, stacklevel=3)
        return False
    return True


def _sandbox(con: Any, files: list[Path]) -> None:
    """Let DuckDB read only ``files`` (the views' Parquet): no other file, no extension,
    no spilling to a temporary folder (DuckDB's default, ``.tmp`` under the working
    directory, would be writable), no settings once the views exist."""
    if files:
        con.execute(f"SET allowed_paths = {_sql_list([p.resolve() for p in files])}")
    con.execute("SET temp_directory = ''")
    con.execute("SET enable_external_access = false")
    con.execute("SET autoinstall_known_extensions = false")
    con.execute("SET autoload_known_extensions = false")


def _literal(value: object) -> str:
    """``value`` as a DuckDB literal of its type."""
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return f"{value}::BIGINT"
    if isinstance(value, float):
        return f"{value!r}::DOUBLE"
    if isinstance(value, list | tuple):  # a structured value (string.sections): stored as JSON
        import json

        return _literal(json.dumps(list(value), sort_keys=True, separators=(",", ":")))
    raise TypeError(f"a parameter default must be a number, text or a list, got {value!r}")


def _quoted(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _recorded_defaults(directory: Path) -> dict[str, object]:
    """The parameter defaults the study's manifest recorded ({} for older results)."""
    from pipeline.storage.manifest import read_manifest

    try:
        recorded = read_manifest(directory).get("parameter_defaults")
    except PipelineError:
        return {}
    return dict(recorded) if isinstance(recorded, dict) else {}


def _whole_state_views(con: Any, directory: Path, defaults: Mapping[str, object]) -> None:
    """Replace ``runs`` by the stored rows with every parameter, and add ``params``."""
    resolved = {**defaults, **_recorded_defaults(directory)}
    stored = {row[0] for row in con.execute("DESCRIBE _stored").fetchall()}
    present = [name for name in resolved if name in stored]
    absent = [name for name in resolved if name not in stored]
    filled = ", ".join(
        f"COALESCE({_quoted(n)}, {_literal(resolved[n])}) AS {_quoted(n)}" for n in present
    )
    constant = "".join(f", {_literal(resolved[n])} AS {_quoted(n)}" for n in absent)
    replace = f" REPLACE ({filled})" if present else ""
    con.execute(f"CREATE VIEW runs AS SELECT *{replace}{constant} FROM _stored")
    columns = ", ".join(_quoted(n) for n in resolved)
    con.execute(f"CREATE VIEW params AS SELECT run_id, {columns} FROM runs")


def connect(
    directory: Path, *, sandbox: bool = True, defaults: Mapping[str, object] | None = None
) -> Any:
    """An in-memory DuckDB connection with the views ``runs`` and ``timeseries``.

    With the parameters' ``defaults`` (name → value), ``runs`` holds every parameter of
    every run and a view ``params`` (``run_id`` and every parameter) is added: see the
    module's doc.

    ``runs`` reads ``summary.parquet`` when it is readable and at least as new as
    every part, else the parts themselves, deduplicated (a study running or
    interrupted). ``timeseries`` reads each stored run's histories from the file of
    the newest part that lists it (a copied part adds no rows); a file that cannot be
    read is skipped with a :class:`CorruptPartWarning` naming it. With ``sandbox``
    DuckDB may read the views' files only, write none, load no extension and change no
    setting afterwards.
    """
    import duckdb
    import pandas as pd

    directory = Path(directory)
    con = duckdb.connect(":memory:")
    summary = summary_path(directory)
    stored = "runs" if defaults is None else "_stored"
    use_summary = summary_is_current(directory) and _readable(summary)
    files = [p for p in timeseries_files(directory) if _readable(p)]
    if sandbox:
        _sandbox(con, [summary, *files] if use_summary else files)
    if use_summary:
        con.execute(f"CREATE VIEW {stored} AS SELECT * FROM read_parquet({_sql_list([summary])})")
    else:
        con.register("_parts", read_parts(directory))
        con.execute(f"CREATE VIEW {stored} AS SELECT * FROM _parts")
    if defaults is not None:
        _whole_state_views(con, directory, defaults)
    owners: dict[str, str] = {}  # run id -> timeseries file of the newest part listing it
    for part, table in scan_parts(directory, columns=["run_id"]):
        for run_id in table.column("run_id").to_pylist():
            owners[run_id] = str(timeseries_dir(directory) / part.name)
    if files:
        con.register(
            "_owners", pd.DataFrame({"file": list(owners.values()), "run_id": list(owners)})
        )
        con.execute(
            "CREATE VIEW timeseries AS SELECT t.* EXCLUDE (filename) FROM "
            f"read_parquet({_sql_list(files)}, union_by_name = true, filename = true) AS t "
            "SEMI JOIN _owners AS o ON t.filename = o.file AND t.run_id = o.run_id"
        )
    else:
        columns = ", ".join(f'NULL::DOUBLE AS "{c}"' for c in TIMESERIES_COLUMNS)
        con.execute(f"CREATE VIEW timeseries AS SELECT NULL::VARCHAR AS run_id, {columns} LIMIT 0")
    if sandbox:
        con.execute("SET lock_configuration = true")
    return con


def _one_line(error: Exception) -> str:
    lines = [line.strip() for line in str(error).splitlines()]
    return " ".join(line for line in lines if line and set(line) != {"^"})


def _explained(sql: str) -> str | None:
    """The statement an ``EXPLAIN [ANALYZE] [(options)]`` explains; None if it is not one."""
    import duckdb

    tokens = [(start, kind) for start, kind in duckdb.tokenize(sql)
              if kind != duckdb.token_type.comment]  # fmt: skip
    words = [(start, sql[start:].split(None, 1)[0].upper()) for start, _ in tokens]
    if not words or words[0][1] != "EXPLAIN":
        return None
    i = 1
    if i < len(words) and words[i][1].rstrip("(") in ("ANALYZE", "ANALYSE"):
        i += 1
    if i < len(words) and sql[words[i][0]] == "(":  # EXPLAIN (FORMAT json) ...
        depth = 0
        while i < len(words):
            depth += sql[words[i][0]] == "("
            depth -= sql[words[i][0]] == ")"
            i += 1
            if depth == 0:
                break
    return sql[words[i][0] :] if i < len(words) else ""


def check_read_only(con: Any, sql: str) -> None:
    """Refuse ``sql`` unless it is one reading statement (or EXPLAIN of one).

    DuckDB's own parser decides the statement's kind, so no wrapping (comments, CTEs,
    EXPLAIN ANALYZE, PREPARE, PIVOT's hidden CREATE TYPE) hides a write.

    Raises
    ------
    PipelineError
        ``SQL: …`` on one line naming what is not allowed.
    """
    statements = con.extract_statements(sql)
    if not statements:
        raise PipelineError("SQL: the query holds no statement (only comments?)")
    if len(statements) > 1:
        raise PipelineError(
            f"SQL: the query holds {len(statements)} statements; give one at a time"
        )
    kind = statements[0].type.name
    if kind == "EXPLAIN":
        inner = _explained(statements[0].query)
        inner_statements = con.extract_statements(inner) if inner else []
        if len(inner_statements) == 1 and inner_statements[0].type.name in READ_ONLY_STATEMENTS:
            return
        kind = f"EXPLAIN of {inner_statements[0].type.name if inner_statements else 'nothing'}"
    if kind not in READ_ONLY_STATEMENTS:
        hint = ("; list PIVOT's values (ON col IN (...)) to make it a plain read"
                if kind == "MULTI" else "")  # fmt: skip
        raise PipelineError(
            f"SQL: {kind} statements are not allowed; queries only read the study's views "
            f"(pass --unsafe-sql to lift the sandbox){hint}"
        )


def _run_interruptibly(con: Any, sql: str, timeout_s: float | None) -> pd.DataFrame | None:
    """``con.sql(sql)`` as a DataFrame, in a thread the caller interrupts.

    DuckDB holds the main thread inside C++ while it works, so neither Ctrl-C nor a
    time limit would be seen there; the query runs in a worker thread while this one
    waits in short steps, and an interrupt or the deadline calls ``con.interrupt()``.
    """
    import threading
    import time

    outcome: dict[str, Any] = {}

    def work() -> None:
        try:
            relation = con.sql(sql)
            outcome["frame"] = None if relation is None else relation.df()
        except BaseException as error:  # handed to the waiting thread
            outcome["error"] = error

    def stop() -> None:  # repeated: an interrupt before DuckDB starts work is lost
        for _ in range(100):
            con.interrupt()
            worker.join(0.05)
            if not worker.is_alive():
                return

    worker = threading.Thread(target=work, name="pipeline-query", daemon=True)
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.05)
            if deadline is not None and time.monotonic() > deadline and worker.is_alive():
                stop()
                raise PipelineError(
                    f"SQL: the query ran longer than its limit of {timeout_s:g} s and was "
                    "stopped (raise it with --timeout SECONDS)"
                )
    except KeyboardInterrupt:
        stop()
        raise
    if "error" in outcome:
        raise outcome["error"]
    return outcome.get("frame")


def query_results(
    directory: Path,
    sql: str,
    *,
    sandbox: bool = True,
    defaults: Mapping[str, object] | None = None,
    timeout_s: float | None = DEFAULT_TIMEOUT_S,
) -> pd.DataFrame | None:
    """Run ``sql`` over the study's views; None for a statement that returns no rows.

    ``defaults``: the parameters' defaults, for the whole state point in ``runs`` and
    the view ``params`` (see :func:`connect`).

    With ``sandbox`` (the default) only one reading statement (SELECT, WITH, DESCRIBE,
    SHOW, SUMMARIZE, VALUES, PIVOT with listed values, or EXPLAIN of one) runs, and
    only the views' files can be read; without it DuckDB may read and write any file
    the user can, attach databases and install extensions. A query running longer
    than ``timeout_s`` (None: no limit) or interrupted (Ctrl-C, SIGTERM) is stopped.

    Raises
    ------
    PipelineError
        ``SQL: <DuckDB's message on one line>`` for an invalid query, an empty one, one
        of several statements, one past its time limit or, sandboxed, a statement that
        would write or reach outside the study.
    """
    import duckdb

    if not sql.strip():
        raise PipelineError(
            'SQL: the query is empty; give one statement, e.g. "SELECT count(*) FROM runs"'
        )
    if timeout_s is not None and not (math.isfinite(timeout_s) and timeout_s > 0):
        raise PipelineError(f"--timeout: {timeout_s:g} is not a positive number of seconds")
    con = connect(directory, sandbox=sandbox, defaults=defaults)
    try:
        if sandbox:
            check_read_only(con, sql)
        elif len(con.extract_statements(sql)) > 1:
            raise PipelineError("SQL: the query holds several statements; give one at a time")
        return _run_interruptibly(con, sql, timeout_s)
    except duckdb.Error as error:
        raise PipelineError(f"SQL: {_one_line(error)}") from None
    finally:
        with contextlib.suppress(duckdb.Error):  # busy: a worker that would not stop
            con.close()
