"""The memory a run needs, checked before it starts.

A run holds in memory, for N = duration / dt steps and a robot of nq positions and nv velocities
(8-byte floats):

- the desired motion on RK4's half-step grid: (2N + 1) × (nq + 2 nv);
- the engine's record of q, v, τ: (N + 1) × (nq + 2 nv);
- the :class:`~ctc.record.result.SimulationResult`: (N + 1) × (1 + 2 nq + 6 nv).

:func:`check_run_size` refuses a run whose estimate exceeds :func:`memory_budget` (half of the
machine's physical memory), naming the estimate and the settings to change, instead of failing
with a ``MemoryError`` (or NumPy's "Maximum allowed size exceeded") after the robot is loaded, or
swapping for minutes. The record file is written a chunk at a time and needs no more.

The files ctc reads are bounded too, before they are read: a record's readers
(:mod:`ctc.record.files`) refuse a table whose size, computed from the file's own headers, is over
budget (:func:`over_budget`), and a TOML file (a run config, a sweep spec, its base) is read only
when it is a regular file of at most :data:`TOML_FILE_LIMIT` bytes.
"""

from __future__ import annotations

import math
import os

from ctc.exceptions import RunTooLarge

#: The budget where the machine's memory cannot be read [bytes].
FALLBACK_BUDGET = 4 * 2**30
#: The fraction of the physical memory a run may use.
BUDGET_FRACTION = 0.5
#: The largest TOML file ctc reads [bytes]: a run config, a sweep spec or its base. ctc's own
#: ``config.toml`` is about 1 KiB; 8 MiB holds some 400 000 numbers (long grid axes, waypoint tables)
#: and Python's tomllib parses it in about 5 s.
TOML_FILE_LIMIT = 8 * 2**20


def physical_memory() -> int | None:
    """The machine's physical memory [bytes], or None where the system does not say."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def memory_budget() -> int:
    """The memory a run may use [bytes]: :data:`BUDGET_FRACTION` of the physical memory."""
    total = physical_memory()
    return FALLBACK_BUDGET if not total else int(BUDGET_FRACTION * total)


def run_bytes(steps: float, nq: int, nv: int) -> float:
    """The estimated memory of a run of ``steps`` steps [bytes] (see the module docstring); inf if huge."""
    width = nq + 2 * nv
    numbers = (2 * steps + 1) * width + (steps + 1) * width + (steps + 1) * (1 + 2 * nq + 6 * nv)
    return 8.0 * numbers


def format_bytes(n: float) -> str:
    """Bytes as text with a binary unit ("1.5 GiB"); beyond 1024 PiB in bytes ("2.5e+30 bytes")."""
    if not math.isfinite(n):
        return "more bytes than a float counts"
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024:
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n * 1024**6:.3g} bytes"


def check_run_size(duration: object, dt: object, nq: int, nv: int, budget: int | None = None) -> None:
    """Refuse a run whose record would exceed the memory budget.

    Values that are not finite positive numbers are left to :func:`ctc.simulation.simulate`,
    which names them.

    Args:
        duration: simulated time [s].
        dt: RK4 step [s].
        nq: positions of the robot.
        nv: velocities of the robot.
        budget: the budget [bytes]; default :func:`memory_budget`.

    Raises:
        RunTooLarge: the estimate exceeds the budget; the message gives both and the flags to change.
    """
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (duration, dt)):
        return
    duration, dt = float(duration), float(dt)  # type: ignore[arg-type]
    if not (math.isfinite(duration) and math.isfinite(dt) and duration > 0 and dt > 0):
        return
    steps = duration / dt  # inf when it overflows
    need = run_bytes(steps, nq, nv)
    budget = memory_budget() if budget is None else budget
    over = over_budget(need, budget)
    if over is None:
        return
    count = f"{round(steps)}" if steps < 1e9 else f"{steps:.3g}"
    raise RunTooLarge(
        f"duration {duration:g} s at dt = {dt:g} s is {count} steps: the record needs {format_bytes(need)} "
        f"({8 * (3 * (nq + 2 * nv) + 1 + 2 * nq + 6 * nv)} bytes a step for nq = {nq}, nv = {nv}), {over}; "
        f"shorten --duration (simulation.duration) or take a longer --dt (simulation.dt)",
        steps=steps,
        bytes_needed=need,
        budget=budget,
    )


def over_budget(nbytes: float, budget: int | None = None) -> str | None:
    """Why ``nbytes`` exceed the memory budget, as the end of a message; None when they fit.

    Args:
        nbytes: the memory asked for [bytes] (may be inf).
        budget: the budget [bytes]; default :func:`memory_budget`.

    Returns:
        None, or "more than the memory budget of 11.5 GiB (half of this machine's 23 GiB)".
    """
    budget = memory_budget() if budget is None else budget
    if nbytes <= budget:
        return None
    total = physical_memory()
    of = ""
    if total and budget == int(BUDGET_FRACTION * total):
        of = f" (half of this machine's {format_bytes(total)})"
    elif not total and budget == FALLBACK_BUDGET:
        of = " (the default where the machine's memory is unknown)"
    return f"more than the memory budget of {format_bytes(budget)}{of}"
