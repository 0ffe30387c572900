"""``pipeline query NAME "SQL" [--csv]``: DuckDB over a study's ``runs`` and ``timeseries``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

#: Rows the table output shows at most (CSV output has no limit).
MAX_TABLE_ROWS = 1000


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "query",
        help="SQL (DuckDB) over a study's results",
        description=(
            "Run one SQL query with DuckDB over a study's results: the view `runs` "
            "(one row per run: run_id, status, error, elapsed_s, n_steps, n_rhs, the "
            'study\'s parameters under their dotted names - quote them: "rock.wob_kn" - '
            "and the metrics) and the view `timeseries` (run_id, t_s and the histories)."
        ),
    )
    parser.add_argument("name", help="study name (results/NAME/) or a results directory")
    parser.add_argument("sql", metavar="SQL", help='the query, e.g. "SELECT count(*) FROM runs"')
    parser.add_argument("--csv", action="store_true", help="print CSV instead of a table")
    parser.add_argument(
        "--results", type=Path, default=Path("results"), metavar="DIR",
        help="folder holding the studies' results (default: results)",
    )  # fmt: skip
    parser.set_defaults(func=run)


def resolve_study_dir(name: str, results: Path) -> Path:
    """``results/NAME``, or NAME itself when it is a directory holding results."""
    from pipeline.errors import PipelineError
    from pipeline.storage import part_files, study_dir, summary_path

    candidate = Path(name)
    if candidate.is_dir() and (summary_path(candidate).is_file() or part_files(candidate)):
        return candidate
    if "/" in name or "\\" in name:
        raise PipelineError(f"{name} holds no study results (no summary.parquet, no parts)")
    directory = study_dir(results, name)
    if not summary_path(directory).is_file() and not part_files(directory):
        raise PipelineError(
            f"no results for study {name!r} in {results}/; run `pipeline study {name}` first"
        )
    return directory


def _one_line(error: Exception) -> str:
    lines = [line.strip() for line in str(error).splitlines()]
    return " ".join(line for line in lines if line and set(line) != {"^"})


def connect(directory: Path) -> Any:
    """An in-memory DuckDB connection with the views ``runs`` and ``timeseries``.

    ``runs`` reads ``summary.parquet`` when it is at least as new as every part,
    else the parts themselves (a study still running or interrupted).
    """
    import duckdb

    from pipeline.storage import (
        TIMESERIES_COLUMNS,
        part_files,
        read_parts,
        summary_path,
        timeseries_files,
    )

    con = duckdb.connect(":memory:")
    summary = summary_path(directory)
    parts = part_files(directory)
    newest_part = max((p.stat().st_mtime for p in parts), default=0.0)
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


def _sql_list(paths: list[Path]) -> str:
    quoted = ", ".join("'" + str(p).replace("'", "''") + "'" for p in paths)
    return f"[{quoted}]"


def run(args: argparse.Namespace) -> int:
    import duckdb

    from pipeline.errors import PipelineError

    directory = resolve_study_dir(args.name, args.results)
    con = connect(directory)
    try:
        relation = con.sql(args.sql)
        frame = None if relation is None else relation.df()
    except duckdb.Error as error:
        raise PipelineError(f"SQL: {_one_line(error)}") from None
    finally:
        con.close()
    if frame is None:
        return 0
    if args.csv:
        frame.to_csv(sys.stdout, index=False)
        return 0
    shown = frame.head(MAX_TABLE_ROWS)
    print(shown.to_string(index=False) if len(frame.columns) else "(no columns)")
    rows = len(frame)
    if rows > len(shown):
        print(f"({len(shown)} of {rows} rows shown; use --csv or LIMIT)")
    else:
        print(f"({rows} row{'s' if rows != 1 else ''})")
    return 0
