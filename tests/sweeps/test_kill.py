"""A sweep killed with SIGKILL mid-way resumes with the same command and ends with an uninterrupted sweep's table."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest
from processes import AFTER_FIRST_PART, start_paused

pq = pytest.importorskip("pyarrow.parquet")

from ctc.sweeps import sweep  # noqa: E402

#: 360 cases in the Python loop (about 10 ms each, a part a second): long enough to be killed between parts.
SPEC = """\
duration = 0.1
engine = "python"
[sweep]
"controller.kp" = [10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 110, 120, 130, 140, 150, 160, 170, 180]
"controller.kd" = [4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0, 18.0, 19.0, 20.0,
                   21.0, 22.0, 23.0]
"""


@pytest.mark.slow
def test_a_sweep_killed_by_sigkill_resumes_to_the_uninterrupted_table(tmp_path):
    """A `kill -9` after the first part: the rerun skips its cases; results.parquet equals a sweep never killed."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "ctc.cli", "sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet",
           "--no-figures"]  # fmt: skip
    proc = start_paused(AFTER_FIRST_PART, cmd[3:])  # holds after its first part until killed, however loaded
    try:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    finished = {p.name for p in (out / "parts").glob("part-*.arrow")}
    assert finished and not (out / "results.parquet").exists()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert finished <= {p.name for p in (out / "parts").glob("part-*.arrow")}
    resumed = pq.read_table(out / "results.parquet").drop_columns(["wall_time_s"])
    never_killed = sweep(spec, workers=2).table.drop_columns(["wall_time_s"])
    assert resumed.equals(never_killed)
