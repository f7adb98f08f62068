"""The dask executor on a real cluster (a scheduler and two workers on 127.0.0.1), one worker killed mid-sweep."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("pyarrow")
distributed = pytest.importorskip("distributed")

from ctc.sweeps import sweep  # noqa: E402

BIN = Path(sys.executable).parent
#: 96 cases in the Python loop (about 10 ms each), 32 chunks of 3: a worker dies with chunks to do.
SPEC = {
    "duration": 0.1,
    "engine": "python",
    "sweep": {"controller.kp": [10, 20, 30, 40, 50, 60, 70, 80], "controller.kd": [4.0, 5.0, 6.0, 7.0, 8.0, 9.0,
                                                                                10.0, 11.0, 12.0, 13.0, 14.0, 15.0]},
}  # fmt: skip


def _wait_for_file(path: Path, proc: subprocess.Popen, deadline: float) -> None:
    while not path.exists():
        assert proc.poll() is None, "the dask scheduler ended"
        assert time.monotonic() < deadline, "no scheduler file"
        time.sleep(0.05)


@pytest.mark.slow
def test_a_cluster_losing_a_worker_gives_the_threads_table(tmp_path):
    """A `dask scheduler` and 2 workers; one is SIGKILLed after the first chunk; the table equals the threads one."""
    scheduler_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs: list[subprocess.Popen] = []
    client = None
    try:
        procs.append(subprocess.Popen(
            [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(scheduler_file)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        ))  # fmt: skip
        _wait_for_file(scheduler_file, procs[0], time.monotonic() + 60)
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(BIN / "dask"), "worker", "--scheduler-file", str(scheduler_file), "--nthreads", "1",
                 "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
            ))  # fmt: skip
        client = distributed.Client(scheduler_file=str(scheduler_file), timeout=60)
        client.wait_for_workers(2, timeout=60)
        address = client.scheduler.address
        out = tmp_path / "s"
        outcome: dict = {}

        def run() -> None:
            try:
                outcome["result"] = sweep(SPEC, out=out, executor="dask", scheduler=address, figures=False)
            except BaseException as err:  # handed to the test's thread
                outcome["error"] = err

        worker = threading.Thread(target=run)
        worker.start()
        deadline = time.monotonic() + 120
        while not list((out / "parts").glob("part-*.arrow")) and time.monotonic() < deadline and worker.is_alive():
            time.sleep(0.01)
        procs[1].send_signal(signal.SIGKILL)
        procs[1].wait(timeout=30)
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
