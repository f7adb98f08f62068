"""Numbers as C text: the one rule every constant of an export is written by, and constant matrix products."""

from __future__ import annotations

import math

import numpy as np

from ctc.exceptions import InvalidConfig

__all__ = ["literal", "matvec"]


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


def matvec(out: str, m: np.ndarray, x: str, first: str | None = None) -> list[str]:
    """Lines ``out[i] = (first[i] +) sum_j m[i, j] * x[j]`` over the nonzero m[i, j] (0.0 for an empty row)."""
    lines = []
    for i in range(m.shape[0]):
        terms = [f"{literal(m[i, j])} * {x}[{j}]" for j in range(m.shape[1]) if m[i, j] != 0.0]
        if first is not None:
            terms = [f"{first}[{i}]", f"({' + '.join(terms)})"] if terms else [f"{first}[{i}]"]
        lines.append(f"  {out}[{i}] = {' + '.join(terms) if terms else '0.0'};")
    return lines
