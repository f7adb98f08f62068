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

The reader trusts nothing the file says. The footer is parsed only when it is at most
:data:`MAX_FOOTER` bytes and 1/:data:`FOOTER_OBJECT_BYTES` of the memory budget, by
:class:`~ctc.record.thrift.ThriftReader` (every length checked against the bytes left, nesting
bounded); every field used is checked to be of its type. Before a column is allocated, the table (rows × columns × 8
bytes) must fit in the file's pages (plain doubles are stored once each: the decoded table is at
most 1× the file) and in the memory budget (:func:`ctc.budget.memory_budget`), every column chunk
must lie in the file's pages and share no byte with another, and each page must lie in its chunk.
Whatever is wrong is one :class:`ParquetError` naming the file.
"""

from __future__ import annotations

import io
import itertools
import os
import stat
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np

from ctc import budget
from ctc.budget import format_bytes
from ctc.exceptions import CtcError
from ctc.record.thrift import (
    BINARY,
    I16,
    I32,
    I64,
    LIST,
    STRUCT,
    ThriftError,
    ThriftReader,
    Truncated,
    encode_struct,
)

__all__ = ["ROW_GROUP_ROWS", "ParquetError", "read_parquet", "write_parquet"]

#: Rows per row group (each column's page is then at most 8 MiB).
ROW_GROUP_ROWS = 1 << 20
MAGIC = b"PAR1"
#: The longest footer read [bytes]. ctc's own take ~80 bytes a column chunk (4 MiB: 50 000 chunks,
#: e.g. 1000 columns of 5·10⁷ rows, 400 GB of doubles); the worst 4 MiB parses in ~10 s.
MAX_FOOTER = 4 * 2**20
#: The most bytes of Python objects the parser builds per byte of footer (measured worst: ~107, a struct
#: of one-byte bool fields; a list of empty structs ~72); a footer is also refused beyond the memory
#: budget divided by this.
FOOTER_OBJECT_BYTES = 128

#: What a bug of this reader's checks would raise on a hostile file: reported as damaged metadata, never a traceback.
_DECODING_ERRORS = (
    IndexError,
    KeyError,
    TypeError,
    AttributeError,
    ValueError,
    OverflowError,
    RecursionError,
    struct.error,
)

# parquet.thrift enumerations used here.
_TYPE_DOUBLE, _REQUIRED, _PLAIN, _RLE, _UNCOMPRESSED, _DATA_PAGE = 5, 0, 0, 3, 0, 0


class ParquetError(CtcError, ValueError):
    """A file that is not Parquet, metadata that lies or is damaged, or not a table of float64 columns this codec reads.

    Attributes:
        path: the file concerned (None for an error raised before it is known).
        reason: the message without the path.
    """

    def __init__(self, reason: str, *, path: str | None = None) -> None:
        super().__init__(f"{path}: {reason}" if path else reason)
        self.path = path
        self.reason = reason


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
            page = encode_struct([
                (1, I32, _DATA_PAGE), (2, I32, data.nbytes), (3, I32, data.nbytes),
                (5, STRUCT, encode_struct([(1, I32, n), (2, I32, _PLAIN), (3, I32, _RLE), (4, I32, _RLE)])),
            ])  # fmt: skip
            file.write(page)
            file.write(data.data)
            size = len(page) + data.nbytes
            meta = encode_struct([
                (1, I32, _TYPE_DOUBLE), (2, LIST, (I32, [_PLAIN])), (3, LIST, (BINARY, [name])),
                (4, I32, _UNCOMPRESSED), (5, I64, n), (6, I64, size), (7, I64, size), (9, I64, offset),
            ])  # fmt: skip
            chunks.append((encode_struct([(2, I64, offset), (3, STRUCT, meta)]), size))
            offset += size
        total = sum(size for _, size in chunks)
        groups.append(encode_struct([
            (1, LIST, (STRUCT, [c for c, _ in chunks])), (2, I64, total), (3, I64, n), (5, I64, first),
            (6, I64, total), (7, I16, ordinal),
        ]))  # fmt: skip
    schema = [encode_struct([(4, BINARY, "schema"), (5, I32, len(columns))])]
    schema += [encode_struct([(1, I32, _TYPE_DOUBLE), (3, I32, _REQUIRED), (4, BINARY, name)]) for name, _ in columns]
    pairs = [encode_struct([(1, BINARY, k), (2, BINARY, v)]) for k, v in (metadata or {}).items()]
    footer = encode_struct([
        (1, I32, 1), (2, LIST, (STRUCT, schema)), (3, I64, rows), (4, LIST, (STRUCT, groups)),
        (5, LIST, (STRUCT, pairs)) if pairs else (5, LIST, None), (6, BINARY, created_by),
    ])  # fmt: skip
    file.write(footer)
    file.write(struct.pack("<I", len(footer)) + MAGIC)


def read_parquet(path: str | Path) -> tuple[list[str], list[np.ndarray], dict[str, str]]:
    """Read a Parquet table of float64 columns, trusting nothing its footer says.

    Before a column is allocated, every count and offset of the footer is checked against the
    bytes present (see the module docstring): the rows × columns × 8 bytes of the table must fit in
    the file's pages (each double is stored once: a decoded size of at most 1× the file) and in
    the memory budget (:func:`ctc.budget.memory_budget`); each column chunk must lie in the file,
    apart from every other; each page in its chunk.

    Returns:
        the column names, the columns (float64, shape (rows,) each) and the key/value metadata.

    Raises:
        OSError: the file cannot be opened.
        ParquetError: not a regular file, not a Parquet file, metadata that lies or is damaged, or
            columns this codec does not read and pyarrow is not installed (the message says which;
            any decoding error is this one error, naming the file).
    """
    path = Path(path)
    try:
        with _open_regular(path) as f:
            meta, data_end = _footer(f)
            table = _table(meta, data_end)
            if table.why is None:
                return table.names, _read_columns(f, table), table.metadata
    except ParquetError as err:
        raise ParquetError(err.reason, path=str(path)) from None
    except ThriftError as err:
        raise ParquetError(str(err), path=str(path)) from None
    except _DECODING_ERRORS as err:
        raise ParquetError(f"damaged metadata ({type(err).__name__}: {_one_line(err)})", path=str(path)) from None
    return _read_with_pyarrow(path, table)


class _Chunk(NamedTuple):
    """A column chunk of the footer, checked: its column, row group, rows [first, first + rows), bytes [start, stop)."""

    column: int
    group: int
    first: int
    rows: int
    start: int
    stop: int


class _Table(NamedTuple):
    """What the footer says, checked: leaf names, rows, column chunks, key/value metadata, and why not plain."""

    names: list[str]
    rows: int
    chunks: list[_Chunk]
    metadata: dict[str, str]
    why: str | None  # None: plain doubles this codec reads; else what pyarrow must read


def _text(raw: bytes) -> str:
    return raw.decode("utf-8", errors="replace")


def _one_line(err: BaseException) -> str:
    """An error's message on one line (pyarrow's end with a newline)."""
    return " ".join(str(err).split())


def _open_regular(path: Path) -> io.BufferedReader:
    """The file open for reading; a FIFO, device or folder refused (opened without waiting, never read)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ParquetError("not a regular file")
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def _footer(f: io.BufferedReader) -> tuple[dict[int, Any], int]:
    """The parsed ``FileMetaData``, and where the pages end (the footer's first byte)."""
    size = os.fstat(f.fileno()).st_size
    head = f.read(4)
    if head != MAGIC or size < 12:
        raise ParquetError("not a Parquet file")
    f.seek(size - 8)
    length, magic = struct.unpack("<I4s", f.read(8))
    if magic != MAGIC or length > size - 12:
        raise ParquetError("not a Parquet file (no footer)")
    limit = min(MAX_FOOTER, budget.memory_budget() // FOOTER_OBJECT_BYTES)
    if length > limit:
        raise ParquetError(
            f"a footer of {length} bytes, more than the {limit} bytes read at most (the least of "
            f"{format_bytes(MAX_FOOTER)} and 1/{FOOTER_OBJECT_BYTES} of the memory budget)"
        )
    f.seek(size - 8 - length)
    raw = f.read(length)
    if len(raw) != length:
        raise ParquetError("truncated footer")
    return ThriftReader(raw).struct(), size - 8 - length


_MISSING: Any = object()
_KINDS = {"int": "a whole number", "bytes": "a string", "list": "a list", "struct": "a struct"}


def _is(kind: str, value: Any) -> bool:
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, {"bytes": bytes, "list": list, "struct": dict}[kind])


