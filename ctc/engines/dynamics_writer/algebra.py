"""Scalar algebra folded at generation time: what the C writer's expressions are made of.

A :data:`Scalar` is a Python float (a constant of the model, folded: products with 0 vanish, products
with 1 are the other factor, sums and products of constants are computed here) or a C expression (a
variable's name or a parenthesised expression). :class:`Code` assigns each expression it is given to
a new temporary ``const double tN``, one line each, and stops at a bound of lines.

The expressions have one form, which :mod:`ctc.engines.dynamics_writer.operations` counts on: every
binary operation is written ``a + b``, ``a - b``, ``a * b`` or ``a / b`` with one blank either side,
a negative constant ``(-1.5)`` and a negation ``(-t3)`` without one.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ctc.exceptions import KernelUnavailable

__all__ = [
    "Code",
    "Mat",
    "Scalar",
    "TooLong",
    "Vec",
    "add",
    "consts",
    "cross",
    "div",
    "dot",
    "lit",
    "live",
    "matvec",
    "mul",
    "neg",
    "sub",
    "tmatvec",
    "vadd",
]

Scalar = float | str  # a literal constant, or the name of a C variable (or a parenthesised expression)
Vec = list[Scalar]
Mat = list[list[Scalar]]


#: A product ``(c * x)`` of a constant c (``1.5`` or ``(-1.5)``) and a name or parenthesised expression x.
_CONSTANT_TIMES = re.compile(r"\((?:\((-[0-9.e+-]+)\)|([0-9.e+-]+)) \* ([A-Za-z_][A-Za-z_0-9]*(?:\[\d+\])?|\(.*\))\)")


_TEMPORARY = re.compile(r"^\s*const double (t\d+) = ")
_NAME = re.compile(r"\bt\d+\b")


def live(lines: list[str]) -> list[str]:
    """The lines whose value is read: every line that is no temporary, and the temporaries they read, recursively."""
    defined = {m.group(1): k for k, line in enumerate(lines) if (m := _TEMPORARY.match(line))}
    keep = [k for k, line in enumerate(lines) if not _TEMPORARY.match(line)]
    alive = set(keep)
    while keep:
        line = lines[keep.pop()]
        m = _TEMPORARY.match(line)
        for name in _NAME.findall(line[m.end() :] if m else line):
            k = defined.get(name)
            if k is not None and k not in alive:
                alive.add(k)
                keep.append(k)
    return [line for k, line in enumerate(lines) if k in alive]


class TooLong(Exception):
    """The C being written has passed its bound of lines."""


class Code:
    """Straight-line C: scalars fold at generation time, intermediate results go to named temporaries.

    Args:
        max_lines: the most lines this body may have (raises :class:`TooLong` past it).
        prefix: the temporaries' name before their number (``t``: ``t0``, ``t1`` …).
    """

    def __init__(self, max_lines: float = math.inf, prefix: str = "t") -> None:
        self.lines: list[str] = []
        self._count = 0
        self.max_lines = max_lines
        self.prefix = prefix

    def let(self, value: Scalar) -> Scalar:
        """``value`` as a constant or a variable (an expression is assigned to a new temporary)."""
        if isinstance(value, float) or value.isidentifier() or value.replace("[", "").replace("]", "").isidentifier():
            return value
        if len(self.lines) >= self.max_lines:
            raise TooLong
        name = f"{self.prefix}{self._count}"
        self._count += 1
        self.lines.append(f"  const double {name} = {value};")
        return name

    def vec(self, values: Vec) -> Vec:
        """Each of ``values`` as a constant or a variable (:meth:`let`)."""
        return [self.let(x) for x in values]


def lit(x: Scalar) -> str:
    """The C text of a scalar: a constant as Python's shortest round-trip repr (parenthesised when negative).

    Raises:
        KernelUnavailable: a constant that is not finite (a product of the model's numbers overflowed).
    """
    if isinstance(x, float):
        if not math.isfinite(x):  # the model's numbers are finite (checked): a product of them overflowed
            raise KernelUnavailable(
                f"generated dynamics: a constant of the model's C is {x!r} (a product of the model's numbers "
                "overflows): not written as C"
            )
        text = repr(x)
        return f"({text})" if x < 0 else text
    return x


def _one_operand(x: str) -> bool:
    """Whether ``x`` is one name or one parenthesised expression (its first parenthesis closes at its end)."""
    if not x.startswith("("):
        return True
    depth = 0
    for k, ch in enumerate(x):
        depth += {"(": 1, ")": -1}.get(ch, 0)
        if depth == 0:
            return k == len(x) - 1
    return False


def _negated(a: Scalar) -> str | None:
    """The x of ``a`` when it is the negation ``(-x)`` of an expression x, else None."""
    return a[2:-1] if isinstance(a, str) and a.startswith("(-") else None


def mul(a: Scalar, b: Scalar) -> Scalar:
    """The product a b, folded (0 and 1 factors, two constants, a negation into a constant factor: exact in IEEE)."""
    if isinstance(a, float) and isinstance(b, float):
        return a * b
    if (isinstance(a, float) and a == 0.0) or (isinstance(b, float) and b == 0.0):
        return 0.0
    if isinstance(a, float) and a == 1.0:
        return b
    if isinstance(b, float) and b == 1.0:
        return a
    if isinstance(a, float) and (x := _negated(b)) is not None:
        return mul(-a, x)
    if isinstance(b, float) and (x := _negated(a)) is not None:
        return mul(x, -b)
    return f"({lit(a)} * {lit(b)})"


def div(a: Scalar, b: Scalar) -> Scalar:
    """The quotient a / b, folded (a constant 0 numerator or 1 denominator, two constants); ``b`` is no constant 0."""
    if isinstance(a, float) and isinstance(b, float):
        return a / b
    if isinstance(a, float) and a == 0.0:
        return 0.0
    if isinstance(b, float) and b == 1.0:
        return a
    return f"({lit(a)} / {lit(b)})"


def add(*terms: Scalar) -> Scalar:
    """The sum of ``terms``, folded (zeros left out, constants alone summed)."""
    live = [t for t in terms if not (isinstance(t, float) and t == 0.0)]
    if not live:
        return 0.0
    if len(live) == 1:
        return live[0]
    if all(isinstance(t, float) for t in live):
        return float(sum(live))  # type: ignore[arg-type]
    return "(" + " + ".join(lit(t) for t in live) + ")"


def neg(a: Scalar) -> Scalar:
    """−a, folded: −(−x) = x and −(c x) = (−c) x (both exact in IEEE arithmetic)."""
    if isinstance(a, float):
        return -a
    if (x := _negated(a)) is not None:
        return x
    if (m := _CONSTANT_TIMES.fullmatch(a)) is not None and _one_operand(m[3]):
        return mul(-float(m[1] or m[2]), m[3])
    return f"(-{a})"


def sub(a: Scalar, b: Scalar) -> Scalar:
    """The difference a − b, folded."""
    return add(a, neg(b))


def dot(a: Vec, b: Vec) -> Scalar:
    """aᵀ b, folded."""
    return add(*(mul(x, y) for x, y in zip(a, b, strict=True)))


def cross(a: Vec, b: Vec) -> Vec:
    """The cross product a × b, shape (3,), folded."""
    return [
        sub(mul(a[1], b[2]), mul(a[2], b[1])),
        sub(mul(a[2], b[0]), mul(a[0], b[2])),
        sub(mul(a[0], b[1]), mul(a[1], b[0])),
    ]


def matvec(m: Mat, x: Vec) -> Vec:
    """The product m x for a 3×3 ``m``."""
    return [dot(row, x) for row in m]


def tmatvec(m: Mat, x: Vec) -> Vec:
    """mᵀ x for a 3×3 ``m``."""
    return [dot([m[r][c] for r in range(3)], x) for c in range(3)]


def vadd(a: Vec, b: Vec) -> Vec:
    """The sum a + b, entry by entry."""
    return [add(x, y) for x, y in zip(a, b, strict=True)]


def consts(x: np.ndarray) -> Vec:
    """A NumPy vector as constants."""
    return [float(v) for v in x]
