"""npz records: NumPy's archive of one ``.npy`` member per field, written by ``numpy.savez`` and read header first.

A record's archive holds ``t`` (rows,), each field of its layout ((rows, nq) or (rows, nv)),
``q_names``, ``v_names``, ``q_units`` and ``prismatic``; ctc writes it uncompressed and without
pickles, and reads members stored or deflated (``numpy.savez_compressed``).

:func:`read_npz` trusts no header: it reads every member's ``.npy`` header before any data, and
refuses a shape whose bytes the member does not hold (its uncompressed size in the archive's
directory, beyond which nothing is ever decompressed) and arrays whose total (as stored, and once
more as float64) exceeds the memory budget (:func:`ctc.budget.over_budget`): a lying header or a
zip bomb is one line naming the file and the member, before a byte of data is read.
"""

from __future__ import annotations

import math
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np
from numpy.lib import format as npy_format

from ctc.budget import format_bytes, over_budget
from ctc.exceptions import CtcError
from ctc.record.layout import FIELDS, OPTIONAL_FIELDS, POSE_AXES, RecordLayout

__all__ = ["read_npz", "write_npz"]

#: What a damaged archive raises in :mod:`zipfile` and :mod:`zlib` (besides OSError and ValueError).
_ZIP_ERRORS = (zipfile.BadZipFile, NotImplementedError, EOFError, zlib.error)
#: The dtype kinds each npz member may have: numbers for the fields, text for names and units, booleans (or
#: integers) for the prismatic flags.
_NUMBERS, _TEXT, _FLAGS = "biuf", "US", "biu"
_KIND_NAMES = {_NUMBERS: "numbers", _TEXT: "text", _FLAGS: "booleans"}
#: Bytes read from a member at a time.
_READ_CHUNK = 1 << 20


def write_npz(file: IO[bytes], layout: RecordLayout, arrays: Mapping[str, np.ndarray]) -> None:
    """Write a record as an uncompressed npz archive to a binary stream (no pickles)."""
    names = {"q_names": np.array(layout.q_names, dtype=str), "v_names": np.array(layout.v_names, dtype=str)}
    units = {"q_units": np.array(layout.q_units, dtype=str), "prismatic": np.array(layout.prismatic, dtype=bool)}
    members: dict[str, Any] = {"t": arrays["t"], **{f[0]: arrays[f[0]] for f in layout.fields}, **names, **units}
    np.savez(file, **members)


def read_npz(path: Path) -> tuple[RecordLayout, dict[str, np.ndarray]]:
    """The layout and arrays (float64) of an npz record, every header checked before any data is read.

    Raises:
        CtcError: not a zip archive, a missing member, a header that lies (a shape beyond the
            member's bytes, objects, another dtype), arrays beyond the memory budget, shapes that
            do not make a record (the file and the member named, on one line).
    """
    try:
        return _read(path)
    except _ZIP_ERRORS as err:
        raise CtcError(f"{path}: not a readable npz archive ({' '.join(str(err).split())})") from None


class _Member(NamedTuple):
    """An npz member's ``.npy`` header, read before its data: shape, order, dtype, where the data start."""

    name: str
    shape: tuple[int, ...]
    fortran: bool
    dtype: np.dtype
    offset: int

    @property
    def size(self) -> int:
        """The number of elements."""
        return math.prod(self.shape)

    @property
    def nbytes(self) -> int:
        """The bytes of its data."""
        return self.size * self.dtype.itemsize


def _read(path: Path) -> tuple[RecordLayout, dict[str, np.ndarray]]:
    """:func:`read_npz` (its archive errors left to it)."""
    with zipfile.ZipFile(path) as zf:
        infos = {info.filename[: -len(".npy")]: info for info in zf.infolist() if info.filename.endswith(".npy")}
        required = ("t", *(f[0] for f in FIELDS), "q_names", "v_names")
        missing = next((name for name in required if name not in infos), None)
        if missing is not None:
            raise CtcError(f"{path}: not a ctc record (no member {missing}.npy)")
        optional = tuple(f for f in OPTIONAL_FIELDS if f[0] in infos)
        extra = [name for name in ("q_units", "prismatic") if name in infos]
        names = [*required, *(f[0] for f in optional), *extra]
        headers = {name: _npy_header(zf, infos[name], path) for name in names}
        need = sum(h.nbytes + 8 * h.size for h in headers.values())
        over = over_budget(need)
        if over is not None:
            big = max(headers.values(), key=lambda h: h.nbytes)
            raise CtcError(
                f"{path}: its arrays need {format_bytes(need)} (as stored and as float64; member {big.name}.npy "
                f"claims shape {big.shape}), {over}"
            )
        raw = {name: _npy_data(zf, infos[name], headers[name], path) for name in names}
    return _npz_record(path, raw, FIELDS + optional)


