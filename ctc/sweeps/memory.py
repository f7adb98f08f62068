"""The memory a sweep needs, estimated from its spec and checked before anything is built.

For n cases, d axes and a robot of nv velocities (8-byte numbers), a sweep holds:

- a random or Latin-hypercube design: the points u, (n, d), and while they are drawn a few (n,)
  arrays: :math:`8 n d + 24 n`;
- grouping the cases of a random design by the models they share (m axes of
  :func:`~ctc.sweeps.cases.is_model_axis`): :math:`32 n m + 24 n` while it sorts;
- the id of every case, as 64-bit numbers (:math:`8 n`), and those of the finished ones read back
  from the folder (:math:`8 n`);
- at the end, the results table: each row's fixed columns, its axis values and its
  :data:`~ctc.sweeps.metrics.JOINT_METRICS` (nv numbers each) — the parts, the sorted copy and the
  filtered one: :data:`TABLE_COPIES` times the row — and the summary's per-row figures (64 bytes)
  (measured here, 10⁵ to 3·10⁵ rows of 240 bytes: 608 bytes of RSS a row, 2.5 rows);
- the chunks running: one per worker, each's records at most :data:`~ctc.sweeps.chunk.CHUNK_BYTES`.

:func:`check_sweep_size` refuses a sweep whose estimate exceeds the budget: :func:`ctc.budget.memory_budget`
(half of the physical memory), or what the address-space limit (``ulimit -v``) leaves this process
if that is less, naming both, instead of a ``MemoryError`` after the cases ran.
"""

from __future__ import annotations

import dataclasses
import math
import os
import resource
from typing import NamedTuple

from ctc.exceptions import InvalidConfig
from ctc.sweeps.cases import is_model_axis
from ctc.sweeps.chunk import CHUNK_BYTES
from ctc.sweeps.metrics import JOINT_METRICS
from ctc.sweeps.spec import SweepSpec

__all__ = ["TABLE_COPIES", "Budget", "check_sweep_size", "row_bytes", "sweep_budget", "sweep_bytes"]

#: Copies of the results table at the end: the parts read back, the table sorted by id, a filtered one.
TABLE_COPIES = 3
#: Bytes of a row's columns besides the axes and the per-joint figures: id (16 + offset), index, seed,
#: status (up to 9 + offset), message (offset and 12 on average), steps, diverged_at_s, peak_abs_error,
#: wall_time_s, validity bits.
_FIXED_ROW = 20 + 8 + 8 + 13 + 16 + 8 + 8 + 8 + 8 + 3
_GIB = 2**30


class Budget(NamedTuple):
    """The memory a sweep may use [bytes], and where the figure comes from (for the message)."""

    bytes: int
    source: str


def row_bytes(spec: SweepSpec, nv: int) -> int:
    """The bytes of one row of the results table (see the module docstring)."""
    from ctc.memo import canonical_json
    from ctc.sweeps.table import axis_type

    total = _FIXED_ROW + len(JOINT_METRICS) * (4 + 8 * nv)
    for axis in spec.axes:
        kind = axis_type(axis)
        if kind in ("bool", "int64", "float64"):
            total += 8
        elif kind == "list":
            total += 4 + 8 * max(len(v) for v in axis.values)
        else:
            total += 4 + max(len(canonical_json(v).encode()) for v in axis.values)
    return total


def sweep_bytes(spec: SweepSpec, nv: int, workers: int = 1) -> float:
    """The estimated peak memory of a sweep [bytes] (see the module docstring).

    Args:
        spec: the checked spec.
        nv: velocities of its base robot.
        workers: chunks run at once.
    """
    n, d = float(spec.n), len(spec.axes)
    total = 16 * n  # every case's id and the finished ones'
    if spec.design != "grid":
        total += 8 * n * d + 24 * n
        m = sum(map(is_model_axis, spec.axes))
        if m:
            total += 32 * n * m + 24 * n
    total += n * (TABLE_COPIES * row_bytes(spec, nv) + 64)
    return total + workers * CHUNK_BYTES


def _address_space_left() -> int | None:
    """What the soft address-space limit (``ulimit -v``) leaves this process [bytes], or None without one."""
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY:
        return None
    try:
        with open("/proc/self/statm", "rb") as f:
            mapped = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        mapped = 0
    return max(0, soft - mapped)


def sweep_budget() -> Budget:
    """The memory a sweep may use: the run budget, or less where the address-space limit leaves less."""
    from ctc import budget

    total = budget.physical_memory()
    limit = budget.memory_budget()
    source = f"half of this machine's {total / _GIB:.3g} GiB" if total else "the default where the memory is unknown"
    left = _address_space_left()
    if left is not None and left < limit:
        return Budget(left, "what the address-space limit (ulimit -v) leaves this process")
    return Budget(limit, source)


def check_sweep_size(spec: SweepSpec, nv: int, workers: int = 1, budget: Budget | None = None) -> None:
    """Refuse a sweep whose estimated memory exceeds the budget, before its cases are made.

    Args:
        spec: the checked spec.
        nv: velocities of its base robot.
        workers: chunks run at once.
        budget: the budget (default :func:`sweep_budget`).

    Raises:
        InvalidConfig: the estimate exceeds the budget; the message gives both, per case, and the
            number of cases that fit.
    """
    need = sweep_bytes(spec, nv, workers)
    budget = budget or sweep_budget()
    if need <= budget.bytes:
        return
    fixed = sweep_bytes(dataclasses.replace(spec, n=0), nv, workers)  # no case: the chunks
    per_case = (need - fixed) / spec.n
    fit = max(0, math.floor((budget.bytes - fixed) / per_case))
    raise InvalidConfig(
        "sweep.n",
        f"{spec.n} cases of {len(spec.axes)} axes ({spec.design}) need about {need / _GIB:.3g} GiB "
        f"({per_case:.0f} bytes a case), more than the memory budget of {budget.bytes / _GIB:.3g} GiB "
        f"({budget.source}): run at most {fit} cases in one sweep (split it, or fewer axes)",
    )
