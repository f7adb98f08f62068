"""The Parquet codec (ctc.record.parquet): exact round trips, files Arrow reads (pandas, MATLAB), lies refused."""

from __future__ import annotations

import io
import os
import re

import hostile_records as hostile
import numpy as np
import pytest

import ctc.budget
import ctc.record.parquet
from ctc.exceptions import CtcError
from ctc.record.parquet import ParquetError, read_parquet, write_parquet

NAMES = ["t [s]", "q_a,b [rad]", 'v_"x" [rad/s]', "tau_ü [N m]"]


def table(rng, rows: int) -> list[tuple[str, np.ndarray]]:
    values = rng.standard_normal((rows, len(NAMES))) * 10.0 ** rng.integers(-300, 300, (rows, len(NAMES)))
    values[:3, 1] = [np.inf, -np.inf, np.nan][: min(3, rows)] if rows else []
    return [(name, values[:, i]) for i, name in enumerate(NAMES)]  # strided columns


def write(path, columns, metadata=None):
    with open(path, "wb") as f:
        write_parquet(f, columns, metadata)
    return path


@pytest.mark.parametrize("rows", [0, 1, 7, 2500])
def test_round_trip_is_bit_exact_across_row_groups(tmp_path, rng, monkeypatch, rows):
    """Any doubles (inf, NaN, 1e±300), names with commas, quotes and non-ASCII, 1000-row groups: read back exactly."""
    monkeypatch.setattr(ctc.record.parquet, "ROW_GROUP_ROWS", 1000)
    columns = table(rng, rows)
    names, back, meta = read_parquet(write(tmp_path / "x.parquet", columns, {"ctc.version": "1", "k": "ü"}))
    assert names == NAMES and meta == {"ctc.version": "1", "k": "ü"}
    for (_, want), got in zip(columns, back, strict=True):
        assert got.dtype == np.float64 and got.shape == (rows,)
        assert np.array_equal(want.view(np.uint64), got.view(np.uint64))  # bit for bit, NaN included


def test_arrow_reads_the_file_as_pandas_and_matlab_do(tmp_path, rng, monkeypatch):
    """Arrow's reader (under pandas.read_parquet; its C++ library is what MATLAB's parquetread uses) sees the table."""
    pq = pytest.importorskip("pyarrow.parquet")
    monkeypatch.setattr(ctc.record.parquet, "ROW_GROUP_ROWS", 1000)
    columns = table(rng, 2500)
    path = write(tmp_path / "x.parquet", columns, {"ctc.version": "1"})
    arrow = pq.read_table(path)
    assert arrow.column_names == NAMES and arrow.num_rows == 2500
    assert arrow.schema.metadata == {b"ctc.version": b"1"}
    assert pq.ParquetFile(path).metadata.num_row_groups == 3
    for i, (_, want) in enumerate(columns):
        assert np.array_equal(arrow.column(i).to_numpy(), want, equal_nan=True)


def test_a_file_written_by_arrow_is_read_through_it(tmp_path, rng):
    """A record re-saved by pandas/pyarrow (nullable, compressed, dictionary columns): read back through pyarrow."""
    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    values = rng.standard_normal((50, 2))
    path = tmp_path / "arrow.parquet"
    pq.write_table(pa.table({"a [s]": values[:, 0], "b": values[:, 1]}), path, compression="snappy")
    names, back, _ = read_parquet(path)
    assert names == ["a [s]", "b"] and np.array_equal(np.column_stack(back), values)


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (b"", "not a Parquet file"),
        (b"PAR1" + b"x" * 20, "not a Parquet file (no footer)"),
        (b"t [s],q\n1,2\n", "not a Parquet file"),
    ],
)
def test_other_files_are_refused_by_name(tmp_path, data, needle):
    """An empty file, a truncated one, a CSV: ParquetError (a ValueError) naming the file."""
    path = tmp_path / "bad.parquet"
    path.write_bytes(data)
    with pytest.raises(ParquetError, match=re.escape(needle)) as info:
        read_parquet(path)
    assert "bad.parquet" in str(info.value) and isinstance(info.value, ValueError)


def test_columns_of_different_lengths_are_refused():
    """The writer checks its input: every column (rows,), named in the error."""
    with pytest.raises(ParquetError, match="'b'"):
        write_parquet(io.BytesIO(), [("a", np.zeros(3)), ("b", np.zeros(2))])


# ------------------------------------------------------------ hostile footers (hardening round three, item 6)

#: One page of ten doubles at offset 4, and a one-column schema: the pieces the hostile footers lie about.
TEN = hostile.page(np.arange(10.0))


def one_page_file(rows: int = 10, offset: int = 4, size: int = len(TEN), body: bytes = TEN) -> bytes:
    """A file of one page and a footer that may lie about its rows, its chunk's offset or its size."""
    group = hostile.row_group([hostile.chunk(offset, size, rows)], rows)
    return hostile.parquet_file(body, hostile.footer(hostile.schema(["t [s]"]), rows, [group]))


def shared_page_file(columns: int, padding: int = 0) -> bytes:
    """``columns`` column chunks that all point at the one page (``padding`` unreferenced bytes after it)."""
    chunks = [hostile.chunk(4, len(TEN), 10, f"c{k}") for k in range(columns)]
    names = [f"c{k}" for k in range(columns)]
    body = TEN + b"\x00" * padding
    return hostile.parquet_file(body, hostile.footer(hostile.schema(names), 10, [hostile.row_group(chunks, 10)]))


def nested(depth: int) -> bytes:
    """A footer whose field 2 holds structs nested ``depth`` deep (field 1 of each)."""
    return bytes([0x19, 0x1C]) + b"\x1c" * depth + b"\x00" * (depth + 2)


