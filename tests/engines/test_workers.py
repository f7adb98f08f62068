"""The kernel's worker threads are reused from run to run (issue 25, item 4: no thread start-up per run)."""

from __future__ import annotations

import os
import threading

import ctc
from ctc.engines import workers

HANG_GUARD_S = 120.0  # far beyond what any job here takes: only a hang reaches it


def _ident_of_job() -> int:
    """Run one job on a worker and wait for it; the ident of the thread that ran it."""
    seen: list[int] = []
    done = threading.Event()
    workers.submit(lambda: seen.append(threading.get_ident()), done)
    assert done.wait(HANG_GUARD_S)
    return seen[0]


def test_a_finished_job_leaves_its_thread_idle_and_the_next_job_runs_on_it():
    first = _ident_of_job()
    assert workers.idle_count() >= 1  # parked before done was set
    assert _ident_of_job() == first
    assert first != threading.get_ident()


def test_two_jobs_at_once_run_on_two_threads():
    release = threading.Event()
    started = [threading.Event(), threading.Event()]
    idents: list[int] = []
    dones = [threading.Event(), threading.Event()]

    def job(i: int) -> None:
        idents.append(threading.get_ident())
        started[i].set()
        release.wait(HANG_GUARD_S)

    workers.submit(lambda: job(0), dones[0])
    assert started[0].wait(HANG_GUARD_S)
    workers.submit(lambda: job(1), dones[1])  # the first is busy: a second thread takes it
    assert started[1].wait(HANG_GUARD_S)
    release.set()
    assert all(d.wait(HANG_GUARD_S) for d in dones)
    assert len(set(idents)) == 2


def test_a_job_that_raises_still_sets_done_and_the_pool_keeps_working(monkeypatch):
    reported: list[type[BaseException]] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: reported.append(args.exc_type))
    done = threading.Event()

    def boom() -> None:
        raise RuntimeError("a broken job")

    workers.submit(boom, done)
    assert done.wait(HANG_GUARD_S)
    assert _ident_of_job() != threading.get_ident()  # a thread runs the next job (never a parked, dead one)


def test_a_forked_child_starts_with_no_idle_thread_and_can_run_jobs():
    _ident_of_job()
    assert workers.idle_count() >= 1
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: its parent's parked threads do not exist here
        ok = workers.idle_count() == 0
        try:
            _ident_of_job()
        except BaseException:
            ok = False
        os.write(write, b"1" if ok else b"0")
        os._exit(0)
    os.close(write)
    answer = os.read(read, 1)
    os.close(read)
    os.waitpid(pid, 0)
    assert answer == b"1"


def test_runs_in_a_row_on_the_kernel_run_on_one_thread(monkeypatch):
    from ctc.engines import kernel

    robot = ctc.load_robot("two_link")
    ctc.simulate(robot, duration=0.05, engine="kernel")  # a thread parked by an earlier run
    threads: list[int] = []
    run_cases = kernel.run_cases

    def recording(*args, **kwargs):
        threads.append(threading.get_native_id())  # the system's thread id: a new thread gets a new one
        return run_cases(*args, **kwargs)

    monkeypatch.setattr(kernel, "run_cases", recording)
    for _ in range(5):
        assert ctc.simulate(robot, duration=0.05, engine="kernel").status == "completed"
    assert len(threads) == 5
    assert len(set(threads)) == 1
    assert threads[0] != threading.get_native_id()  # not the caller's: Ctrl-C and progress stay there
