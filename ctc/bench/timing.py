"""The benchmark's clock: functions timed in alternating rounds, wall and CPU time of each call, medians.

Every side of a comparison runs once per round, in turn, so that a drift of the shared machine (another
session's job starting) hits all sides alike; a figure is the median over the rounds. Each call is
timed on two clocks at once:

- ``wall_s``: ``time.perf_counter`` (what a user waits);
- ``cpu_s``: ``time.process_time``, the CPU time of every thread of this process. Not
  ``time.thread_time``: ``ctc.simulate`` runs its compiled loop on a worker thread, which the calling
  thread's clock would miss. Nothing else runs in the benchmark's process meanwhile, so the figure is
  the call's own work; unlike wall time it does not grow when another session takes the core (the
  machine schedules sessions fairly), which is what makes a ratio of two of them steady under load.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import NamedTuple

__all__ = ["Timed", "interleaved"]


class Timed(NamedTuple):
    """Medians over the rounds of one function's calls: wall time [s] and CPU time of the process [s]."""

    wall_s: float
    cpu_s: float


def interleaved(fns: dict[str, Callable[[], object]], repeats: int, warmup: bool = True) -> dict[str, Timed]:
    """Each function timed once per round for ``repeats`` rounds (after one unmeasured call each if ``warmup``).

    Args:
        fns: the functions by name, called with no argument.
        repeats: rounds (≥ 1).
        warmup: call each function once before the rounds.

    Returns:
        {name: Timed(median wall time [s], median CPU time [s])}.
    """
    for fn in fns.values() if warmup else ():
        fn()
    walls: dict[str, list[float]] = {key: [] for key in fns}
    cpus: dict[str, list[float]] = {key: [] for key in fns}
    for _ in range(repeats):
        for key, fn in fns.items():
            cpu, wall = time.process_time(), time.perf_counter()
            fn()
            walls[key].append(time.perf_counter() - wall)
            cpus[key].append(time.process_time() - cpu)
    return {key: Timed(statistics.median(walls[key]), statistics.median(cpus[key])) for key in fns}
