"""The one interface an executor implements, and the bounded pool loop the local executors share.

An executor runs chunk tasks (:class:`~ctc.sweeps.chunk.ChunkTask`) with a function and yields each
task's rows as the task finishes, in any order::

    class Executor(Protocol):
        workers: int                                   # chunks it runs at once (sizes the chunks)
        def run(self, fn, tasks) -> Iterator[rows]:    # fn(task) -> rows; tasks: an iterable, read lazily
        def close(self) -> None:                       # stop, cancel what has not started

``fn`` and every task are picklable plain data (the function :func:`ctc.sweeps.chunk.run_chunk` by
reference), so an executor may send them anywhere that has ctc installed. Plugging in another
engine (Ray, a batch queue) is a class with these three members, passed as
``ctc.sweep(spec, executor=MyExecutor(...))``. Results do not depend on the executor: each case is
computed alone, and the table is sorted by case id.
"""

from __future__ import annotations

import concurrent.futures as cf
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol, runtime_checkable

from ctc.sweeps.chunk import ChunkTask

__all__ = ["ChunkFn", "Executor", "PoolExecutor", "Rows"]

#: The rows of one chunk (:func:`ctc.sweeps.chunk.run_chunk`).
Rows = list[dict[str, Any]]
#: What runs one chunk.
ChunkFn = Callable[[ChunkTask], Rows]


@runtime_checkable
class Executor(Protocol):
    """Runs chunks of a sweep (see the module docstring)."""

    workers: int

    def run(self, fn: ChunkFn, tasks: Iterable[ChunkTask]) -> Iterator[Rows]:
        """``fn(task)`` for every task, yielded as each finishes (any order)."""
        ...

    def close(self) -> None:
        """Stop: cancel the tasks not started, release the workers."""
        ...


class PoolExecutor:
    """An executor on a :class:`concurrent.futures.Executor`, with at most ``2 workers + 1`` tasks in flight.

    Args:
        pool: the pool (its workers run the chunks).
        workers: its number of workers.
    """

    def __init__(self, pool: cf.Executor, workers: int) -> None:
        self.pool, self.workers = pool, workers

    def run(self, fn: ChunkFn, tasks: Iterable[ChunkTask]) -> Iterator[Rows]:
        """``fn(task)`` for every task, yielded as each finishes; tasks are read as room frees up."""
        pending: set[cf.Future[Rows]] = set()
        source = iter(tasks)
        exhausted = False
        try:
            while True:
                while not exhausted and len(pending) < 2 * self.workers + 1:
                    task = next(source, None)
                    if task is None:
                        exhausted = True
                    else:
                        pending.add(self.pool.submit(fn, task))
                if not pending:
                    return
                done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for future in done:
                    yield future.result()
        finally:
            for future in pending:
                future.cancel()

    def close(self) -> None:
        """Cancel the tasks not started and wait for the running ones."""
        self.pool.shutdown(wait=True, cancel_futures=True)