def _npy_header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path) -> _Member:
    """The ``.npy`` header of a member, checked before its data are read.

    No objects, a dtype of numbers or text, and a shape whose bytes the member holds (its
    uncompressed size in the archive's directory: no more is ever decompressed).
    """
    name = info.filename[: -len(".npy")]
    where = f"{path}: member {info.filename}"
    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED) or info.flag_bits & 0x1:
        raise CtcError(f"{where}: encrypted or compressed by method {info.compress_type} (npz is stored or deflated)")
    with zf.open(info) as fp:
        version = npy_format.read_magic(fp)
        readers = {(1, 0): npy_format.read_array_header_1_0, (2, 0): npy_format.read_array_header_2_0}
        if version not in readers:
            raise CtcError(f"{where}: .npy version {version[0]}.{version[1]} is not read here (1.0, 2.0 are)")
        shape, fortran, dtype = readers[version](fp)
        offset = fp.tell()
    if dtype.hasobject or dtype.kind not in _NUMBERS + _TEXT:
        raise CtcError(f"{where}: expected numbers or text, got dtype {dtype}")
    if any(n < 0 for n in shape):
        raise CtcError(f"{where}: a negative dimension in shape {shape}")
    member = _Member(name, tuple(shape), bool(fortran), dtype, offset)
    held = info.file_size - offset
    if member.nbytes > held:
        raise CtcError(
            f"{where}: its header claims shape {member.shape} of {dtype} ({format_bytes(member.nbytes)}), "
            f"more than the {held} bytes it holds"
        )
    return member


def _npy_data(zf: zipfile.ZipFile, info: zipfile.ZipInfo, member: _Member, path: Path) -> np.ndarray:
    """A member's array, its bytes read (and decompressed) :data:`_READ_CHUNK` at a time into its place."""
    out = np.empty(member.size, member.dtype)
    buf = out.view(np.uint8).data
    done = 0
    with zf.open(info) as fp:
        fp.seek(member.offset)
        while done < member.nbytes:
            data = fp.read(min(_READ_CHUNK, member.nbytes - done))
            if not data:
                raise CtcError(f"{path}: member {info.filename}: truncated ({done} of {member.nbytes} bytes)")
            buf[done : done + len(data)] = data
            done += len(data)
    return out.reshape(member.shape, order="F" if member.fortran else "C")


def _npz_record(
    path: Path, raw: Mapping[str, np.ndarray], fields: tuple[tuple[str, str, str], ...]
) -> tuple[RecordLayout, dict[str, np.ndarray]]:
    """The layout and arrays of an npz record's members, each checked for its kind and shape."""

    def member(name: str, kinds: str, shape: tuple[int, ...]) -> np.ndarray:
        array = raw[name]
        if array.dtype.kind not in kinds or array.shape != shape:
            raise CtcError(
                f"{path}: member {name}.npy: expected shape {shape} of {_KIND_NAMES[kinds]}, "
                f"got {array.shape} of {array.dtype}"
            )
        return array

    q_names = [str(n) for n in member("q_names", _TEXT, (raw["q_names"].size,))]
    v_names = [str(n) for n in member("v_names", _TEXT, (raw["v_names"].size,))]
    widths = {"q": len(q_names), "v": len(v_names), "x": len(POSE_AXES)}
    rows = len(member("t", _NUMBERS, (raw["t"].size,)))
    arrays = {"t": np.asarray(raw["t"], dtype=float)}
    for name, dim, _ in fields:
        arrays[name] = np.asarray(member(name, _NUMBERS, (rows, widths[dim])), dtype=float)
    q_units = [str(u) for u in member("q_units", _TEXT, (widths["q"],))] if "q_units" in raw else ["rad"] * widths["q"]
    prismatic = (
        [bool(p) for p in member("prismatic", _FLAGS, (widths["v"],))] if "prismatic" in raw else [False] * widths["v"]
    )
    return RecordLayout(q_names, v_names, q_units, prismatic, fields), arrays
