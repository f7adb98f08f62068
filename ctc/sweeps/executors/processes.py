"""Worker processes: each builds its robots from the config it receives; nothing C++ is pickled.

The path for cases that hold the GIL (controllers the kernel cannot run go through the Python
loop) and for isolating runs from one another. Workers start by ``spawn`` (a fresh interpreter,
no forked threads or OpenMP state), import ctc, and keep one memo per spec
(:func:`ctc.sweeps.chunk.context_for`), so each loads the robot once.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing

from ctc.sweeps.executors.base import PoolExecutor

__all__ = ["ProcessExecutor"]


class ProcessExecutor(PoolExecutor):
    """Chunks on ``workers`` processes (default: the cores this process may use).

    Args:
        workers: the processes.
    """

    def __init__(self, workers: int | None = None) -> None:
        from ctc.engines.kernel import usable_cores

        n = workers or usable_cores()
        pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"))
        super().__init__(pool, n)
