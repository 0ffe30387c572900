"""Atomic file writes: a reader sees the old file, the new file, or no file; never a part of one.

Each write goes to a hidden temporary name in the target's directory, is flushed and
fsynced, then renamed over the target with :func:`os.replace` (atomic on POSIX within
one file system); the directory is fsynced so the rename survives a power cut.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

import pyarrow as pa
import pyarrow.parquet as pq

TEMP_SUFFIX = ".tmp"


def temp_name(path: Path) -> Path:
    """A hidden, unique temporary sibling of ``path`` (``.<name>.<pid>.<rand>.tmp``)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}{TEMP_SUFFIX}")


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # some platforms cannot open directories; the rename is still atomic
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(path: Path | str) -> Iterator[BinaryIO]:
    """Open a temporary file for binary writing that replaces ``path`` on success.

    On an exception the temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_name(path)
    try:
        with open(tmp, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def atomic_write_bytes(path: Path | str, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path) as handle:
        handle.write(data)


def atomic_write_text(path: Path | str, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_table(path: Path | str, table: pa.Table) -> None:
    """Write ``table`` as a Parquet file (zstd) to ``path`` atomically.

    Float columns are stored byte-stream-split, not dictionary-encoded: dictionaries
    of nearly unique doubles cost ten times the write time and compress worse.
    """
    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    others = [f.name for f in table.schema if not pa.types.is_floating(f.type)]
    with atomic_open(path) as handle:
        pq.write_table(
            table,
            handle,
            compression="zstd",
            use_dictionary=others,
            use_byte_stream_split=floats or False,
        )


def remove_temp_files(directory: Path) -> list[Path]:
    """Delete the temporary files a killed writer left under ``directory`` (recursively).

    Only call this while no other process writes into ``directory``.
    """
    removed = []
    for tmp in Path(directory).rglob(f".*{TEMP_SUFFIX}"):
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
            removed.append(tmp)
    return removed
