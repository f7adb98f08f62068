"""Record files: one table of columns (:mod:`ctc.record.layout`) in Parquet (the default), CSV or npz.

- **Parquet** (``record.parquet``, the default): a plain Parquet table whose columns are the CSV's,
  names and units included (``q_joint1 [rad]``), written by :mod:`ctc.record.parquet` with NumPy alone
  (no new dependency; writing costs one memory copy). ``pandas.read_parquet`` (with pyarrow or
  fastparquet), polars, DuckDB, R's arrow and MATLAB's ``parquetread`` (R2019a and later) open it.
- **CSV** (``record.csv``): the same columns as text, an RFC 4180 header, ``%.17g`` numbers (exact
  round trip), written :data:`CSV_CHUNK_ROWS` rows at a time (never held as one string). Any
  spreadsheet or ``numpy.loadtxt(path, delimiter=",", skiprows=1)`` reads it, at ~50× the cost.
- **npz** (``record.npz``): NumPy's uncompressed archive of one array per field (``q`` of shape
  (rows, nq) ...), with ``q_names``, ``v_names``, ``q_units``, ``prismatic`` (:mod:`ctc.record.npz`);
  ``numpy.load`` reads it (no pickles). The fallback when the memory runs out while writing the CSV.

A file's format is its suffix. Every reader of a record (``ctc view``, ``ctc identify``,
:meth:`ctc.record.result.SimulationResult.load`) goes through :func:`read_record_file`.
"""

from __future__ import annotations

import csv
import io
import os
import stat
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import IO

import numpy as np

from ctc.exceptions import CtcError
from ctc.names import RECORD_FORMATS, RecordFormat
from ctc.record.layout import POSE_AXES, RecordLayout, layout_from_header, record_columns
from ctc.record.npz import read_npz, write_npz
from ctc.record.parquet import read_parquet, write_parquet

__all__ = [
    "CSV_CHUNK_ROWS",
    "RECORD_FILES",
    "RECORD_FORMATS",
    "Arrays",
    "RecordFormat",
    "format_of",
    "read_record_file",
    "record_format",
    "record_in",
    "write_csv",
    "write_record_file",
]

#: A run folder's record file of each format.
RECORD_FILES: dict[RecordFormat, str] = {fmt: f"record.{fmt}" for fmt in RECORD_FORMATS}
#: Rows formatted per call when a CSV record is written (bounds the text held in memory).
CSV_CHUNK_ROWS = 4096

#: A record's arrays by field: "t" (rows,) and each field of its layout, (rows, nq) or (rows, nv).
Arrays = Mapping[str, np.ndarray]


def record_format(value: object) -> RecordFormat:
    """The record format called ``value`` (one of :data:`RECORD_FORMATS`).

    Raises:
        CtcError: another value, the choices named.
    """
    for fmt in RECORD_FORMATS:
        if fmt == value:
            return fmt
    raise CtcError(f"record format: expected one of {', '.join(RECORD_FORMATS)}, got {value!r}")


def format_of(path: Path) -> RecordFormat:
    """The format of a record file by its suffix (``.parquet``, ``.csv``, ``.npz``).

    Raises:
        CtcError: another suffix.
    """
    suffix = path.suffix.lower().lstrip(".")
    for fmt in RECORD_FORMATS:
        if suffix == fmt:
            return fmt
    raise CtcError(f"{path}: not a record file (expected a {', '.join('.' + f for f in RECORD_FORMATS)} file)")


def record_in(folder: Path) -> Path | None:
    """The record file of a run folder (the first of :data:`RECORD_FILES` there), or None."""
    return next((folder / name for name in RECORD_FILES.values() if (folder / name).is_file()), None)


def write_record_file(
    file: IO[bytes], fmt: RecordFormat, layout: RecordLayout, arrays: Arrays, metadata: Mapping[str, str]
) -> None:
    """Write a record to a binary stream in format ``fmt`` (``metadata``: Parquet's key/value pairs)."""
    if fmt == "parquet":
        columns = record_columns(layout.q_names, layout.v_names, layout.q_units, layout.prismatic, layout.fields)
        values = [arrays["t"]]
        for name, _, _ in layout.fields:
            values += list(arrays[name].T)  # column views, copied a row group at a time
        writer = f"ctc version {metadata['ctc.version']}" if "ctc.version" in metadata else "ctc"
        write_parquet(file, list(zip(columns, values, strict=True)), metadata, created_by=writer)
    elif fmt == "csv":
        text = io.TextIOWrapper(file, encoding="utf-8", newline="")
        write_csv(text, layout, arrays)
        text.flush()
        text.detach()  # the caller's stream stays open
    else:
        write_npz(file, layout, arrays)


