"""Executors of a sweep: threads (default), processes, dask; and the interface to plug in another.

=============  ===================================================================================
``threads``    worker threads of this process, each chunk one kernel batch, the GIL released
``processes``  a pool of spawned processes, each building its robots from the config it receives
``dask``       a ``dask.distributed`` cluster: a LocalCluster here, or ``tcp://HOST:PORT``
=============  ===================================================================================

Any object with ``workers``, ``run(fn, tasks)`` and ``close()`` (:class:`~.base.Executor`) is an
executor too.
"""

from __future__ import annotations

from ctc.exceptions import InvalidConfig
from ctc.names import EXECUTORS, ExecutorName
from ctc.sweeps.executors.base import Executor

__all__ = ["EXECUTORS", "Executor", "ExecutorName", "check_executor", "make_executor"]


def check_executor(name: str, *, workers: int | None = None, scheduler: str | None = None) -> None:
    """Check an executor's settings, starting nothing (a sweep does it before it opens its folder).

    Raises:
        InvalidConfig: an unknown name, a scheduler for another executor or not of the form
            ``tcp://HOST:PORT`` (:func:`~ctc.sweeps.executors.address.check_address`), or workers < 1.
    """
    from ctc.sweeps.executors.address import check_address

    if name not in EXECUTORS:
        raise InvalidConfig("executor", f"unknown executor {name!r}", EXECUTORS)
    if scheduler is not None and name != "dask":
        raise InvalidConfig("scheduler", f"a scheduler address is for the dask executor, not {name!r}")
    if scheduler is not None:
        check_address(scheduler)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InvalidConfig("workers", f"expected a whole number >= 1, got {workers!r}")


def make_executor(name: str, *, workers: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor called ``name``.

    Args:
        name: one of :data:`EXECUTORS`.
        workers: threads, processes or LocalCluster workers (default: the cores this process may use).
        scheduler: the dask scheduler's address (``tcp://HOST:PORT``); dask only.

    Raises:
        InvalidConfig: what :func:`check_executor` refuses.
        CtcError: an executor that cannot start (a scheduler that does not answer as one in time).
    """
    check_executor(name, workers=workers, scheduler=scheduler)
    if name == "threads":
        from ctc.sweeps.executors.threads import ThreadExecutor

        return ThreadExecutor(workers)
    if name == "processes":
        from ctc.sweeps.executors.processes import ProcessExecutor

        return ProcessExecutor(workers)
    from ctc.sweeps.executors.dask import DaskExecutor

    return DaskExecutor(scheduler, workers)
