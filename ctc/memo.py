"""A memo of what many runs share: built once per key, kept for the runs that ask again.

One run needs none: :func:`ctc.runs.run.build_run` and :func:`ctc.assembly.assemble` make everything
afresh when no memo is given. A sweep passes one :class:`Memo` for all its cases, so the robot is loaded
once, cases that differ only in gains share one plant model and one controller model (and run in one
kernel batch), and a desired grid is sampled once per motion. Every value is a pure function of its
key, so a case's input — and its record — is the same whichever cases it was built with.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

__all__ = ["CACHE_SIZE", "Memo", "canonical_json", "remember"]

T = TypeVar("T")
#: Entries kept per kind (grids and terms of cases that differ in every value come and go).
CACHE_SIZE = 256


class Memo:
    """Values by kind and key, least recently used first out; one lock, so threads may build at once.

    A key may hold ``id(obj)`` of an object another entry made: the entry keeps the objects it was given
    in ``keep`` alive, so no other object can take their ids while it lives.
    """

    def __init__(self, size: int = CACHE_SIZE) -> None:
        self._lock = threading.RLock()
        self._size = size
        self._entries: dict[str, OrderedDict[Hashable, tuple[Any, Any]]] = {}

    def get(self, kind: str, key: Hashable, make: Callable[[], T], keep: tuple[Any, ...] = ()) -> T:
        """The value of ``key`` among the ``kind`` entries, made (under the lock) on a miss."""
        with self._lock:
            entries = self._entries.setdefault(kind, OrderedDict())
            if key in entries:
                entries.move_to_end(key)
                return entries[key][1]
            value = make()
            entries[key] = (keep, value)
            if len(entries) > self._size:
                entries.popitem(last=False)
            return value

    def peek(self, kind: str, key: Hashable) -> Any:
        """The value of ``key`` if it is there, else None (nothing is made)."""
        with self._lock:
            entries: dict[Hashable, Any] = self._entries.get(kind, {})
            entry = entries.get(key)
            return None if entry is None else entry[1]


def remember(memo: Memo | None, kind: str, key: Callable[[], Hashable], make: Callable[[], T], keep: tuple = ()) -> T:
    """``make()`` without a memo; else the memo's value of ``key()`` (the key is only computed with a memo)."""
    if memo is None:
        return make()
    return memo.get(kind, key(), make, keep)


def canonical_json(value: Any) -> str:
    """JSON with sorted keys and no blanks (floats as their shortest round-trip text): a key of plain data."""
    import json

    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)
