"""Keeping a study directory consistent between invocations: lock, repair, retract."""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pipeline.errors import PipelineError
from pipeline.storage.atomic import atomic_write_table, remove_temp_files
from pipeline.storage.layout import (
    CORRUPT_SUFFIX,
    LOCK_FILE,
    PART_GLOB,
    part_files,
    parts_dir,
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


def _run_ids(path: Path) -> set[str] | None:
    try:
        return set(pq.read_table(path, columns=["run_id"]).column("run_id").to_pylist())
    except (OSError, pa.ArrowException, ValueError, KeyError):
        return None


def _keep_rows(path: Path, keep: set[str]) -> None:
    """Rewrite ``path`` with only the rows whose run id is in ``keep`` (delete it if none)."""
    table = pq.read_table(path)
    mask = pc.is_in(table.column("run_id"), value_set=pa.array(sorted(keep), type=pa.string()))
    kept = table.filter(mask)
    if kept.num_rows == table.num_rows:
        return
    if kept.num_rows == 0:
        path.unlink()
    else:
        atomic_write_table(path, kept)


def repair(directory: Path) -> None:
    """Bring a study directory a killed or broken writer left back to a consistent state.

    Removes temporary files; moves aside (``*.corrupt``) unreadable parts, and
    unreadable timeseries files together with their parts, so those runs are
    recomputed; deletes timeseries files without a part and timeseries rows of run
    ids their part does not list. Call it only while holding :func:`study_lock`.
    """
    remove_temp_files(directory)
    listed: dict[str, set[str]] = {}
    for part in part_files(directory):
        ids = _run_ids(part)
        if ids is None:
            _quarantine(part, "unreadable")
        else:
            listed[part.name] = ids
    for path in sorted(timeseries_dir(directory).glob(PART_GLOB)):
        ids = listed.get(path.name)
        if ids is None:
            path.unlink()
            continue
        stored = _run_ids(path)
        if stored is None:
            _quarantine(path, "unreadable timeseries")
            _quarantine(parts_dir(directory) / path.name, "its timeseries are unreadable")
        elif not stored <= ids:
            _keep_rows(path, ids)


def retract(directory: Path, run_ids: Iterable[str]) -> int:
    """Forget stored runs so they are recomputed; returns how many rows were removed.

    Parts are rewritten first (each atomically), so a kill part-way leaves every run
    either stored or to be recomputed; :func:`repair` then drops their histories.
    """
    drop = set(run_ids)
    removed = 0
    for part in part_files(directory):
        ids = _run_ids(part)
        if ids is None or not ids & drop:
            continue
        removed += len(ids & drop)
        _keep_rows(part, ids - drop)
    repair(directory)
    return removed
