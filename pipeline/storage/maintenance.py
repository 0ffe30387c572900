"""Keeping a study directory consistent between invocations: lock, repair, retract."""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path

import pyarrow as pa

from pipeline.errors import PipelineError
from pipeline.storage.atomic import (
    atomic_write_table,
    file_sha256,
    read_verified,
    remove_temp_files,
)
from pipeline.storage.commit import part_meta, with_part_meta
from pipeline.storage.layout import (
    CORRUPT_SUFFIX,
    LOCK_FILE,
    PART_GLOB,
    manifest_path,
    part_files,
    study_file_path,
    summary_path,
    timeseries_dir,
)
from pipeline.storage.parts import CorruptPartWarning

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX: no locking
    fcntl = None  # type: ignore[assignment]


@contextlib.contextmanager
def study_lock(directory: Path) -> Iterator[None]:
    """Hold an exclusive lock on a study directory (released on exit, even on SIGKILL).

    Raises
    ------
    PipelineError
        If another process holds it.
    """
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / LOCK_FILE, "a+") as handle:
        if fcntl is not None:
            try:
                fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise PipelineError(
                    f"{directory} is in use by another `pipeline study`; wait for it to finish"
                ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        try:
            yield
        finally:
            if fcntl is not None:
                fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


def _quarantine(path: Path, why: str) -> None:
    warnings.warn(
        f"moving aside {path} ({why}); its runs will be recomputed",
        CorruptPartWarning,
        stacklevel=3,
    )
    with contextlib.suppress(FileNotFoundError):
        os.replace(path, path.with_name(path.name + CORRUPT_SUFFIX))


def _metadata_damage(path: Path, text: bool) -> str:
    """Why ``path`` (present) cannot serve as the study's metadata file ("" when it can)."""
    if not path.is_file():
        return "not a regular file"
    if text:
        try:
            path.read_bytes().decode("utf-8")
        except UnicodeDecodeError:
            return "not UTF-8 text"
    return ""


def _set_aside_damaged_metadata(directory: Path) -> None:
    """Move a damaged ``manifest.json``, ``study.yaml`` or ``summary.parquet`` aside.

    Each is rebuilt from the parts at the end of the run (the parts hold every stored
    run), so nothing is lost; the damaged one is kept as ``NAME.corrupt`` (numbered when
    that name is taken) for whoever wants to look.
    """
    for path, text in ((manifest_path(directory), True), (study_file_path(directory), True),
                       (summary_path(directory), False)):  # fmt: skip
        if not (path.exists() or path.is_symlink()):
            continue
        why = _metadata_damage(path, text)
        if not why:
            continue
        target = path.with_name(path.name + CORRUPT_SUFFIX)
        number = 1
        while target.exists() or target.is_symlink():
            number += 1
            target = path.with_name(f"{path.name}{CORRUPT_SUFFIX}.{number}")
        warnings.warn(
            f"moving aside {path} ({why}) as {target.name}; it is rebuilt from the stored runs",
            CorruptPartWarning,
            stacklevel=3,
        )
        os.replace(path, target)


def verified_table(path: Path) -> pa.Table | None:
    """The whole table of ``path`` with every page checksum checked, or None if damaged."""
    try:
        table = read_verified(path)
    except (OSError, pa.ArrowException, ValueError):
        return None
    return table if "run_id" in table.column_names else None


def run_ids_of(table: pa.Table) -> set[str]:
    return set(table.column("run_id").to_pylist())


def filter_runs(table: pa.Table, keep: set[str]) -> pa.Table:
    import pyarrow.compute as pc  # 0.1 s to import, and only a rewrite needs it

    mask = pc.is_in(table.column("run_id"), value_set=pa.array(sorted(keep), type=pa.string()))
    return table.filter(mask)


def rewrite_part(path: Path, table: pa.Table, keep: set[str]) -> None:
    """Rewrite part ``path`` with only the rows of ``keep`` (delete it if none), atomically."""
    kept = filter_runs(table, keep)
    if kept.num_rows == table.num_rows:
        return
    if kept.num_rows == 0:
        path.unlink()
        return
    meta = part_meta(table)
    if meta is not None:  # the histories file is trimmed to match by repair()
        meta = {**meta, "timeseries_runs": sorted(set(meta["timeseries_runs"]) & keep)}
    atomic_write_table(path, with_part_meta(kept, meta))


def _check_histories(directory: Path, part: Path, table: pa.Table) -> str:
    """Why the histories ``part`` vouches for cannot be trusted ("" if they can).

    Trims the timeseries file to the runs the part lists (re-recording its checksum).
    """
    path = timeseries_dir(directory) / part.name
    meta = part_meta(table)
    expected = set(meta["timeseries_runs"]) if meta else None
    if not path.is_file():
        return "its timeseries file is missing" if expected else ""
    if meta is not None and meta.get("timeseries_sha256"):
        if file_sha256(path) != meta["timeseries_sha256"]:
            return "its timeseries file does not match the checksum the part recorded"
    stored_table = verified_table(path)
    if stored_table is None:
        return "its timeseries file is unreadable"
    stored = run_ids_of(stored_table)
    listed = run_ids_of(table) if expected is None else expected
    if expected is not None and not expected <= stored:
        return f"its timeseries file lacks {len(expected - stored)} of the runs' histories"
    if not stored <= listed:
        digest = atomic_write_table(path, filter_runs(stored_table, listed))
        if meta is not None:
            atomic_write_table(part, with_part_meta(table, {**meta, "timeseries_sha256": digest}))
    return ""


def repair(directory: Path) -> None:
    """Bring a study directory a killed or broken writer left back to a consistent state.

    Removes temporary files. Reads every part whole, checking its page checksums, and
    the timeseries file it vouches for against the SHA-256 it recorded; a damaged or
    missing file moves aside (``*.corrupt``) with its part, so those runs are
    recomputed. A run id stored in two parts is kept in the newest only. Deletes
    timeseries files without a part and timeseries rows of run ids their part does
    not list. Call it only while holding :func:`study_lock`.
    """
    remove_temp_files(directory)
    _set_aside_damaged_metadata(directory)
    tables: dict[Path, pa.Table] = {}
    for part in part_files(directory):
        table = verified_table(part)
        if table is None:
            _quarantine(part, "unreadable or damaged")
        else:
            tables[part] = table
    newer: set[str] = set()
    for part in sorted(tables, reverse=True):  # newest first: a duplicated run id stays there
        ids = run_ids_of(tables[part])
        if ids & newer:
            rewrite_part(part, tables[part], ids - newer)
            table = verified_table(part) if part.is_file() else None
            if table is None:
                del tables[part]
                continue
            tables[part] = table
        newer |= ids
    for part, table in tables.items():
        why = _check_histories(directory, part, table)
        if why:
            _quarantine(timeseries_dir(directory) / part.name, why)
            _quarantine(part, why)
    names = {p.name for p in part_files(directory)}
    for path in sorted(timeseries_dir(directory).glob(PART_GLOB)):
        if path.name not in names:
            path.unlink()


def retract(directory: Path, run_ids: Iterable[str]) -> int:
    """Forget stored runs so they are recomputed; returns how many rows were removed.

    Parts are rewritten first (each atomically), so a kill part-way leaves every run
    either stored or to be recomputed; :func:`repair` then drops their histories.
    """
    drop = set(run_ids)
    removed = 0
    for part in part_files(directory):
        table = verified_table(part)
        if table is None:
            continue
        ids = run_ids_of(table)
        if ids & drop:
            removed += len(ids & drop)
            rewrite_part(part, table, ids - drop)
    repair(directory)
    return removed
