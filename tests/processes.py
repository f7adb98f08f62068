"""Processes in tests: waiting for them to end without polling, and stopping a CLI run at an event it reaches.

A pidfd becomes readable when its process exits (Linux ≥ 5.3): :func:`wait_until_ended`.
:func:`start_paused` runs ``ctc`` in a child that holds still at an event (a step of the run, a
sweep's first part written) and says so: the test signals it there, whatever the machine's load,
instead of racing a run that may end before the signal lands.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time
from collections.abc import Iterable

#: The line a paused child prints on stdout once it holds at its event.
PAUSED = b"paused at the event\n"

# The child patches one method to print PAUSED and block on stdin after the event, then runs the CLI.
# A signal raises in the blocked read (KeyboardInterrupt for SIGINT, and SIGTERM under ctc's handler),
# exactly as it would between two steps; closing stdin instead lets the run go on.
_CHILD = """
import sys
from importlib import import_module

module, cls, method, after = sys.argv[1].rsplit(":", 3)
owner = getattr(import_module(module), cls)
original = getattr(owner, method)
held = []

def paused(self, *args, **kwargs):
    out = original(self, *args, **kwargs)
    if not held and eval(after, {"args": args}):
        held.append(args)
        sys.stdout.buffer.write(PAUSED_LINE)
        sys.stdout.flush()
        sys.stdin.buffer.read()
    return out

setattr(owner, method, paused)
from ctc.cli import main
sys.exit(main(sys.argv[2:]))
""".replace("PAUSED_LINE", repr(PAUSED))

#: Pause a ``ctc simulate`` once its progress bar is called at step >= 10 000.
AT_STEP_10000 = "ctc.cli.common:ProgressBar:__call__:args[0] >= 10_000"
#: Pause a ``ctc sweep`` once it has written its first part.
AFTER_FIRST_PART = "ctc.sweeps.folder:SweepFolder:write_part:True"


def start_paused(event: str, argv: list[str]) -> subprocess.Popen:
    """Start ``ctc ARGV`` in a child that holds at ``event`` (:data:`AT_STEP_10000`...); return once it holds.

    Raises:
        AssertionError: the child ended before reaching the event (its stderr in the message).
    """
    proc = subprocess.Popen(
        [sys.executable, "-c", _CHILD, event, *argv],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if line != PAUSED:
        proc.kill()
        _, err = proc.communicate()
        raise AssertionError(f"ctc {' '.join(argv)} ended before the event: {err.decode()[-3000:]}")
    return proc


def wait_until_ended(pids: Iterable[int], timeout: float) -> list[int]:
    """Block until every process in ``pids`` has exited (the kernel wakes the wait), at most ``timeout`` s in all.

    Returns:
        the pids still running when the time was up (empty when all ended).
    """
    deadline = time.monotonic() + timeout
    alive = []
    for pid in pids:
        try:
            fd = os.pidfd_open(pid)
        except ProcessLookupError:
            continue  # already gone (and reaped)
        try:
            ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        finally:
            os.close(fd)
        if not ready:
            alive.append(pid)
    return alive
