"""Numbers as C text: the one rule every constant of an export is written by."""

from __future__ import annotations

import math

from ctc.exceptions import InvalidConfig

__all__ = ["literal"]


def literal(x: float) -> str:
    """A double as C: the shortest text that reads back to the same bits (``repr``), negatives in parentheses.

    Raises:
        InvalidConfig: a number that is not finite (never written as ``inf`` or ``nan``).
    """
    value = float(x)
    if not math.isfinite(value):
        raise InvalidConfig("controller", f"a constant of the law is {value!r}: not written as C")
    text = repr(value)
    return f"({text})" if value < 0 else text
