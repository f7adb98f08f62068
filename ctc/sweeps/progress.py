"""The progress of a sweep on stderr: a bar on a terminal, a line per 10 % elsewhere, nothing when quiet.

On a terminal, a tqdm bar shows the cases done, the rate, the time left and the diverged cases so
far; when stderr is not a terminal (a log file, CI), one line per tenth of the cases
(``ctc sweep: 200/2000 cases (10 %), 143 cases/s, 13 s left, 3 diverged``).
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

__all__ = ["SweepProgress"]


class SweepProgress:
    """Reports the cases done.

    Args:
        total: the sweep's cases.
        done: those finished before this run (a resumed sweep).
        enabled: False for no output at all (``--quiet``).
        stream: where to write (default stderr).
    """

    def __init__(self, total: int, done: int = 0, *, enabled: bool = True, stream: IO[str] | None = None) -> None:
        self.total, self.done, self.diverged = total, done, 0
        self.stream = stream or sys.stderr
        self.enabled = enabled and total > 0
        self._start_done, self._start = done, time.perf_counter()
        self._bar: Any = None
        self._tenth = 10 * done // max(total, 1)
        if self.enabled and self.stream.isatty():
            try:
                from tqdm import tqdm
            except ImportError:
                tqdm = None
            if tqdm is not None:
                self._bar = tqdm(total=total, initial=done, unit="case", file=self.stream, dynamic_ncols=True)
                self._bar.set_postfix(diverged=0)

    def resumed(self, cases: int) -> None:
        """``cases`` more found done by an earlier run (counted as done, not in the rate, no line printed)."""
        self.done += cases
        self._start_done += cases
        self._tenth = 10 * self.done // max(self.total, 1)
        if self.enabled and self._bar is not None:
            self._bar.update(cases)

    def update(self, cases: int, diverged: int) -> None:
        """``cases`` more done, ``diverged`` of them diverged."""
        self.done += cases
        self.diverged += diverged
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix(diverged=self.diverged, refresh=False)
            self._bar.update(cases)
            return
        tenth = 10 * self.done // self.total
        if tenth > self._tenth:
            self._tenth = tenth
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def line(self) -> str:
        """The state as one line: done, share, rate, time left, diverged."""
        elapsed = time.perf_counter() - self._start
        rate = (self.done - self._start_done) / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        return (
            f"ctc sweep: {self.done}/{self.total} cases ({100 * self.done // self.total} %), {rate:.0f} cases/s, "
            f"{left:.0f} s left, {self.diverged} diverged"
        )

    def close(self) -> None:
        """End the bar."""
        if self._bar is not None:
            self._bar.close()
