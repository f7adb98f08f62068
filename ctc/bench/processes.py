"""The benchmark's whole-process figures: ``ctc simulate`` as a user runs it, against a plain loop.

Each figure is one fresh child process, timed from start to exit (interpreter start, imports,
simulation, files), with its peak RSS and CPU time from ``wait4``:

- **long run**: ``ctc simulate --duration 300 --control-period 0.001 --no-figures`` against the plain
  reference loop (:func:`ctc.bench.reference.reference_loop`) of the same run keeping its arrays in memory,
  also a whole process;
- **1000-s run**: the peak RSS of ``ctc simulate --duration 1000 --control-period 0.001 --no-figures``;
- **default run**: ``ctc simulate`` (the paper run, figures on).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, NamedTuple

_PLAIN = """
import sys
from ctc.bench.reference import reference_loop
from ctc.robot import load_robot
from ctc.trajectories import paper_trajectory
robot = load_robot("two_link")
reference_loop(robot, paper_trajectory(), float(sys.argv[1]), 1e-3, False, keep=True)
"""


class Child(NamedTuple):
    """A finished child process: wall time from start to exit [s], CPU time [s], peak RSS [MB]."""

    wall_s: float
    cpu_s: float
    rss_mb: float


def run_child(argv: list[str]) -> Child:
    """Run ``argv`` to its end (output discarded); its wall and CPU time and peak RSS.

    Raises:
        subprocess.CalledProcessError: it exited with a non-zero code.
    """
    start = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    if proc.stderr:
        proc.stderr.close()
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, argv, stderr=err)
    return Child(wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024)


def ctc_command() -> list[str]:
    """The ``ctc`` command of this interpreter: its console script beside it, else ``python -m``-like."""
    script = Path(sys.executable).with_name("ctc")
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from ctc.cli import main; sys.exit(main())"]


def _median(runs: list[Child]) -> Child:
    return Child(*(statistics.median(getattr(r, f) for r in runs) for f in Child._fields))


def whole_process(quick: bool, repeats: int = 3) -> dict[str, Any]:
    """The whole-process figures (see the module docstring); ``quick``: 3-s and 20-s runs, once each.

    Returns:
        dict with long_run (ctc and plain: wall_s, cpu_s, rss_mb; ratio = ctc / plain wall), long_run_ratio,
        run_1000s (wall_s, cpu_s, rss_mb) and long_run_1000s_rss_mb, default_run (wall_s, cpu_s, rss_mb) and
        default_simulate_s, the durations and the commands.
    """
    long_s, longest_s = (3.0, 20.0) if quick else (300.0, 1000.0)
    repeats = 1 if quick else repeats
    ctc = ctc_command()
    with tempfile.TemporaryDirectory(prefix="ctc-bench-") as tmp:
        out = str(Path(tmp) / "run")
        long_cmd = ["simulate", "--duration", f"{long_s:g}", "--control-period", "0.001", "--no-figures"]
        ours, plain = [], []
        for _ in range(repeats):  # interleaved: a drift of the machine hits both
            ours.append(run_child([*ctc, *long_cmd, "--out", out, "--quiet", "--force"]))
            plain.append(run_child([sys.executable, "-c", _PLAIN, f"{long_s:g}"]))
        longest_cmd = ["simulate", "--duration", f"{longest_s:g}", "--control-period", "0.001", "--no-figures"]
        longest = run_child([*ctc, *longest_cmd, "--out", out, "--quiet", "--force"])
        default = _median([run_child([*ctc, "simulate", "--out", out, "--quiet", "--force"]) for _ in range(repeats)])
    mine, theirs = _median(ours), _median(plain)
    return {
        "long_run": {
            "command": "ctc " + " ".join(long_cmd),
            "ctc": mine._asdict(),
            "plain": theirs._asdict(),
            "plain_what": "the plain RK4 loop on pin.aba / pin.rnea (ctc.bench.reference), arrays kept in memory",
            "ratio": mine.wall_s / theirs.wall_s,
        },
        "long_run_ratio": mine.wall_s / theirs.wall_s,
        "run_1000s": {"command": "ctc " + " ".join(longest_cmd), **longest._asdict()},
        "long_run_1000s_rss_mb": longest.rss_mb,
        "default_run": {"command": "ctc simulate (the paper run, figures on)", **default._asdict()},
        "default_simulate_s": default.wall_s,
        "repeats": repeats,
        "note": "fresh child processes timed from start to exit (medians); peak RSS and CPU time from wait4",
    }
