"""Chunks on a ``dask.distributed`` cluster: an embedded ``LocalCluster``, or one the user started.

Without an address, a :class:`distributed.LocalCluster` of ``workers`` single-threaded worker
processes runs on this machine. With ``tcp://HOST:PORT``, the chunks go to an existing cluster::

    dask scheduler --port 8786                       # on one machine
    dask worker tcp://HOST:8786 --nthreads 1         # on each worker machine (ctc installed there)
    ctc sweep spec.toml --out DIR --executor dask --scheduler tcp://HOST:8786

**A scheduler is trusted with pickles**: dask sends the chunk function and its tasks pickled, and ctc
unpickles the rows that come back, so the scheduler and its workers can run any code as the user
running ctc (and read what is sent). Give only a cluster you (and the network between) trust: TLS
(``tls://``) with dask's security settings where the network is shared.

Before the client connects, the address is checked by its form
(:func:`~ctc.sweeps.executors.address.check_address`) and the scheduler is asked who it is, the whole
exchange bounded by :data:`CONNECT_TIMEOUT` (a server that is not dask's — an HTTP server on that
port — never answers as one: refused in time); the client is closed on any error.

Each chunk is one task (one kernel batch on a worker, :func:`ctc.sweeps.chunk.run_chunk`); its
inputs are plain data, so a worker needs only ctc installed (URDF paths must exist there: the spec's
base holds absolute paths). At most ``2 threads + 1`` chunks are in flight, so memory stays bounded
on both sides. A worker lost mid-chunk (killed, crashed, its machine gone) loses nothing: the
scheduler runs its chunks again on the others; a chunk that kills three workers in a row
(``distributed.scheduler.allowed-failures``) is reported as an error.
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import Iterable, Iterator
from typing import Any

from ctc.exceptions import CtcError
from ctc.sweeps.chunk import ChunkTask
from ctc.sweeps.executors.address import check_address
from ctc.sweeps.executors.base import ChunkFn, Rows

__all__ = ["CONNECT_TIMEOUT", "DaskExecutor", "probe_scheduler"]

#: The longest wait for a scheduler to answer who it is [s] (connecting and its reply, together).
CONNECT_TIMEOUT = 10.0


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise CtcError("the dask executor needs dask.distributed: pip install 'ctc[sweep]'") from None
    return distributed


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Ask the server at ``address`` who it is, within ``timeout`` s in all; return if it is a dask scheduler.

    Raises:
        CtcError: no answer in time (nothing listening, a server of another protocol), or not a scheduler.
    """
    from distributed.comm import connect
    from distributed.security import Security

    secure = Security().get_connection_args("client")  # dask's TLS settings, as a Client reads them

    async def identity() -> Any:
        comm = await connect(address, timeout=timeout, **secure)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    outcome: list[Any] = []

    def ask() -> None:  # an event loop of its own, in its own thread (the caller's may be running: a notebook)
        try:
            outcome.append(asyncio.run(asyncio.wait_for(identity(), timeout)))
        except BaseException as err:  # handed to the caller's thread
            outcome.append(err)

    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)  # its retries would print their own lines
    try:
        thread = threading.Thread(target=ask, name="ctc-dask-probe", daemon=True)
        thread.start()
        thread.join(timeout + 5.0)  # wait_for ends it at timeout; the slack covers a loaded machine
    finally:
        quiet.setLevel(level)
    answer = outcome[0] if outcome else TimeoutError()
    if isinstance(answer, TimeoutError):
        raise CtcError(f"dask: no scheduler answered at {address} within {timeout:g} s")
    if isinstance(answer, BaseException):  # refused, unreachable, a reply that is not dask's
        raise CtcError(f"dask: cannot reach a scheduler at {address}: {type(answer).__name__}: {answer}")
    if not isinstance(answer, dict) or answer.get("type") != "Scheduler":
        raise CtcError(f"dask: the server at {address} is not a dask scheduler (it answered {str(answer)[:80]!r})")


class DaskExecutor:
    """Chunks as tasks of a dask cluster.

    Args:
        address: the scheduler, ``tcp://HOST:PORT`` (None: start a LocalCluster here).
        workers: the LocalCluster's worker processes (default: the cores this process may use);
            ignored with an address.
        timeout: how long to wait for the LocalCluster and the first worker [s].
        connect_timeout: how long to wait for a scheduler at ``address`` to answer [s].

    Raises:
        InvalidConfig: an address that is not of the form ``tcp://HOST:PORT``.
        CtcError: dask is not installed, the scheduler does not answer (as one) in time, or no worker
            joins in time; the client is closed.
    """

    def __init__(
        self,
        address: str | None = None,
        workers: int | None = None,
        timeout: float = 60.0,
        connect_timeout: float = CONNECT_TIMEOUT,
    ) -> None:
        if address is not None:
            check_address(address)
        distributed = _distributed()
        self._cluster: Any = None
        self.client: Any = None
        if address is not None:
            probe_scheduler(address, connect_timeout)
        try:
            if address is None:
                from ctc.engines.kernel import usable_cores

                self._cluster = distributed.LocalCluster(
                    n_workers=workers or usable_cores(), threads_per_worker=1, processes=True,
                    dashboard_address=None, silence_logs=logging.ERROR,
                )  # fmt: skip
                self.client = distributed.Client(self._cluster, set_as_default=False, timeout=timeout)
            else:
                self.client = distributed.Client(address, set_as_default=False, timeout=connect_timeout)
            self.client.wait_for_workers(1, timeout=timeout)
            self.workers = max(1, sum(self.client.nthreads().values()))
        except Exception as err:  # whatever dask raises: the client's threads must not outlive it
            self.close()
            raise CtcError(
                f"dask: cannot reach a scheduler with workers at {address or 'a LocalCluster'}: "
                f"{type(err).__name__}: {err}"
            ) from None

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
        """Close the client (and the LocalCluster this executor started); safe again, or after a failed start."""
        client, self.client = getattr(self, "client", None), None
        cluster, self._cluster = getattr(self, "_cluster", None), None
        try:
            if client is not None:
                client.close()
        finally:
            if cluster is not None:
                cluster.close()
