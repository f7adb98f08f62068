"""A sweep killed with SIGKILL mid-way resumes with the same command and ends with an uninterrupted sweep's table."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

pq = pytest.importorskip("pyarrow.parquet")

from ctc.sweep import sweep  # noqa: E402

#: 120 cases in the Python loop (about 10 ms each): long enough to be killed between chunks.
SPEC = """\
duration = 0.1
engine = "python"
[sweep]
"controller.kp" = [10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 110, 120]
"controller.kd" = [4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0]
"""


@pytest.mark.slow
def test_a_sweep_killed_by_sigkill_resumes_to_the_uninterrupted_table(tmp_path):
    """A `kill -9` after two chunks: the rerun skips them, and results.parquet equals a sweep never killed."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "ctc.cli", "sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet",
           "--no-figures"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while len(list((out / "parts").glob("part-*.parquet"))) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else "ended early"
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    finished = {p.name for p in (out / "parts").glob("part-*.parquet")}
    assert 2 <= len(finished) < 30 and not (out / "results.parquet").exists()  # 30 chunks of 4 cases in all
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert finished <= {p.name for p in (out / "parts").glob("part-*.parquet")}
    resumed = pq.read_table(out / "results.parquet").drop_columns(["wall_time_s"])
    never_killed = sweep(spec, workers=2).table.drop_columns(["wall_time_s"])
    assert resumed.equals(never_killed)
