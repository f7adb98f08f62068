"""Apache Thrift's compact protocol, the encoding of Parquet's metadata: structs written, and read checked.

:func:`encode_struct` writes a struct of (field id, type, value) triples (integers, strings, lists,
nested structs: what ctc's Parquet footer holds). :class:`ThriftReader` reads any struct into a
dict of field id -> value (bools, ints, floats, bytes, lists, dicts), and trusts nothing: every
length is checked against the bytes left (no element is shorter than a byte, so a container of n
elements needs n bytes), integers take at most 10 bytes (64 bits), and containers nest at most
:data:`MAX_DEPTH` deep. What it builds is thus bounded by the bytes it is given; whatever is wrong
is a :class:`ThriftError`.
"""

from __future__ import annotations

import struct
from collections.abc import Hashable, Sequence
from typing import Any

__all__ = [
    "BINARY",
    "BOOL_FALSE",
    "BOOL_TRUE",
    "BYTE",
    "DOUBLE",
    "I16",
    "I32",
    "I64",
    "LIST",
    "MAP",
    "MAX_DEPTH",
    "SET",
    "STRUCT",
    "ThriftError",
    "ThriftReader",
    "Truncated",
    "encode_struct",
]

#: The compact protocol's type codes (of a field, or of a container's elements).
BOOL_TRUE, BOOL_FALSE, BYTE, I16, I32, I64, DOUBLE, BINARY, LIST, SET, MAP, STRUCT = range(1, 13)
#: Containers nested deeper are refused (Apache Thrift's default recursion limit; Parquet's own nest < 10).
MAX_DEPTH = 64


class ThriftError(ValueError):
    """Thrift data that cannot be read: truncated, an integer beyond 64 bits, an unknown type, nested too deep."""


class Truncated(ThriftError):
    """Thrift data that ends early (more bytes may complete it)."""


# --- writing ----------------------------------------------------------------------------------------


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
    if ctype in (I16, I32, I64):
        return _varint(_zigzag(int(value)))
    if ctype == BINARY:
        data = value.encode("utf-8") if isinstance(value, str) else bytes(value)
        return _varint(len(data)) + data
    if ctype == STRUCT:
        return bytes(value)  # encoded by encode_struct
    if ctype == LIST:
        etype, items = value
        head = bytes([len(items) << 4 | etype]) if len(items) < 15 else bytes([0xF0 | etype]) + _varint(len(items))
        return head + b"".join(_value(etype, item) for item in items)
    raise ThriftError(f"thrift type {ctype} is not written here")


def encode_struct(fields: Sequence[tuple[int, int, Any]]) -> bytes:
    """A Thrift struct of (field id, type, value) in increasing id order; None values are left out.

    A value is an int (I16, I32, I64), a str or bytes (BINARY), an encoded struct (STRUCT) or an
    (element type, items) pair (LIST).
    """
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


# --- reading ----------------------------------------------------------------------------------------


class ThriftReader:
    """A cursor over compact-protocol bytes: every read checked against the bytes present (see the module docstring).

    Attributes:
        buf: the bytes.
        pos: the next byte to read.
    """

    def __init__(self, buf: bytes) -> None:
        self.buf, self.pos = buf, 0

    def struct(self, depth: int = 0) -> dict[int, Any]:
        """The struct at the cursor: field id -> value (``depth``: the containers around it)."""
        fields: dict[int, Any] = {}
        last = 0
        while True:
            head = self._byte()
            if head == 0:
                return fields
            ctype, delta = head & 0x0F, head >> 4
            fid = last + delta if delta else self._signed()
            fields[fid] = self._value(ctype, depth)
            last = fid

    def _byte(self) -> int:
        if self.pos >= len(self.buf):
            raise Truncated("truncated metadata")
        self.pos += 1
        return self.buf[self.pos - 1]

    def _take(self, n: int) -> bytes:
        if n > len(self.buf) - self.pos:
            raise Truncated("truncated metadata")
        self.pos += n
        return self.buf[self.pos - n : self.pos]

    def _varint(self) -> int:
        result = 0
        for shift in range(0, 70, 7):
            byte = self._byte()
            result |= (byte & 0x7F) << shift
            if not byte & 0x80:
                return result
        raise ThriftError("an integer longer than 64 bits in the metadata")

    def _signed(self) -> int:
        n = self._varint()
        return (n >> 1) ^ -(n & 1)

    def _count(self, width: int) -> int:
        """The size of a container of elements of at least ``width`` bytes each, checked against the bytes left."""
        n = self._varint()
        if n > (len(self.buf) - self.pos) // width:
            raise Truncated("truncated metadata")
        return n

    def _value(self, ctype: int, depth: int) -> Any:
        if ctype in (BOOL_TRUE, BOOL_FALSE):
            return ctype == BOOL_TRUE
        if ctype == BYTE:
            return struct.unpack("<b", self._take(1))[0]
        if ctype in (I16, I32, I64):
            return self._signed()
        if ctype == DOUBLE:
            return struct.unpack("<d", self._take(8))[0]
        if ctype == BINARY:
            return self._take(self._count(1))
        if ctype not in (LIST, SET, MAP, STRUCT):
            raise ThriftError(f"unknown thrift type {ctype} in the metadata")
        if depth >= MAX_DEPTH:
            raise ThriftError(f"the metadata nests deeper than {MAX_DEPTH} levels")
        if ctype == STRUCT:
            return self.struct(depth + 1)
        if ctype == MAP:
            return self._map(depth + 1)
        return self._list(depth + 1)

    def _list(self, depth: int) -> list[Any]:
        head = self._byte()
        size, etype = head >> 4, head & 0x0F
        if size == 15:
            size = self._count(1)
        elif size > len(self.buf) - self.pos:
            raise Truncated("truncated metadata")
        if etype in (BOOL_TRUE, BOOL_FALSE):  # a bool element is one byte
            return [self._byte() == 1 for _ in range(size)]
        return [self._value(etype, depth) for _ in range(size)]

    def _map(self, depth: int) -> dict[Any, Any]:
        size = self._count(2)
        if not size:
            return {}
        kinds = self._byte()
        out = {}
        for _ in range(size):
            key = self._value(kinds >> 4, depth)
            out[key if isinstance(key, Hashable) else repr(key)] = self._value(kinds & 0x0F, depth)
        return out
