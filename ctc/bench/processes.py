"""The benchmark's whole-process figures: ``ctc simulate`` as a user runs it, against a plain loop.

Each figure is one fresh child process, timed from start to exit (interpreter start, imports,
simulation, files), with its peak RSS and CPU time from ``wait4``, started by a small launcher
process rather than by the benchmark's own (a forked child's peak RSS includes its parent's, see
:data:`_LAUNCHER`):

- **long run**: ``ctc simulate --duration 300 --control-period 0.001 --no-figures`` against the plain
  reference loop (:func:`ctc.bench.reference.reference_loop`) of the same run keeping its arrays in memory,
  also a whole process;
- **1000-s run**: the peak RSS of ``ctc simulate --duration 1000 --control-period 0.001 --no-figures``;
- **default run**: ``ctc simulate`` (the paper run, figures on), against the import floor of any such
  command, ``python -c "import numpy, pinocchio"``;
- **version**: ``ctc --version`` against ``python -c "import numpy"``.

The start-up figures (the last two) run in alternating rounds, the four commands one after another in
each round (:data:`STARTUP_ROUNDS`; medians of the wall time from start to exit: what a user waits).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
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


#: Rounds of the start-up commands (full size; quick: 1).
STARTUP_ROUNDS = 5


class Child(NamedTuple):
    """A finished child process: wall time from start to exit [s], CPU time [s], peak RSS [MB]."""

    wall_s: float
    cpu_s: float
    rss_mb: float


#: The launcher: a small Python process that starts the command, waits for it and prints its figures. Linux
#: keeps a forked child's pre-exec high-water mark in its peak RSS (``ru_maxrss``): forked from the benchmark's
#: own large process, every command would "peak" at the benchmark's size; forked from this one, at ~10 MB.
_LAUNCHER = """
import json, os, subprocess, sys, tempfile, time
with tempfile.TemporaryFile() as err:
    start = time.perf_counter()
    proc = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=err)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    err.seek(0)
    text = err.read().decode(errors="replace")[-4000:]
print(json.dumps({"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "rss_mb": usage.ru_maxrss / 1024,
                  "code": os.waitstatus_to_exitcode(status), "stderr": text}))
"""


def run_child(argv: list[str]) -> Child:
    """Run ``argv`` to its end (output discarded), started by a small launcher; its wall and CPU time, peak RSS.

    The wall time runs from the launcher's start of the command to its exit (the launcher's own start is
    not in it); CPU time and peak RSS come from ``wait4`` in the launcher (see :data:`_LAUNCHER`).

    Raises:
        subprocess.CalledProcessError: it exited with a non-zero code (its stderr's end attached).
    """
    done = subprocess.run([sys.executable, "-c", _LAUNCHER, *argv], capture_output=True, text=True, check=True)
    facts = json.loads(done.stdout.splitlines()[-1])
    if facts["code"]:
        raise subprocess.CalledProcessError(facts["code"], argv, stderr=facts["stderr"])
    return Child(facts["wall_s"], facts["cpu_s"], facts["rss_mb"])


def ctc_command() -> list[str]:
    """The ``ctc`` command of this interpreter: its console script beside it, else ``python -m``-like."""
    script = Path(sys.executable).with_name("ctc")
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from ctc.cli import main; sys.exit(main())"]


def _median(runs: list[Child]) -> Child:
    return Child(*(statistics.median(getattr(r, f) for r in runs) for f in Child._fields))


#: The import floors, as ``python -c`` programs.
_FLOORS = {"import_numpy_pinocchio": 'python -c "import numpy, pinocchio"', "import_numpy": 'python -c "import numpy"'}


def _startup(default: list[str], version: list[str], rounds: int) -> dict[str, Child]:
    """The default run, ``ctc --version`` and the two import floors, one of each per round; medians by name."""
    commands = {
        "default_run": default,
        "import_numpy_pinocchio": [sys.executable, "-c", "import numpy, pinocchio"],
        "version": version,
        "import_numpy": [sys.executable, "-c", "import numpy"],
    }
    runs: dict[str, list[Child]] = {key: [] for key in commands}
    for _ in range(rounds):  # alternating: a drift of the machine hits all four
        for key, argv in commands.items():
            runs[key].append(run_child(argv))
    return {key: _median(r) for key, r in runs.items()}


def whole_process(quick: bool, repeats: int = 3) -> dict[str, Any]:
    """The whole-process figures (see the module docstring); ``quick``: 3-s and 20-s runs, once each.

    Returns:
        dict with long_run (ctc and plain: wall_s, cpu_s, rss_mb; ratio = ctc / plain wall), long_run_ratio,
        run_1000s (wall_s, cpu_s, rss_mb) and long_run_1000s_rss_mb, default_run (wall_s, cpu_s, rss_mb) and
        default_simulate_s, import_numpy_pinocchio and default_simulate_vs_import_floor (default run ÷ that
        floor), version and import_numpy and version_vs_import_numpy (``ctc --version`` ÷ ``import numpy``), the
        durations and the commands.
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
        startup = _startup([*ctc, "simulate", "--out", out, "--quiet", "--force"], [*ctc, "--version"],
                           1 if quick else STARTUP_ROUNDS)  # fmt: skip
    mine, theirs = _median(ours), _median(plain)
    default = startup["default_run"]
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
        "import_numpy_pinocchio": {
            "command": _FLOORS["import_numpy_pinocchio"],
            **startup["import_numpy_pinocchio"]._asdict(),
        },
        "default_simulate_vs_import_floor": default.wall_s / startup["import_numpy_pinocchio"].wall_s,
        "version": {"command": "ctc --version", **startup["version"]._asdict()},
        "import_numpy": {"command": _FLOORS["import_numpy"], **startup["import_numpy"]._asdict()},
        "version_vs_import_numpy": startup["version"].wall_s / startup["import_numpy"].wall_s,
        "startup_rounds": 1 if quick else STARTUP_ROUNDS,
        "repeats": repeats,
        "note": "fresh child processes timed from start to exit (medians); peak RSS and CPU time from wait4",
    }
