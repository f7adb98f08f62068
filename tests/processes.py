"""Waiting for processes to end without polling: a pidfd becomes readable when its process exits (Linux ≥ 5.3)."""

from __future__ import annotations

import os
import select
import time
from collections.abc import Iterable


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
