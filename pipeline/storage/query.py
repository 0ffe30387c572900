"""SQL over a study's results with DuckDB: the views ``runs`` and ``timeseries``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.errors import PipelineError
from pipeline.storage.layout import (
    ResultsNotFoundError,
    part_files,
    study_dir,
    summary_path,
    timeseries_files,
)
from pipeline.storage.parts import read_parts
from pipeline.storage.timeseries import TIMESERIES_COLUMNS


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


def connect(directory: Path) -> Any:
    """An in-memory DuckDB connection with the views ``runs`` and ``timeseries``.

    ``runs`` reads ``summary.parquet`` when it is at least as new as every part,
    else the parts themselves, deduplicated (a study running or interrupted).
    ``timeseries`` reads the timeseries files whose part exists.
    """
    import duckdb

    con = duckdb.connect(":memory:")
    summary = summary_path(directory)
    newest_part = max((p.stat().st_mtime for p in part_files(directory)), default=0.0)
    if summary.is_file() and summary.stat().st_mtime >= newest_part:
        con.execute(f"CREATE VIEW runs AS SELECT * FROM read_parquet({_sql_list([summary])})")
    else:
        con.register("_parts", read_parts(directory))
        con.execute("CREATE VIEW runs AS SELECT * FROM _parts")
    files = timeseries_files(directory)
    if files:
        con.execute(
            "CREATE VIEW timeseries AS SELECT * FROM "
            f"read_parquet({_sql_list(files)}, union_by_name = true)"
        )
    else:
        columns = ", ".join(f'NULL::DOUBLE AS "{c}"' for c in TIMESERIES_COLUMNS)
        con.execute(f"CREATE VIEW timeseries AS SELECT NULL::VARCHAR AS run_id, {columns} LIMIT 0")
    return con


def _one_line(error: Exception) -> str:
    lines = [line.strip() for line in str(error).splitlines()]
    return " ".join(line for line in lines if line and set(line) != {"^"})


def query_results(directory: Path, sql: str) -> pd.DataFrame | None:
    """Run ``sql`` over the study's views; None for a statement that returns no rows.

    Raises
    ------
    PipelineError
        ``SQL: <DuckDB's message on one line>`` for an invalid query.
    """
    import duckdb

    con = connect(directory)
    try:
        relation = con.sql(sql)
        return None if relation is None else relation.df()
    except duckdb.Error as error:
        raise PipelineError(f"SQL: {_one_line(error)}") from None
    finally:
        con.close()
