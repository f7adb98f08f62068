"""The Parquet codec (ctc.record.parquet): exact round trips, and files that Arrow's reader (pandas, MATLAB) opens."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest

import ctc.record.parquet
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
