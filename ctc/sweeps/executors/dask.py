"""Chunks on a ``dask.distributed`` cluster: an embedded ``LocalCluster``, or one the user started.

Without an address, a :class:`distributed.LocalCluster` of ``workers`` single-threaded worker
processes runs on this machine. With ``tcp://HOST:PORT``, the chunks go to an existing cluster::

    dask scheduler --port 8786                       # on one machine
    dask worker tcp://HOST:8786 --nthreads 1         # on each worker machine (ctc installed there)
    ctc sweep spec.toml --out DIR --executor dask --scheduler tcp://HOST:8786

Each chunk is one task (one kernel batch on a worker, :func:`ctc.sweeps.chunk.run_chunk`); its
inputs are plain data, so a worker needs only ctc installed (URDF paths must exist there: the spec's
base holds absolute paths). At most ``2 threads + 1`` chunks are in flight, so memory stays bounded
on both sides. A worker lost mid-chunk (killed, crashed, its machine gone) loses nothing: the
scheduler runs its chunks again on the others; a chunk that kills three workers in a row
(``distributed.scheduler.allowed-failures``) is reported as an error.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator
from typing import Any

from ctc.exceptions import CtcError
from ctc.sweeps.chunk import ChunkTask
from ctc.sweeps.executors.base import ChunkFn, Rows

__all__ = ["DaskExecutor"]


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise CtcError("the dask executor needs dask.distributed: pip install 'ctc[sweep]'") from None
    return distributed


class DaskExecutor:
    """Chunks as tasks of a dask cluster.

    Args:
        address: the scheduler, ``tcp://HOST:PORT`` (None: start a LocalCluster here).
        workers: the LocalCluster's worker processes (default: the cores this process may use);
            ignored with an address.
        timeout: how long to wait for the scheduler and the first worker [s].

    Raises:
        CtcError: dask is not installed, the scheduler does not answer, or no worker joins in time.
    """

    def __init__(self, address: str | None = None, workers: int | None = None, timeout: float = 60.0) -> None:
        distributed = _distributed()
        self._cluster = None
        try:
            if address is None:
                from ctc.engines.kernel import usable_cores

                self._cluster = distributed.LocalCluster(
                    n_workers=workers or usable_cores(), threads_per_worker=1, processes=True,
                    dashboard_address=None, silence_logs=logging.ERROR,
                )  # fmt: skip
                self.client = distributed.Client(self._cluster, set_as_default=False, timeout=timeout)
            else:
                self.client = distributed.Client(address, set_as_default=False, timeout=timeout)
            self.client.wait_for_workers(1, timeout=timeout)
        except (OSError, TimeoutError) as err:
            self.close()
            raise CtcError(
                f"dask: cannot reach a scheduler with workers at {address or 'a LocalCluster'}: {err}"
            ) from err
        self.workers = max(1, sum(self.client.nthreads().values()))

    def run(self, fn: ChunkFn, tasks: Iterable[ChunkTask]) -> Iterator[Rows]:
        """``fn(task)`` for every task on the cluster, yielded as each finishes; tasks read as room frees up."""
        distributed = _distributed()
        source = iter(tasks)
        done = distributed.as_completed(loop=self.client.loop)
        in_flight = 0

        def submit() -> bool:
            task = next(source, None)
            if task is None:
                return False
            first = task.cases[0].id if task.cases else "empty"
            done.add(self.client.submit(fn, task, key=f"ctc-sweep-{task.digest}-{first}", pure=False))
            return True

        while in_flight < 2 * self.workers + 1 and submit():
            in_flight += 1
        try:
            for future in done:
                try:
                    rows = future.result()
                except distributed.KilledWorker as err:
                    raise CtcError(f"dask: a chunk killed {err} workers in a row; giving up") from err
                finally:
                    future.release()
                in_flight -= 1
                if submit():
                    in_flight += 1
                yield rows
        finally:
            for future in list(done.futures):
                future.cancel()

    def close(self) -> None:
        """Close the client (and the LocalCluster this executor started)."""
        client = getattr(self, "client", None)
        if client is not None:
            client.close()
        if self._cluster is not None:
            self._cluster.close()
