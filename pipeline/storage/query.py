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


#: Statement kinds a sandboxed query may run: reading only.
READ_ONLY_STATEMENTS = ("SELECT", "EXPLAIN")


def _readable(path: Path) -> bool:
    """Whether a Parquet file's footer can be read; warns naming it when not."""
    try:
        pq.read_metadata(path)
    except (OSError, pa.ArrowException, ValueError) as error:
        warnings.warn(f"skipping unreadable file {path}: {error}", CorruptPartWarning, stacklevel=3)
        return False
    return True


def _sandbox(con: Any, directory: Path) -> None:
    """Let DuckDB read only inside ``directory``: no other file, no extension, no settings."""
    con.execute(f"SET allowed_directories = {_sql_list([directory.resolve()])}")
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
    raise TypeError(f"a parameter default must be a number or text, got {value!r}")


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
    DuckDB may read files under ``directory`` only, load no extension and change no
    setting afterwards.
    """
    import duckdb
    import pandas as pd

    directory = Path(directory)
    con = duckdb.connect(":memory:")
    if sandbox:
        _sandbox(con, directory)
    summary = summary_path(directory)
    stored = "runs" if defaults is None else "_stored"
    if summary_is_current(directory) and _readable(summary):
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
    files = [p for p in timeseries_files(directory) if _readable(p)]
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


def query_results(
    directory: Path,
    sql: str,
    *,
    sandbox: bool = True,
    defaults: Mapping[str, object] | None = None,
) -> pd.DataFrame | None:
    """Run ``sql`` over the study's views; None for a statement that returns no rows.

    ``defaults``: the parameters' defaults, for the whole state point in ``runs`` and
    the view ``params`` (see :func:`connect`).

    With ``sandbox`` (the default) only reading statements (SELECT, WITH, DESCRIBE,
    SHOW, SUMMARIZE, EXPLAIN) run, and only files of the study can be read; without
    it DuckDB may read and write any file the user can, attach databases and
    install extensions.

    Raises
    ------
    PipelineError
        ``SQL: <DuckDB's message on one line>`` for an invalid query, an empty one or,
        sandboxed, a statement that would write or reach outside the study.
    """
    import duckdb

    if not sql.strip():
        raise PipelineError(
            'SQL: the query is empty; give one statement, e.g. "SELECT count(*) FROM runs"'
        )
    con = connect(directory, sandbox=sandbox, defaults=defaults)
    try:
        statements = con.extract_statements(sql)
        if not statements:
            raise PipelineError("SQL: the query holds no statement (only comments?)")
        if sandbox:
            for statement in statements:
                kind = statement.type.name
                if kind not in READ_ONLY_STATEMENTS:
                    raise PipelineError(
                        f"SQL: {kind} statements are not allowed; queries only read the "
                        "study's views (pass --unsafe-sql to lift the sandbox)"
                    )
        relation = con.sql(sql)
        return None if relation is None else relation.df()
    except duckdb.Error as error:
        raise PipelineError(f"SQL: {_one_line(error)}") from None
    finally:
        con.close()
