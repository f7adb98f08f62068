"""The results table: rows of :mod:`ctc.sweeps.metrics` as a pyarrow table with one fixed schema.

The schema is a function of the spec alone (an axis column's type of its values: bool, int64,
float64, string, list of float64 for per-joint lists, or JSON text for values of mixed kinds), so
chunks written by different runs of a resumed sweep concatenate into the same table. The final
table is sorted by case id: the same sweep gives the same table whichever executor ran it, in
whatever order its chunks finished.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ctc.exceptions import CtcError
from ctc.memo import canonical_json
from ctc.sweeps.axes import Axis
from ctc.sweeps.metrics import JOINT_METRICS
from ctc.sweeps.spec import SweepSpec

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = ["axis_type", "id_numbers", "pyarrow_module", "rows_to_table", "schema", "sorted_by_id", "write_parquet"]


def pyarrow_module() -> Any:
    """pyarrow, imported when a sweep writes or reads its table.

    Raises:
        CtcError: pyarrow is not installed (``pip install 'ctc[sweep]'``).
    """
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise CtcError("sweeps need pyarrow: pip install 'ctc[sweep]'") from None
    return pyarrow


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def axis_type(axis: Axis) -> str:
    """The column type of an axis: "bool", "int64", "float64", "string", "list" (of float64) or "json"."""
    if axis.kind in ("uniform", "loguniform"):
        return "float64"
    if axis.kind == "integers":
        return "int64"
    values = axis.values
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "int64"
    if all(map(_number, values)):
        return "float64"
    if all(isinstance(v, str) for v in values):
        return "string"
    if all(isinstance(v, list) and all(map(_number, v)) for v in values):
        return "list"
    return "json"


def _arrow_type(pa: Any, kind: str) -> Any:
    return {
        "bool": pa.bool_(),
        "int64": pa.int64(),
        "float64": pa.float64(),
        "string": pa.string(),
        "list": pa.list_(pa.float64()),
        "json": pa.string(),
    }[kind]


def schema(spec: SweepSpec) -> pa.Schema:
    """The table's schema: id, index, seed, the axes, status, message, engine, steps, the figures, wall time."""
    pa = pyarrow_module()
    columns = [("id", pa.string()), ("index", pa.int64()), ("seed", pa.int64())]
    columns += [(a.key, _arrow_type(pa, axis_type(a))) for a in spec.axes]
    columns += [
        ("status", pa.string()),
        ("message", pa.string()),
        ("engine", pa.string()),
        ("steps", pa.int64()),
        ("diverged_at_s", pa.float64()),
        ("stable_predicted", pa.bool_()),
        ("peak_abs_error", pa.float64()),
        *((name, pa.list_(pa.float64())) for name in JOINT_METRICS),
        ("wall_time_s", pa.float64()),
    ]
    return pa.schema(columns)


def _axis_value(kind: str, value: Any) -> Any:
    if kind == "json":
        return canonical_json(value)
    if kind == "float64":
        return float(value)
    if kind == "list":
        return [float(v) for v in value]
    return value


def rows_to_table(spec: SweepSpec, rows: Sequence[dict[str, Any]]) -> pa.Table:
    """The rows of :func:`ctc.sweeps.chunk.run_chunk` as a table of :func:`schema`."""
    pa = pyarrow_module()
    sch = schema(spec)
    kinds = {a.key: axis_type(a) for a in spec.axes}
    data: dict[str, list[Any]] = {name: [] for name in sch.names}
    for row in rows:
        for name in sch.names:
            if name in kinds:
                data[name].append(_axis_value(kinds[name], row["values"][name]))
            else:
                data[name].append(row[name])
    return pa.Table.from_pydict(data, schema=sch)


def sorted_by_id(table: pa.Table) -> pa.Table:
    """The table sorted by case id, one row per id (the first of repeated ones), in one chunk per column."""
    pc = _compute()
    table = table.sort_by("id").combine_chunks()
    if table.num_rows > 1:
        ids = table.column("id").chunk(0)
        repeated = pc.equal(ids.slice(1), ids.slice(0, len(ids) - 1))
        if pc.any(repeated).as_py():
            keep = pyarrow_module().concat_arrays([pyarrow_module().array([True]), pc.invert(repeated)])
            table = table.filter(keep).combine_chunks()
    return table


#: Each hex digit's value by its ASCII code (255: not a lower-case hex digit, as ``case_id`` writes them).
_HEX = np.full(256, 255, dtype=np.uint8)
_HEX[np.frombuffer(b"0123456789abcdef", dtype=np.uint8)] = np.arange(16, dtype=np.uint8)


def id_numbers(ids: Any) -> tuple[np.ndarray, np.ndarray]:
    """The case ids of a column as 64-bit numbers (:func:`~ctc.sweeps.cases.id_number`), without a list of strings.

    Args:
        ids: a pyarrow string array or chunked array (a table's ``id`` column).

    Returns:
        ``(numbers, valid)``, both shape (rows,): uint64 numbers, and True where the row holds 16 hex
        digits (nulls and other text are False, their number 0).
    """
    pa, pc = pyarrow_module(), _compute()
    column = ids.combine_chunks() if hasattr(ids, "combine_chunks") else ids
    n = len(column)
    if n == 0:
        return np.zeros(0, dtype=np.uint64), np.zeros(0, dtype=bool)
    column = column.cast(pa.string())
    valid = pc.fill_null(pc.equal(pc.binary_length(column), 16), False)
    digits = pc.if_else(valid, column, pa.scalar("0" * 16)).cast(pa.binary())  # every row 16 bytes, contiguous
    offsets = np.frombuffer(digits.buffers()[1], dtype=np.int32)[digits.offset : digits.offset + n + 1]
    raw = np.frombuffer(digits.buffers()[2], dtype=np.uint8)[offsets[0] : offsets[0] + 16 * n]
    nibbles = _HEX[raw].reshape(n, 16)
    ok = valid.to_numpy(zero_copy_only=False) & (nibbles != 255).all(axis=1)
    numbers = np.zeros(n, dtype=np.uint64)
    for j in range(16):
        numbers = (numbers << np.uint64(4)) | nibbles[:, j].astype(np.uint64)
    numbers[~ok] = 0
    return numbers, ok


def _compute() -> Any:
    import pyarrow.compute

    return pyarrow.compute


def write_parquet(table: pa.Table, path: str | os.PathLike[str]) -> None:
    """Write a table as Parquet atomically (a reader sees the old file or the new one, never half of one)."""
    from ctc.atomic import open_atomic

    pq = pyarrow_module().parquet
    with open_atomic(path, "wb") as f:
        pq.write_table(table, f, compression="zstd")