def _get(fields: dict[int, Any], fid: int, kind: str, where: str, default: Any = _MISSING, of: str = "footer") -> Any:
    """Field ``fid`` of a parsed struct, checked to be of ``kind`` (a key of ``_KINDS``); ``of`` ``where`` names it."""
    if fid not in fields:
        if default is _MISSING:
            raise ParquetError(f"{of} field {where} is missing")
        return default
    value = fields[fid]
    if not _is(kind, value):
        raise ParquetError(f"{of} field {where}: expected {_KINDS[kind]}, got {repr(value)[:40]}")
    return value


def _count(fields: dict[int, Any], fid: int, where: str, default: Any = _MISSING) -> int:
    """A field that counts or places something: a whole number >= 0."""
    value = _get(fields, fid, "int", where, default)
    if value < 0:
        raise ParquetError(f"footer field {where}: expected a whole number >= 0, got {value}")
    return value


def _structs(fields: dict[int, Any], fid: int, where: str) -> list[dict[int, Any]]:
    """A list of structs (empty when absent), each checked."""
    items = _get(fields, fid, "list", where, [])
    for k, item in enumerate(items):
        if not isinstance(item, dict):
            raise ParquetError(f"footer field {where}[{k}]: expected a struct, got {repr(item)[:40]}")
    return items


