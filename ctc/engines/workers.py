"""Reusable worker threads for the compiled loop: a run does not pay a thread's start-up (issue 25, item 4).

:func:`ctc.engines.kernel.run_loop` runs the kernel on a thread other than the caller's, so that the
caller's thread stays free to report progress and to catch Ctrl-C. Starting a thread for every run
costs a few tens of microseconds idle and, measured under load (two busy loops on two cores), up to
33 ms: the new thread waits for a time slice before the run can begin. :func:`submit` hands the work
to an idle daemon thread started by an earlier run instead, and starts one only when none is idle
(two runs from two threads at once each get their own). Threads are never stopped (a parked thread
costs nothing but its stack); after ``os.fork`` the child starts with no idle threads, as its parent's
do not exist in it.
"""

from __future__ import annotations

import os
import queue
import threading
from collections.abc import Callable

__all__ = ["idle_count", "submit"]

Job = Callable[[], None]
Inbox = queue.SimpleQueue[tuple[Job, threading.Event]]

_lock = threading.Lock()
_idle: list[Inbox] = []  # the inboxes of the threads waiting for work


def _serve(inbox: Inbox) -> None:
    """Run the jobs put in ``inbox`` one after the other; park the thread as idle, then say the job is done."""
    while True:
        job, done = inbox.get()
        try:
            job()
        except BaseException:
            done.set()
            raise  # the thread ends (threading.excepthook reports it), never parked with a broken job
        with _lock:
            _idle.append(inbox)  # before ``done``: the caller's next run finds this thread idle
        done.set()


def submit(job: Job, done: threading.Event) -> None:
    """Run ``job()`` on a worker thread (an idle one, else a new daemon thread); ``done`` is set after it.

    Returns at once. ``job`` should not raise (hand its outcome or exception back through a list, say);
    if it does, ``done`` is still set, the exception goes to ``threading.excepthook`` and that thread ends.
    """
    with _lock:
        inbox = _idle.pop() if _idle else None
    if inbox is None:
        inbox = queue.SimpleQueue()
        threading.Thread(target=_serve, args=(inbox,), name="ctc-kernel", daemon=True).start()
    inbox.put((job, done))


def idle_count() -> int:
    """The worker threads waiting for work (for tests and diagnostics)."""
    with _lock:
        return len(_idle)


def _forget_after_fork() -> None:
    global _lock
    _lock = threading.Lock()  # the parent's lock may have been held by one of its threads at the fork
    _idle.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_after_fork)
