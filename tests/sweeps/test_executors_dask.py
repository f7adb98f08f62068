"""The dask executor on a real cluster (a scheduler and two workers on 127.0.0.1), one worker killed mid-sweep."""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytest.importorskip("pyarrow")
distributed = pytest.importorskip("distributed")

from ctc.sweeps import sweep  # noqa: E402
from ctc.sweeps.folder import SweepFolder  # noqa: E402

BIN = Path(sys.executable).parent
#: 96 cases in the Python loop (about 10 ms each), 32 chunks of 3: a worker dies with chunks to do.
SPEC = {
    "duration": 0.1,
    "engine": "python",
    "sweep": {"controller.kp": [10, 20, 30, 40, 50, 60, 70, 80], "controller.kd": [4.0, 5.0, 6.0, 7.0, 8.0, 9.0,
                                                                                10.0, 11.0, 12.0, 13.0, 14.0, 15.0]},
}  # fmt: skip


def _scheduler_address(proc: subprocess.Popen, timeout: float) -> str:
    """The address a `dask scheduler` logs ("Scheduler at: tcp://..."), read as it comes; its later lines drained."""
    lines: queue.Queue[str] = queue.Queue()

    def read() -> None:
        assert proc.stderr is not None
        for raw in proc.stderr:
            lines.put(raw.decode(errors="replace"))
        lines.put("")  # ended

    threading.Thread(target=read, daemon=True).start()
    while True:
        line = lines.get(timeout=timeout)
        assert line, "the dask scheduler ended before logging its address"
        if "Scheduler at:" in line:
            return line.split("Scheduler at:", 1)[1].strip()


@pytest.mark.slow
def test_a_cluster_losing_a_worker_gives_the_threads_table(tmp_path, monkeypatch):
    """A `dask scheduler` and 2 workers; one is SIGKILLed after the first chunk; the table equals the threads one."""
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs: list[subprocess.Popen] = []
    client = None
    try:
        procs.append(subprocess.Popen(
            [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
        ))  # fmt: skip
        address = _scheduler_address(procs[0], timeout=120)
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(BIN / "dask"), "worker", address, "--nthreads", "1",
                 "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
            ))  # fmt: skip
        client = distributed.Client(address, timeout=120)
        client.wait_for_workers(2, timeout=120)
        out = tmp_path / "s"
        outcome: dict = {}
        first_part, go_on = threading.Event(), threading.Event()
        write_part = SweepFolder.write_part

        def write_then_hold(folder: SweepFolder, table):  # the sweep holds after its first part until the kill
            path = write_part(folder, table)
            if not first_part.is_set():
                first_part.set()
                go_on.wait(timeout=300)
            return path

        monkeypatch.setattr(SweepFolder, "write_part", write_then_hold)

        def run() -> None:
            try:
                outcome["result"] = sweep(SPEC, out=out, executor="dask", scheduler=address, figures=False)
            except BaseException as err:  # handed to the test's thread
                outcome["error"] = err

        worker = threading.Thread(target=run)
        worker.start()
        assert first_part.wait(timeout=300), outcome.get("error", "no part written")
        procs[1].send_signal(signal.SIGKILL)
        procs[1].wait(timeout=120)
        go_on.set()
        worker.join(timeout=300)
        assert "error" not in outcome, outcome.get("error")
        result = outcome["result"]
        assert result.summary["cases_run"] == 96 and result.summary["counts"]["completed"] == 96
        threads = sweep(SPEC, workers=2)
        assert result.table.drop_columns(["wall_time_s"]).equals(threads.table.drop_columns(["wall_time_s"]))
    finally:
        if client is not None:
            client.close()
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