def _table(meta: dict[int, Any], data_end: int) -> _Table:
    """The footer's table, every field checked; for plain doubles, every size against the bytes present."""
    schema = _structs(meta, 2, "schema")
    leaves = schema[1:]
    names = [_text(_get(leaf, 4, "bytes", f"schema[{k + 1}].name")) for k, leaf in enumerate(leaves)]
    rows = _count(meta, 3, "num_rows")
    groups = _structs(meta, 4, "row_groups")
    group_rows = [_count(g, 3, f"row_groups[{k}].num_rows") for k, g in enumerate(groups)]
    if sum(group_rows) != rows:
        raise ParquetError(f"the row groups hold {sum(group_rows)} rows, the footer says {rows}")
    pairs = _structs(meta, 5, "key_value_metadata")
    metadata = {
        _text(_get(kv, 1, "bytes", f"key_value_metadata[{k}].key")): _text(
            _get(kv, 2, "bytes", f"key_value_metadata[{k}].value", b"")
        )
        for k, kv in enumerate(pairs)
    }
    why = _not_plain(schema, groups)
    if why is not None:
        return _Table(names, rows, [], metadata, why)
    firsts = itertools.accumulate(group_rows, initial=0)
    chunks = [
        _chunk(names, data_end, (k, g, first, n), c)
        for g, (group, first, n) in enumerate(zip(groups, firsts, group_rows, strict=False))
        for k, c in enumerate(_columns_of(group, g, len(names)))
    ]
    _check_sizes(names, rows, chunks, data_end)
    return _Table(names, rows, chunks, metadata, None)


def _columns_of(group: dict[int, Any], g: int, width: int) -> list[dict[int, Any]]:
    columns = _structs(group, 1, f"row_groups[{g}].columns")
    if len(columns) != width:
        raise ParquetError(f"row group {g} has {len(columns)} column chunks for {width} columns")
    return columns


def _not_plain(schema: list[dict[int, Any]], groups: list[dict[int, Any]]) -> str | None:
    """Why this codec cannot read the file (None: it can)."""
    if not schema or _get(schema[0], 5, "int", "schema[0].num_children", 0) != len(schema) - 1:
        return "nested columns"
    for k, leaf in enumerate(schema[1:], start=1):
        name = _text(_get(leaf, 4, "bytes", f"schema[{k}].name"))
        if _get(leaf, 1, "int", f"schema[{k}].type", None) != _TYPE_DOUBLE:
            return f"column {name!r} is not float64"
        if _get(leaf, 3, "int", f"schema[{k}].repetition_type", _REQUIRED) != _REQUIRED:
            return f"column {name!r} may hold nulls"
    for g, group in enumerate(groups):
        for k, chunk in enumerate(_structs(group, 1, f"row_groups[{g}].columns")):
            where = f"row_groups[{g}].columns[{k}].meta_data"
            cm = _get(chunk, 3, "struct", where, None)
            if cm is None:
                return "column chunks without metadata"
            if _get(cm, 4, "int", f"{where}.codec", None) != _UNCOMPRESSED:
                return "compressed columns"
            encodings = _get(cm, 2, "list", f"{where}.encodings", [])
            if 11 in cm or any(e not in (_PLAIN, _RLE) for e in encodings):
                return "dictionary-encoded columns"
    return None


def _chunk(names: list[str], data_end: int, place: tuple[int, int, int, int], chunk: dict[int, Any]) -> _Chunk:
    """A column chunk at ``place`` (column, row group, first row, rows): its pages must lie in the file's pages."""
    k, g, first, rows = place
    where = f"row_groups[{g}].columns[{k}].meta_data"
    cm = _get(chunk, 3, "struct", where)
    start = _count(cm, 9, f"{where}.data_page_offset")
    stop = start + _count(cm, 7, f"{where}.total_compressed_size")
    if start < len(MAGIC) or stop > data_end:
        raise ParquetError(
            f"column {names[k]!r} (row group {g}): its pages at bytes {start}-{stop} lie outside the file's "
            f"pages (bytes {len(MAGIC)}-{data_end})"
        )
    return _Chunk(k, g, first, rows, start, stop)


