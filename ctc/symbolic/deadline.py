"""A deadline for a derivation that swells: checked inside the arithmetic, so it stops one that runs away.

A symbolic derivation grows with the number of joints roughly like 5ⁿ (the Fourier modes of a
chain with generic axes), so a chain one joint longer than the last one that took seconds may
take minutes. :func:`deadline` sets a time limit for the code it wraps (a context variable:
scoped, and per thread); :func:`check` raises :class:`~ctc.exceptions.DerivationTimeout` once
it has passed. :class:`~ctc.symbolic.trigpoly.TrigPoly` products and the conversion of each
entry to sympy call :func:`check`, so the derivation stops within about one product.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

from ctc.exceptions import DerivationTimeout


@dataclass(frozen=True)
class Deadline:
    """A time limit.

    Attributes:
        end: ``time.monotonic()`` at which it passes [s].
        seconds: the limit as given [s].
        dof: degrees of freedom of what is being derived (for the message).
    """

    end: float
    seconds: float
    dof: int


_current: ContextVar[Deadline | None] = ContextVar("ctc_symbolic_deadline", default=None)
_stage: ContextVar[str] = ContextVar("ctc_symbolic_stage", default="")


@contextmanager
def deadline(seconds: float | None, dof: int, limit: float | None = None) -> Iterator[None]:
    """Run the block with a time limit of ``seconds`` (None: no limit).

    ``limit`` is the limit the message names when the block has what is left of a larger one (default ``seconds``).

    Raises:
        DerivationTimeout: from inside the block, at the first :func:`check` after the limit.
    """
    said = seconds if limit is None else limit
    token = _current.set(None if seconds is None else Deadline(time.monotonic() + seconds, said or seconds, dof))
    try:
        yield
    finally:
        _current.reset(token)


@contextmanager
def stage(name: str) -> Iterator[None]:
    """Name what the block computes ("C from the Christoffel symbols"), for the timeout message."""
    token = _stage.set(name)
    try:
        yield
    finally:
        _stage.reset(token)


def check() -> None:
    """Raise :class:`~ctc.exceptions.DerivationTimeout` if the current deadline has passed."""
    limit = _current.get()
    if limit is not None and time.monotonic() > limit.end:
        raise DerivationTimeout(dof=limit.dof, timeout=limit.seconds, stage=_stage.get())
