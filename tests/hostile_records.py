"""Record files made byte by byte, for the record readers' tests and fuzzers (hardening round three, items 6-7).

Parquet: a Thrift compact-protocol encoder written from the specification, independent of
:mod:`ctc.record.parquet`'s, and the pieces of a file of plain float64 columns (parquet.thrift's
field ids), so that a test can write any footer: lying counts, overlapping chunks, wrong types,
deep nesting, truncated containers. npz: archives whose ``.npy`` headers claim any shape.

``from hostile_records import ...`` works from any test module (pytest puts ``tests/`` on ``sys.path``).
"""

from __future__ import annotations

import io
import struct as _bytes
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

# Thrift compact protocol type codes (field and element types).
TRUE, FALSE, I8, I16, I32, I64, DOUBLE, BINARY, LIST, SET, MAP, STRUCT = range(1, 13)


def varint(n: int) -> bytes:
    """An unsigned LEB128 varint (any length: a test may write one longer than 64 bits)."""
    out = bytearray()
    while True:
        out.append((n & 0x7F) | (0x80 if n > 0x7F else 0))
        n >>= 7
        if not n:
            return bytes(out)


def i(n: int) -> bytes:
    """A zigzag-encoded integer (i16, i32, i64)."""
    return varint(2 * n if n >= 0 else -2 * n - 1)


def text(s: str | bytes) -> bytes:
    """A binary (string) value."""
    raw = s.encode() if isinstance(s, str) else s
    return varint(len(raw)) + raw


def lst(etype: int, items: Sequence[bytes]) -> bytes:
    """A list of encoded items of one element type."""
    head = bytes([len(items) << 4 | etype]) if len(items) < 15 else bytes([0xF0 | etype]) + varint(len(items))
    return head + b"".join(items)


def struct(*fields: tuple[int, int, bytes]) -> bytes:
    """A struct of (field id, type, encoded value) in the order given, then the stop byte."""
    out, last = bytearray(), 0
    for fid, ctype, value in fields:
        delta = fid - last
        out += bytes([delta << 4 | ctype]) if 0 < delta <= 15 else bytes([ctype]) + i(fid)
        out += value
        last = fid
    return bytes(out + b"\x00")


# --- Parquet pieces (parquet.thrift) --------------------------------------------------------------------------


def schema(names: Sequence[str]) -> bytes:
    """FileMetaData.schema: a root with len(names) children, each a REQUIRED DOUBLE leaf."""
    root = struct((4, BINARY, text("schema")), (5, I32, i(len(names))))
    leaves = [struct((1, I32, i(5)), (3, I32, i(0)), (4, BINARY, text(name))) for name in names]
    return lst(STRUCT, [root, *leaves])


def page(values: np.ndarray) -> bytes:
    """One PLAIN data page of doubles: its header, then the values."""
    data = np.ascontiguousarray(values, dtype="<f8").tobytes()
    head = struct((1, I32, i(len(values))), (2, I32, i(0)), (3, I32, i(3)), (4, I32, i(3)))  # PLAIN, RLE levels
    return struct((1, I32, i(0)), (2, I32, i(len(data))), (3, I32, i(len(data))), (5, STRUCT, head)) + data


def chunk(offset: int, size: int, rows: int, name: str = "x") -> bytes:
    """A ColumnChunk whose uncompressed PLAIN double pages take ``size`` bytes from ``offset``."""
    meta = struct(
        (1, I32, i(5)), (2, LIST, lst(I32, [i(0)])), (3, LIST, lst(BINARY, [text(name)])), (4, I32, i(0)),
        (5, I64, i(rows)), (6, I64, i(size)), (7, I64, i(size)), (9, I64, i(offset)),
    )  # fmt: skip
    return struct((2, I64, i(offset)), (3, STRUCT, meta))


def row_group(chunks: Sequence[bytes], rows: int) -> bytes:
    """A RowGroup of the given column chunks and row count."""
    return struct((1, LIST, lst(STRUCT, list(chunks))), (2, I64, i(0)), (3, I64, i(rows)))


def footer(schema_value: bytes, rows: int, groups: Sequence[bytes]) -> bytes:
    """A FileMetaData (version 1) of an encoded schema list, a row count and row groups."""
    return struct((1, I32, i(1)), (2, LIST, schema_value), (3, I64, i(rows)), (4, LIST, lst(STRUCT, list(groups))))


def parquet_file(body: bytes, meta: bytes) -> bytes:
    """A Parquet file: magic, the pages (``body``, from offset 4), the footer, its length, magic."""
    return b"PAR1" + body + meta + _bytes.pack("<I", len(meta)) + b"PAR1"


def plain_table(columns: Mapping[str, np.ndarray]) -> bytes:
    """A valid file: one row group, each column one page (what ctc writes for a short table)."""
    body, chunks, rows = b"", [], len(next(iter(columns.values()))) if columns else 0
    for name, values in columns.items():
        data = page(values)
        chunks.append(chunk(4 + len(body), len(data), rows, name))
        body += data
    return parquet_file(body, footer(schema(list(columns)), rows, [row_group(chunks, rows)] if columns else []))


# --- npz ------------------------------------------------------------------------------------------------------


def npy(shape: tuple[int, ...], descr: str = "<f8", data: bytes = b"") -> bytes:
    """A ``.npy`` member: a version 1.0 header claiming ``shape`` and ``descr``, then ``data`` (any length)."""
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(out, {"descr": descr, "fortran_order": False, "shape": shape})
    return out.getvalue() + data


def npz(path: Path, members: Mapping[str, bytes], deflate: bool = False) -> Path:
    """An npz archive of the given ``.npy`` members (name without the suffix -> bytes), stored or deflated."""
    method = zipfile.ZIP_DEFLATED if deflate else zipfile.ZIP_STORED
    with zipfile.ZipFile(path, "w", compression=method) as zf:
        for name, data in members.items():
            zf.writestr(f"{name}.npy", data)
    return path


def npz_members(path: Path) -> dict[str, bytes]:
    """The ``.npy`` members of an npz archive (name without the suffix -> bytes)."""
    with zipfile.ZipFile(path) as zf:
        return {info.filename[: -len(".npy")]: zf.read(info) for info in zf.infolist()}


def npy_of(array: np.ndarray) -> bytes:
    """The honest ``.npy`` bytes of an array (as ``numpy.save`` writes them)."""
    out = io.BytesIO()
    np.save(out, array, allow_pickle=False)
    return out.getvalue()