def write_csv(stream: IO[str], layout: RecordLayout, arrays: Arrays) -> None:
    """Write a record as CSV text, :data:`CSV_CHUNK_ROWS` rows at a time (see the module docstring)."""
    header = io.StringIO()
    columns = record_columns(layout.q_names, layout.v_names, layout.q_units, layout.prismatic, layout.fields)
    csv.writer(header, lineterminator="\r\n").writerow(columns)  # CR or LF in a name: quoted
    stream.write(header.getvalue()[: -len("\r\n")] + "\n")
    blocks = [arrays["t"][:, None], *(arrays[f[0]] for f in layout.fields)]
    row = ",".join(["%.17g"] * len(columns)) + "\n"
    for start in range(0, len(arrays["t"]), CSV_CHUNK_ROWS):
        chunk = np.hstack([a[start : start + CSV_CHUNK_ROWS] for a in blocks])  # (rows, columns)
        stream.write((row * len(chunk)) % tuple(chunk.ravel().tolist()))


def read_record_file(
    path: Path, fmt: RecordFormat | None = None
) -> tuple[RecordLayout, dict[str, np.ndarray], dict[str, str]]:
    """The layout, arrays and metadata of a record file of format ``fmt`` (default: by its suffix).

    Only a regular file is read (a FIFO, device or folder is refused unopened). Binary records
    are sized from their own headers before anything is allocated: a table beyond the file's bytes
    or the memory budget is refused (:func:`ctc.record.parquet.read_parquet`, :func:`ctc.record.npz.read_npz`).

    Raises:
        CtcError: the file is missing, not a regular file, of another suffix, too large, or not a
            ctc record (the reason named, on one line).
    """
    fmt = format_of(path) if fmt is None else fmt
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise CtcError(f"{path}: not a regular file")
        if fmt == "npz":
            return (*read_npz(path), {})
        if fmt == "csv":
            with open(path, newline="", encoding="utf-8") as f:
                layout = layout_from_header(next(csv.reader(f), []))
                with warnings.catch_warnings():
                    warnings.filterwarnings("ignore", "loadtxt: input contained no data", UserWarning)
                    table = np.loadtxt(f, delimiter=",", ndmin=2)
            return layout, _split(layout, table, path), {}
        names, columns, metadata = read_parquet(path)
        layout = layout_from_header(names)
        return layout, _split(layout, columns, path), metadata
    except CtcError:
        raise  # names the file already (ParquetError included)
    except MemoryError:
        raise CtcError(f"{path}: the record does not fit in this machine's memory") from None
    except (OSError, UnicodeDecodeError, csv.Error, ValueError, KeyError) as err:
        raise CtcError(f"{path}: not a readable ctc record ({' '.join(str(err).split())})") from err


def _split(layout: RecordLayout, table: np.ndarray | list[np.ndarray], path: Path) -> dict[str, np.ndarray]:
    """The arrays of a table (a 2-D array, or a list of columns) by field, checked against the layout's width."""
    widths = {"q": len(layout.q_names), "v": len(layout.v_names), "x": len(POSE_AXES)}
    width = 1 + sum(widths[dim] for _, dim, _ in layout.fields)
    got = len(table) if isinstance(table, list) else table.shape[1] if table.size else width
    if got != width:
        raise CtcError(f"{path}: expected {width} columns for nq={widths['q']}, nv={widths['v']}, got {got}")
    if isinstance(table, np.ndarray) and table.size == 0:
        table = np.empty((0, width))
    arrays: dict[str, np.ndarray] = {}
    col = 1
    if isinstance(table, list):
        arrays["t"] = table[0]
        for name, dim, _ in layout.fields:
            arrays[name] = np.column_stack(table[col : col + widths[dim]])
            col += widths[dim]
        return arrays
    arrays["t"] = table[:, 0]
    for name, dim, _ in layout.fields:
        arrays[name] = table[:, col : col + widths[dim]]
        col += widths[dim]
    return arrays
