"""The default executor: worker threads, each running its chunks as kernel batches with the GIL released.

Each thread builds a chunk's inputs (Python, holding the GIL) and runs it as one batch on one
kernel thread (:func:`ctc.engines.kernel.run_batch` releases the GIL), so while one thread builds,
the others step: ``workers`` threads keep that many cores busy. The inputs share the process's
:class:`~ctc.memo.Memo` (robots, models and grids built once).
"""

from __future__ import annotations

import concurrent.futures as cf

from ctc.sweeps.executors.base import PoolExecutor

__all__ = ["ThreadExecutor"]


class ThreadExecutor(PoolExecutor):
    """Chunks on ``workers`` threads of this process (default: the cores it may use).

    Args:
        workers: the threads.
    """

    def __init__(self, workers: int | None = None) -> None:
        from ctc.engines.kernel import usable_cores

        n = workers or usable_cores()
        super().__init__(cf.ThreadPoolExecutor(max_workers=n, thread_name_prefix="ctc-sweep"), n)
