"""A minimal Apache Parquet codec for tables of float64 columns, with NumPy alone: ctc's record files.

What it writes is a plain Parquet file that pandas (``pandas.read_parquet``, with pyarrow or
fastparquet), polars, DuckDB, R's arrow and MATLAB (``parquetread``, R2019a and later) open as a
table with the given column names: one row group per :data:`ROW_GROUP_ROWS` rows, each column a
single data page of little-endian doubles, ``REQUIRED`` (no nulls, so no definition levels),
``PLAIN`` encoding, no compression (simulated doubles barely compress, and the writer costs one
memory copy per column), and string key/value metadata. The footer is the ``FileMetaData`` of
the Parquet format's Thrift definition, in Thrift's compact protocol.

:func:`read_parquet` reads exactly such files (whatever wrote them); a file with other encodings,
compression, nulls or types (a record re-saved by pandas, say) is read through pyarrow when it is
installed, and refused with that hint otherwise.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["ROW_GROUP_ROWS", "ParquetError", "read_parquet", "write_parquet"]

#: Rows per row group (each column's page is then at most 8 MiB).
ROW_GROUP_ROWS = 1 << 20
MAGIC = b"PAR1"

# Thrift compact protocol type codes.
_BOOL_TRUE, _BOOL_FALSE, _BYTE, _I16, _I32, _I64, _DOUBLE, _BINARY, _LIST, _SET, _MAP, _STRUCT = range(1, 13)
# parquet.thrift enumerations used here.
_TYPE_DOUBLE, _REQUIRED, _PLAIN, _RLE, _UNCOMPRESSED, _DATA_PAGE = 5, 0, 0, 3, 0, 0


class ParquetError(ValueError):
    """A file that is not Parquet, or not a table of float64 columns this codec reads."""


class _Truncated(ParquetError):
    """Thrift data that ends early."""


# --- Thrift compact protocol: writing ---------------------------------------------------------------


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        byte = n & 0x7F
        n >>= 7
        if n:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def _zigzag(n: int) -> int:
    return (n << 1) ^ (n >> 63)


def _value(ctype: int, value: Any) -> bytes:
    if ctype in (_I16, _I32, _I64):
        return _varint(_zigzag(int(value)))
    if ctype == _BINARY:
        data = value.encode("utf-8") if isinstance(value, str) else bytes(value)
        return _varint(len(data)) + data
    if ctype == _STRUCT:
        return bytes(value)  # encoded by _struct
    if ctype == _LIST:
        etype, items = value
        head = bytes([len(items) << 4 | etype]) if len(items) < 15 else bytes([0xF0 | etype]) + _varint(len(items))
        return head + b"".join(_value(etype, item) for item in items)
    raise ParquetError(f"thrift type {ctype} is not written here")


def _struct(fields: Sequence[tuple[int, int, Any]]) -> bytes:
    """A Thrift struct of (field id, type, value) in increasing id order; None values are left out."""
    out, last = bytearray(), 0
    for fid, ctype, value in fields:
        if value is None:
            continue
        delta = fid - last
        out += bytes([delta << 4 | ctype]) if 0 < delta <= 15 else bytes([ctype]) + _varint(_zigzag(fid))
        out += _value(ctype, value)
        last = fid
    out.append(0)
    return bytes(out)


# --- Thrift compact protocol: reading ---------------------------------------------------------------


def _read_varint(buf: bytes, pos: int) -> tuple[int, int]:
    shift = result = 0
    while True:
        if pos >= len(buf):
            raise _Truncated("truncated metadata")
        byte = buf[pos]
        pos += 1
        result |= (byte & 0x7F) << shift
        if not byte & 0x80:
            return result, pos
        shift += 7


def _read_int(buf: bytes, pos: int) -> tuple[int, int]:
    n, pos = _read_varint(buf, pos)
    return (n >> 1) ^ -(n & 1), pos


def _read_value(buf: bytes, pos: int, ctype: int) -> tuple[Any, int]:
    if ctype in (_BYTE, _DOUBLE, _LIST, _SET, _MAP) and pos + (8 if ctype == _DOUBLE else 1) > len(buf):
        raise _Truncated("truncated metadata")
    if ctype in (_BOOL_TRUE, _BOOL_FALSE):
        return ctype == _BOOL_TRUE, pos
    if ctype == _BYTE:
        return struct.unpack_from("<b", buf, pos)[0], pos + 1
    if ctype in (_I16, _I32, _I64):
        return _read_int(buf, pos)
    if ctype == _DOUBLE:
        return struct.unpack_from("<d", buf, pos)[0], pos + 8
    if ctype == _BINARY:
        n, pos = _read_varint(buf, pos)
        if pos + n > len(buf):
            raise _Truncated("truncated metadata")
        return bytes(buf[pos : pos + n]), pos + n
    if ctype in (_LIST, _SET):
        head = buf[pos]
        pos += 1
        size, etype = head >> 4, head & 0x0F
        if size == 15:
            size, pos = _read_varint(buf, pos)
        items = []
        for _ in range(size):
            if etype in (_BOOL_TRUE, _BOOL_FALSE):  # a bool element is one byte
                items.append(buf[pos] == 1)
                pos += 1
            else:
                item, pos = _read_value(buf, pos, etype)
                items.append(item)
        return items, pos
    if ctype == _MAP:
        size, pos = _read_varint(buf, pos)
        if not size:
            return {}, pos
        kinds = buf[pos]
        pos += 1
        out = {}
        for _ in range(size):
            key, pos = _read_value(buf, pos, kinds >> 4)
            out[key], pos = _read_value(buf, pos, kinds & 0x0F)
        return out, pos
    if ctype == _STRUCT:
        return _read_struct(buf, pos)
    raise ParquetError(f"unknown thrift type {ctype}")


def _read_struct(buf: bytes, pos: int) -> tuple[dict[int, Any], int]:
    fields: dict[int, Any] = {}
    last = 0
    while True:
        if pos >= len(buf):
            raise _Truncated("truncated metadata")
        head = buf[pos]
        pos += 1
        if head == 0:
            return fields, pos
        ctype, delta = head & 0x0F, head >> 4
        if delta:
            fid = last + delta
        else:
            fid, pos = _read_int(buf, pos)
        fields[fid], pos = _read_value(buf, pos, ctype)
        last = fid


# --- the file ---------------------------------------------------------------------------------------


def write_parquet(
    file: IO[bytes],
    columns: Sequence[tuple[str, np.ndarray]],
    metadata: Mapping[str, str] | None = None,
    created_by: str = "ctc",
) -> None:
    """Write a table of float64 columns as Parquet to a binary stream.

    Args:
        file: a binary stream open for writing at its start (``tell()`` = 0).
        columns: (name, values) pairs, values of shape (rows,) each (strided views are fine: a row
            group's slice of a column is copied once, never the whole table).
        metadata: the file's key/value metadata.
        created_by: the writer named in the file.

    Raises:
        ParquetError: columns of different lengths or not 1-D.
    """
    rows = len(columns[0][1]) if columns else 0
    for name, values in columns:
        if np.ndim(values) != 1 or len(values) != rows:
            raise ParquetError(f"column {name!r}: expected shape ({rows},), got {np.shape(values)}")
    file.write(MAGIC)
    offset = len(MAGIC)
    groups = []
    for ordinal, start in enumerate(range(0, rows, ROW_GROUP_ROWS)):
        stop = min(start + ROW_GROUP_ROWS, rows)
        n = stop - start
        chunks, first = [], offset
        for name, values in columns:
            data = np.ascontiguousarray(values[start:stop], dtype="<f8")
            page = _struct([
                (1, _I32, _DATA_PAGE), (2, _I32, data.nbytes), (3, _I32, data.nbytes),
                (5, _STRUCT, _struct([(1, _I32, n), (2, _I32, _PLAIN), (3, _I32, _RLE), (4, _I32, _RLE)])),
            ])  # fmt: skip
            file.write(page)
            file.write(data.data)
            size = len(page) + data.nbytes
            meta = _struct([
                (1, _I32, _TYPE_DOUBLE), (2, _LIST, (_I32, [_PLAIN])), (3, _LIST, (_BINARY, [name])),
                (4, _I32, _UNCOMPRESSED), (5, _I64, n), (6, _I64, size), (7, _I64, size), (9, _I64, offset),
            ])  # fmt: skip
            chunks.append((_struct([(2, _I64, offset), (3, _STRUCT, meta)]), size))
            offset += size
        total = sum(size for _, size in chunks)
        groups.append(_struct([
            (1, _LIST, (_STRUCT, [c for c, _ in chunks])), (2, _I64, total), (3, _I64, n), (5, _I64, first),
            (6, _I64, total), (7, _I16, ordinal),
        ]))  # fmt: skip
    schema = [_struct([(4, _BINARY, "schema"), (5, _I32, len(columns))])]
    schema += [_struct([(1, _I32, _TYPE_DOUBLE), (3, _I32, _REQUIRED), (4, _BINARY, name)]) for name, _ in columns]
    pairs = [_struct([(1, _BINARY, k), (2, _BINARY, v)]) for k, v in (metadata or {}).items()]
    footer = _struct([
        (1, _I32, 1), (2, _LIST, (_STRUCT, schema)), (3, _I64, rows), (4, _LIST, (_STRUCT, groups)),
        (5, _LIST, (_STRUCT, pairs)) if pairs else (5, _LIST, None), (6, _BINARY, created_by),
    ])  # fmt: skip
    file.write(footer)
    file.write(struct.pack("<I", len(footer)) + MAGIC)


def read_parquet(path: str | Path) -> tuple[list[str], list[np.ndarray], dict[str, str]]:
    """Read a Parquet table of float64 columns.

    Returns:
        the column names, the columns (float64, shape (rows,) each) and the key/value metadata.

    Raises:
        OSError: the file cannot be read.
        ParquetError: not a Parquet file, or columns this codec does not read and pyarrow is not
            installed (the message says which).
    """
    path = Path(path)
    with open(path, "rb") as f:
        meta = _footer(f, path)
        names, why = _plain_double_columns(meta)
        if why is not None:
            return _read_with_pyarrow(path, why)
        rows = meta.get(3, 0)
        columns = [np.empty(rows) for _ in names]
        start = 0
        for group in meta.get(4, []):
            n = group.get(3, 0)
            for column, chunk in zip(columns, group.get(1, []), strict=True):
                _read_chunk(f, chunk.get(3, {}), column[start : start + n], path)
            start += n
        if start != rows:
            raise ParquetError(f"{path}: the row groups hold {start} rows, the footer says {rows}")
    pairs = {_text(kv.get(1, b"")): _text(kv.get(2, b"")) for kv in meta.get(5, [])}
    return names, columns, pairs


def _text(raw: bytes) -> str:
    return raw.decode("utf-8", errors="replace")


def _footer(f: io.BufferedReader, path: Path) -> dict[int, Any]:
    head = f.read(4)
    f.seek(0, 2)
    size = f.tell()
    if head != MAGIC or size < 12:
        raise ParquetError(f"{path}: not a Parquet file")
    f.seek(size - 8)
    length, magic = struct.unpack("<I4s", f.read(8))
    if magic != MAGIC or length > size - 12:
        raise ParquetError(f"{path}: not a Parquet file (no footer)")
    f.seek(size - 8 - length)
    meta, _ = _read_struct(f.read(length), 0)
    return meta


def _plain_double_columns(meta: dict[int, Any]) -> tuple[list[str], str | None]:
    """The leaf names, and why this codec cannot read the file (None: it can)."""
    schema = meta.get(2, [])
    if not schema or schema[0].get(5, 0) != len(schema) - 1:
        return [], "nested columns"
    names = []
    for leaf in schema[1:]:
        name = _text(leaf.get(4, b""))
        names.append(name)
        if leaf.get(1) != _TYPE_DOUBLE:
            return names, f"column {name!r} is not float64"
        if leaf.get(3, _REQUIRED) != _REQUIRED:
            return names, f"column {name!r} may hold nulls"
    for group in meta.get(4, []):
        for chunk in group.get(1, []):
            cm = chunk.get(3, {})
            if cm.get(4) != _UNCOMPRESSED:
                return names, "compressed columns"
            if 11 in cm or any(e not in (_PLAIN, _RLE) for e in cm.get(2, [])):
                return names, "dictionary-encoded columns"
    return names, None


def _read_chunk(f: io.BufferedReader, cm: dict[int, Any], out: np.ndarray, path: Path) -> None:
    """Read one column chunk's data pages into ``out`` (contiguous, its rows)."""
    pos, done = cm.get(9, 0), 0
    while done < len(out):
        f.seek(pos)
        raw = f.read(256)
        while True:  # a page header is short: read more only when it is longer than the first read
            try:
                header, used = _read_struct(raw, 0)
                break
            except _Truncated:
                more = f.read(max(len(raw), 256))
                if not more:
                    raise ParquetError(f"{path}: truncated page header") from None
                raw += more
        page = header.get(5, {})
        n, size = page.get(1, 0), header.get(3, 0)
        if header.get(1) != _DATA_PAGE or page.get(2) != _PLAIN or size != 8 * n or done + n > len(out):
            raise ParquetError(f"{path}: a page that is not {len(out) - done} plain doubles")
        f.seek(pos + used)
        got = f.readinto(out[done : done + n].data.cast("B"))
        if got != size:
            raise ParquetError(f"{path}: truncated column data")
        done += n
        pos += used + size


def _read_with_pyarrow(path: Path, why: str) -> tuple[list[str], list[np.ndarray], dict[str, str]]:
    """A Parquet file written by another program, through pyarrow (its columns as float64)."""
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise ParquetError(
            f"{path}: {why}, which only pyarrow reads here: pip install pyarrow (ctc writes plain doubles)"
        ) from None
    table = pq.read_table(path)
    meta = {_text(k): _text(v) for k, v in (table.schema.metadata or {}).items()}
    try:
        columns = [np.asarray(table.column(i).to_numpy(), dtype=float) for i in range(table.num_columns)]
    except (TypeError, ValueError) as err:
        raise ParquetError(f"{path}: a column is not numbers ({err})") from None
    return list(table.column_names), columns, meta