def _check_sizes(names: list[str], rows: int, chunks: list[_Chunk], data_end: int) -> None:
    """The table fits in the file's pages and in the memory budget; no two chunks share a byte."""
    need = 8 * rows * len(names)
    columns = f"{len(names)} column" + "s" * (len(names) != 1)
    table = f"the footer's {rows} rows of {columns} are {format_bytes(need)} of doubles"
    pages = data_end - len(MAGIC)
    if need > pages:
        raise ParquetError(f"{table}, more than the file's {pages} bytes of pages")
    over = budget.over_budget(need)
    if over is not None:
        raise ParquetError(f"{table}, {over}")
    ordered = sorted(chunks, key=lambda c: (c.start, c.stop))
    for a, b in itertools.pairwise(ordered):
        if b.start < a.stop:
            raise ParquetError(
                f"{_label(names, a)} and {_label(names, b)} share the bytes {b.start}-{min(a.stop, b.stop)}"
            )


def _label(names: list[str], chunk: _Chunk) -> str:
    return f"column {names[chunk.column]!r}" + (f" of row group {chunk.group}" if chunk.group else "")


def _read_columns(f: io.BufferedReader, table: _Table) -> list[np.ndarray]:
    """The columns of a checked table of plain doubles, each chunk's pages read into its rows."""
    columns = [np.empty(table.rows) for _ in table.names]
    for chunk in table.chunks:
        rows = columns[chunk.column][chunk.first : chunk.first + chunk.rows]
        _read_chunk(f, chunk, rows, _label(table.names, chunk))
    return columns


def _page_header(f: io.BufferedReader, pos: int, stop: int) -> tuple[dict[int, Any], int]:
    """The page header at ``pos`` (read within its chunk, which ends at ``stop``), and where its data start."""
    f.seek(pos)
    raw = f.read(min(256, stop - pos))
    while True:  # a page header is short: read more only when it is longer than the first read
        try:
            cursor = ThriftReader(raw)
            return cursor.struct(), pos + cursor.pos
        except Truncated:
            more = f.read(min(max(len(raw), 256), stop - pos - len(raw)))
            if not more:
                raise ParquetError("truncated page header") from None
            raw += more


def _read_chunk(f: io.BufferedReader, chunk: _Chunk, out: np.ndarray, label: str) -> None:
    """Read one column chunk's data pages into ``out`` (contiguous, its rows); each page inside the chunk."""
    pos, done = chunk.start, 0
    while done < len(out):
        header, pos = _page_header(f, pos, chunk.stop)
        of = f"{label}: page header"
        page = _get(header, 5, "struct", "data_page_header", {}, of)
        n = _get(page, 1, "int", "data_page_header.num_values", 0, of)
        size = _get(header, 3, "int", "compressed_page_size", 0, of)
        if n <= 0:
            raise ParquetError(f"{label}: a page of {n} values")
        if header.get(1) != _DATA_PAGE or page.get(2) != _PLAIN or size != 8 * n or done + n > len(out):
            raise ParquetError(f"{label}: a page that is not {len(out) - done} plain doubles")
        if pos + size > chunk.stop:
            raise ParquetError(f"{label}: a page past the end of its column chunk (byte {chunk.stop})")
        f.seek(pos)
        got = f.readinto(out[done : done + n].data.cast("B"))
        if got != size:
            raise ParquetError(f"{label}: truncated column data")
        done += n
        pos += size


def _read_with_pyarrow(path: Path, table: _Table) -> tuple[list[str], list[np.ndarray], dict[str, str]]:
    """A Parquet file written by another program, through pyarrow (its columns as float64).

    The footer's rows × leaves × 8 bytes must fit the memory budget first (pyarrow decodes no more
    rows than the row groups say, which :func:`_table` checked add up to the footer's count); any
    error of pyarrow's is a :class:`ParquetError`.
    """
    need = 8 * table.rows * max(1, len(table.names))
    over = budget.over_budget(need)
    where = str(path)
    if over is not None:
        raise ParquetError(f"the footer's {table.rows} rows are {format_bytes(need)} of doubles, {over}", path=where)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        why = f"{table.why}, which only pyarrow reads here: pip install pyarrow (ctc writes plain doubles)"
        raise ParquetError(why, path=where) from None
    try:
        arrow = pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as err:
        raise ParquetError(f"pyarrow cannot read it ({_one_line(err)})", path=where) from None
    meta = {_text(k): _text(v) for k, v in (arrow.schema.metadata or {}).items()}
    try:
        columns = [np.asarray(arrow.column(i).to_numpy(), dtype=float) for i in range(arrow.num_columns)]
    except (TypeError, ValueError, pa.ArrowException) as err:
        raise ParquetError(f"a column is not numbers ({_one_line(err)})", path=where) from None
    return list(arrow.column_names), columns, meta
