"""Atomic file writes: a reader sees the old file, the new file, or no file; never a part of one.

Each write goes to a hidden temporary name in the target's directory, is flushed and
fsynced, then renamed over the target with :func:`os.replace` (atomic on POSIX within
one file system); the directory is fsynced so the rename survives a power cut.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

if TYPE_CHECKING:  # pyarrow loads at the first table written or read, not with the module
    import pyarrow as pa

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


def atomic_write_table(path: Path | str, table: pa.Table) -> str:
    """Write ``table`` as a Parquet file (zstd, CRC32 per page) to ``path`` atomically.

    Float columns are stored byte-stream-split, not dictionary-encoded: dictionaries
    of nearly unique doubles cost ten times the write time and compress worse. Every
    data page carries a checksum that :func:`read_verified` checks.

    Returns
    -------
    str
        The SHA-256 (hex) of the bytes written, for a record that must vouch for the file.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    others = [f.name for f in table.schema if not pa.types.is_floating(f.type)]
    sink = pa.BufferOutputStream()
    pq.write_table(
        table,
        sink,
        compression="zstd",
        use_dictionary=others,
        use_byte_stream_split=floats or False,
        write_page_checksum=True,
    )
    data = sink.getvalue().to_pybytes()
    atomic_write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


def read_verified(path: Path | str, columns: list[str] | None = None) -> pa.Table:
    """Read a whole Parquet file, checking every page's checksum, then keep ``columns``.

    Reading every column (not only the ones asked for) is what finds a damaged page
    anywhere in the file. Raises ``OSError``, ``pyarrow.ArrowException`` or ``ValueError``.
    """
    import pyarrow.parquet as pq

    # ParquetFile, not read_table: read_table goes through pyarrow.dataset, which
    # imports pandas (half a second) into a study's parent that needs none.
    with pq.ParquetFile(path, page_checksum_verification=True) as parquet:
        table = parquet.read()
    return table.select(columns) if columns else table


def file_sha256(path: Path | str) -> str:
    """SHA-256 (hex) of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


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
