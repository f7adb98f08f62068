"""Ctrl-C and SIGTERM during a run: a partial record is kept, a folder is never left half-written.

:func:`sigterm_as_ctrl_c` makes SIGTERM (what ``timeout``, ``kill`` and batch schedulers send)
raise :class:`KeyboardInterrupt` like Ctrl-C, so the same code keeps the partial record.
:func:`holding_interrupts` holds both signals while a run folder is written and commits it
before they take effect. Both work in the main thread only (elsewhere they do nothing), since
Python runs signal handlers there.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


@contextlib.contextmanager
def sigterm_as_ctrl_c() -> Iterator[None]:
    """Inside the block SIGTERM raises :class:`KeyboardInterrupt`, as Ctrl-C does; restored after."""
    if not _in_main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def holding_interrupts() -> Iterator[list[int]]:
    """Hold Ctrl-C (SIGINT) inside the block; the yielded list records each signal held.

    SIGTERM is held too where a Python handler is installed for it (:func:`sigterm_as_ctrl_c`);
    with the default handler it still ends the process at once.
    """
    pressed: list[int] = []
    if not _in_main_thread():
        yield pressed
        return

    def hold(signum: int, frame: FrameType | None) -> None:
        pressed.append(signum)

    held = [signal.SIGINT]
    if callable(signal.getsignal(signal.SIGTERM)):
        held.append(signal.SIGTERM)
    previous = {s: signal.signal(s, hold) for s in held}
    try:
        yield pressed
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