def footer_only(meta: bytes) -> bytes:
    return hostile.parquet_file(b"", meta)


HOSTILE_FILES = {
    "1e12 rows": (one_page_file(rows=10**12), "the footer's 1000000000000 rows of 1 column are 7.28 TiB of doubles"),
    "1500 chunks on one page": (shared_page_file(1500), "the footer's 10 rows of 1500 columns are 117 KiB of doubles"),
    "2 chunks on one page": (shared_page_file(2, padding=len(TEN)), "column 'c0' and column 'c1' share the bytes 4-"),
    "a page past the file": (one_page_file(offset=10**9), "column 't [s]' (row group 0): its pages at bytes 10000"),
    "a page in the footer": (one_page_file(offset=4 + len(TEN)), "lie outside the file's pages (bytes 4-"),
    "a chunk longer than it": (one_page_file(size=len(TEN) + 50), "lie outside the file's pages (bytes 4-"),
    "negative rows": (one_page_file(rows=-1), "footer field num_rows: expected a whole number >= 0, got -1"),
    "a 77-bit row count": (one_page_file(rows=2**76), "an integer longer than 64 bits in the metadata"),
    "schema of integers": (
        footer_only(
            hostile.struct(
                (2, hostile.LIST, hostile.lst(hostile.I32, [hostile.i(1), hostile.i(2)])),
                (3, hostile.I64, hostile.i(0)),
            )
        ),
        "footer field schema[0]: expected a struct, got 1",
    ),
    "schema a string": (
        footer_only(hostile.struct((2, hostile.BINARY, hostile.text("x")))),
        "footer field schema: expected a list",
    ),
    "200 000 nested structs": (footer_only(nested(200_000)), "the metadata nests deeper than 64 levels"),
    "a truncated map": (footer_only(bytes([0x1B, 0x02])), "truncated metadata"),
    "a truncated map entry": (footer_only(bytes([0x1B, 0x02, 0x55]) + hostile.i(1)), "truncated metadata"),
    "a list longer than the footer": (footer_only(bytes([0x19, 0xF5]) + hostile.varint(10**9)), "truncated metadata"),
    "an unknown thrift type": (footer_only(bytes([0x1D, 0x00])), "unknown thrift type 13 in the metadata"),
    "a page of no values": (
        one_page_file(body=hostile.page(np.zeros(0)) + TEN, size=len(TEN) + len(hostile.page(np.zeros(0)))),
        "a page of 0 values",
    ),
}


@pytest.mark.parametrize(("data", "needle"), HOSTILE_FILES.values(), ids=HOSTILE_FILES)
def test_a_lying_footer_is_refused_by_one_parquet_error(tmp_path, data, needle):
    """Counts, offsets, types and nesting are checked against the bytes present: one ParquetError, a CtcError."""
    path = tmp_path / "bad.parquet"
    path.write_bytes(data)
    with pytest.raises(ParquetError) as info:
        read_parquet(path)
    assert needle in str(info.value) and str(info.value).startswith(f"{path}: ")
    assert isinstance(info.value, CtcError) and isinstance(info.value, ValueError) and info.value.path == str(path)


def test_the_hand_made_files_are_valid_parquet(tmp_path):
    """The hostile files' encoder writes what ctc reads: one page of ten doubles, two columns of one row group."""
    path = tmp_path / "ok.parquet"
    path.write_bytes(one_page_file())
    names, columns, _ = read_parquet(path)
    assert names == ["t [s]"] and np.array_equal(columns[0], np.arange(10.0))
    path.write_bytes(hostile.plain_table({"a": np.arange(3.0), "b": -np.arange(3.0)}))
    assert [c.tolist() for c in read_parquet(path)[1]] == [[0, 1, 2], [0, -1, -2]]


def test_a_table_beyond_the_memory_budget_is_refused_before_it_is_read(tmp_path, monkeypatch):
    """2000 rows of 1 column (15.6 KiB) under a 12.5 KiB budget: refused naming both, before any allocation."""
    monkeypatch.setattr(ctc.budget, "memory_budget", lambda: 128 * 100)
    path = tmp_path / "x.parquet"
    body = hostile.page(np.arange(2000.0))
    path.write_bytes(one_page_file(rows=2000, size=len(body), body=body))
    monkeypatch.setattr(np, "empty", lambda *a, **k: pytest.fail("allocated"))
    with pytest.raises(ParquetError, match=re.escape("15.6 KiB of doubles, more than the memory budget of 12.5 KiB")):
        read_parquet(path)


def test_a_footer_beyond_its_bound_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    """A footer longer than budget / 128 (its parsed objects' worst size) is refused naming its length."""
    monkeypatch.setattr(ctc.budget, "memory_budget", lambda: 128 * 100)
    path = tmp_path / "x.parquet"
    meta = hostile.struct((6, hostile.BINARY, hostile.text("x" * 200)))
    path.write_bytes(footer_only(meta))
    with pytest.raises(ParquetError, match=re.escape(f"a footer of {len(meta)} bytes, more than the 100 bytes")):
        read_parquet(path)


def test_a_fifo_is_refused_as_not_a_regular_file(tmp_path):
    """A FIFO named x.parquet (a writer holding it open, so no read waits forever): one ParquetError."""
    path = tmp_path / "x.parquet"
    os.mkfifo(path)
    writer = os.open(path, os.O_RDWR | os.O_NONBLOCK)  # Linux opens a FIFO read-write at once
    try:
        os.write(writer, b"PAR1" * 4)
        with pytest.raises(ParquetError, match="not a regular file"):
            read_parquet(path)
    finally:
        os.close(writer)
