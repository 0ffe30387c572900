"""Arrow columns built from their buffers, as ``pa.array`` would build them, without pandas.

``pa.array`` asks pyarrow's pandas shim whether its argument is a pandas object, and
the first such question imports pandas and ``pyarrow.compute``: about half a second
of CPU in a study's parent, which needs neither, while the workers want both cores.
These builders give the same arrays (same type, same values, same nulls) for the
values a run row or a history holds, and hand anything else to ``pa.array``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np
import pyarrow as pa

_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1
#: A string array's int32 offsets address this many bytes at most.
_STRING_BYTES_MAX = 2**31 - 1


def float_array(values: np.ndarray) -> pa.Array:
    """A float64 array of ``values`` (NaN stays a value, not a null, as from numpy)."""
    data = np.ascontiguousarray(values, dtype=np.float64)
    return pa.Array.from_buffers(pa.float64(), data.size, [None, pa.py_buffer(data)])


def repeated_strings(values: Sequence[str], counts: Sequence[int]) -> pa.Array:
    """A string array holding ``values[i]`` ``counts[i]`` times each, in order."""
    encoded = [value.encode("utf-8") for value in values]
    sizes = np.repeat(np.array([len(e) for e in encoded], dtype=np.int64), counts)
    offsets = np.zeros(sizes.size + 1, dtype=np.int64)
    np.cumsum(sizes, out=offsets[1:])
    if offsets[-1] > _STRING_BYTES_MAX:  # past int32 offsets: pyarrow's own chunking
        return pa.array(list(values), type=pa.string()).take(
            pa.array(np.repeat(np.arange(len(values)), counts), type=pa.int64())
        )
    data = b"".join(e * int(n) for e, n in zip(encoded, counts, strict=True))
    return _strings(sizes.size, offsets, data, None)


def _validity(present: np.ndarray) -> tuple[pa.Buffer | None, int]:
    nulls = int(present.size - np.count_nonzero(present))
    if nulls == 0:
        return None, 0
    return pa.py_buffer(np.packbits(present, bitorder="little")), nulls


def _strings(
    n: int, offsets: np.ndarray, data: bytes, validity: pa.Buffer | None, nulls: int = 0
) -> pa.Array:
    small = offsets.astype(np.int32)
    buffers = [validity, pa.py_buffer(small), pa.py_buffer(data)]
    return pa.Array.from_buffers(pa.string(), n, buffers, null_count=nulls)


def column_array(values: Sequence[object]) -> pa.Array:
    """``pa.array(list(values))`` for a column of None, bool, int, float or str values.

    The type is inferred as pyarrow infers it: all None → null; bools → bool; ints →
    int64; ints and floats → float64; strings → string; None is a null of any of them.
    Any other mix (numpy scalars, bools with numbers, huge ints, …) goes to ``pa.array``.
    """
    kinds = {type(v) for v in values}
    kinds.discard(type(None))
    n = len(values)
    present = np.fromiter((v is not None for v in values), dtype=bool, count=n)
    if not kinds:
        return pa.nulls(n)
    if kinds == {bool}:
        bits = np.fromiter((v is True for v in values), dtype=bool, count=n)
        validity, nulls = _validity(present)
        data = pa.py_buffer(np.packbits(bits, bitorder="little"))
        return pa.Array.from_buffers(pa.bool_(), n, [validity, data], null_count=nulls)
    if kinds <= {int, float}:
        numbers = cast("Sequence[float | None]", values)
        dtype: type[np.generic] = np.float64
        arrow_type = pa.float64()
        if kinds == {int}:
            if not all(_INT64_MIN <= v <= _INT64_MAX for v in numbers if v is not None):
                return pa.array(list(values))
            dtype, arrow_type = np.int64, pa.int64()
        data = np.fromiter((0 if v is None else v for v in numbers), dtype=dtype, count=n)
        validity, nulls = _validity(present)
        return pa.Array.from_buffers(
            arrow_type, n, [validity, pa.py_buffer(data)], null_count=nulls
        )
    if kinds == {str}:
        texts = cast("Sequence[str | None]", values)
        encoded = [b"" if v is None else v.encode("utf-8") for v in texts]
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.fromiter(map(len, encoded), dtype=np.int64, count=n), out=offsets[1:])
        if offsets[-1] > _STRING_BYTES_MAX:
            return pa.array(list(values))
        validity, nulls = _validity(present)
        return _strings(n, offsets, b"".join(encoded), validity, nulls)
    return pa.array(list(values))


def integers_as_floats(column: pa.ChunkedArray) -> pa.Array:
    """An integer column as float64, its nulls NaN (``column.to_numpy()`` imports pandas)."""
    pieces = []
    for chunk in column.chunks:
        n, offset = len(chunk), chunk.offset
        validity, values = chunk.buffers()[:2]
        numpy_type = np.dtype(chunk.type.to_pandas_dtype())
        data = np.frombuffer(values, dtype=numpy_type, count=offset + n)[offset:]
        floats = data.astype(np.float64)
        if validity is not None and chunk.null_count:
            bits = np.unpackbits(np.frombuffer(validity, dtype=np.uint8), bitorder="little")
            floats[~bits[offset : offset + n].astype(bool)] = np.nan
        pieces.append(floats)
    return float_array(np.concatenate(pieces) if pieces else np.empty(0))


def table_of(columns: dict[str, pa.Array]) -> pa.Table:
    """``pa.table(columns)`` for a dict of arrays (``pa.table`` asks about pandas too)."""
    return pa.Table.from_arrays(list(columns.values()), names=list(columns))
