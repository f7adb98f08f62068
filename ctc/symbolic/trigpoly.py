r"""Trigonometric polynomials in the joint angles: the canonical form the derivation computes in.

Every kinematic and dynamic quantity of a rigid-body chain is a finite sum

.. math::

    f(q) = \sum_{k} \big( a_k \cos(k \cdot q) + b_k \sin(k \cdot q) \big),
    \qquad k \in \mathbb{Z}^n,

whose coefficients :math:`a_k, b_k` are polynomials in everything else: the dynamic
parameters, the symbolic lengths, gravity, prismatic joint positions, the joint velocities
and accelerations. :class:`TrigPoly` stores it as ``{(k, is_sine): coefficient}`` with
coefficients in one sympy polynomial ring (``sympy.polys.rings``, exact rational
arithmetic). Products use the product-to-sum identities, e.g.
:math:`\cos a \cos b = \tfrac12[\cos(a - b) + \cos(a + b)]`, so the representation is
canonical: the Fourier modes are linearly independent functions, hence a quantity is
identically zero exactly when every coefficient is, and
:math:`\cos^2 q + \sin^2 q` is 1 by construction. No ``simplify`` is ever needed, and the
result keeps the shape of hand-derived models: sums of sines and cosines of the joint
angles and their sums.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Any, TypeAlias

import sympy as sp
from sympy.polys.rings import PolyElement, PolyRing

from ctc.symbolic import deadline

#: A Fourier mode: integer frequencies over the joints and whether it is a sine.
Mode = tuple[tuple[int, ...], bool]
#: What a :class:`TrigPoly` multiplies with besides another one: a ring element or a number.
Scalar: TypeAlias = "PolyElement | int"


def _normal(k: tuple[int, ...], sine: bool) -> tuple[tuple[int, ...], int]:
    """Mode with the first non-zero frequency positive, and the sign that takes: cos is even, sin odd."""
    for kj in k:
        if kj:
            if kj > 0:
                return k, 1
            return tuple(-x for x in k), -1 if sine else 1
    return k, 0 if sine else 1  # sin(0) = 0


class TrigPoly:
    """A trigonometric polynomial in n angles with coefficients in a polynomial ring.

    Attributes:
        ring: the coefficient ring (``sympy.polys.rings.PolyRing``).
        n: number of angles (joints; a prismatic joint's frequency is always 0).
        terms: ``{(k, is_sine): coefficient}``, no zero coefficient, k normalised
            (first non-zero entry positive).
    """

    __slots__ = ("n", "ring", "terms")

    def __init__(self, ring: PolyRing, n: int, terms: dict[Mode, PolyElement] | None = None) -> None:
        self.ring = ring
        self.n = n
        self.terms: dict[Mode, PolyElement] = terms if terms is not None else {}

    # ------------------------------------------------------------ construction

    @classmethod
    def constant(cls, ring: PolyRing, n: int, c: Scalar) -> TrigPoly:
        """The constant ``c`` (a ring element or a number)."""
        value = ring(c)
        return cls(ring, n, {((0,) * n, False): value} if value else {})

    @classmethod
    def cos(cls, ring: PolyRing, n: int, j: int) -> TrigPoly:
        """The trigonometric polynomial cos q_j."""
        return cls(ring, n, {(_unit(n, j), False): ring.one})

    @classmethod
    def sin(cls, ring: PolyRing, n: int, j: int) -> TrigPoly:
        """The trigonometric polynomial sin q_j."""
        return cls(ring, n, {(_unit(n, j), True): ring.one})

    def zero(self) -> TrigPoly:
        """The zero of the same ring and number of angles."""
        return TrigPoly(self.ring, self.n)

    # ------------------------------------------------------------ arithmetic

    def _add(self, other: TrigPoly | Scalar, sign: int) -> TrigPoly:
        other = other if isinstance(other, TrigPoly) else TrigPoly.constant(self.ring, self.n, other)
        terms = dict(self.terms)
        for mode, c in other.terms.items():
            total = terms.get(mode, self.ring.zero) + (c if sign > 0 else -c)
            if total:
                terms[mode] = total
            else:
                terms.pop(mode, None)
        return TrigPoly(self.ring, self.n, terms)

    def __add__(self, other: TrigPoly | Scalar) -> TrigPoly:
        return self._add(other, 1)

    __radd__ = __add__

    def __sub__(self, other: TrigPoly | Scalar) -> TrigPoly:
        return self._add(other, -1)

    def __rsub__(self, other: Scalar) -> TrigPoly:
        return (-self)._add(other, 1)

    def __neg__(self) -> TrigPoly:
        return TrigPoly(self.ring, self.n, {m: -c for m, c in self.terms.items()})

    def __mul__(self, other: TrigPoly | Scalar) -> TrigPoly:
        if not isinstance(other, TrigPoly):
            factor = self.ring(other)
            if not factor:
                return self.zero()
            return TrigPoly(self.ring, self.n, {m: p for m, c in self.terms.items() if (p := c * factor)})
        acc: dict[Mode, PolyElement] = {}
        half = self.ring.domain(1, 2)
        for (k1, s1), c1 in self.terms.items():
            deadline.check()
            for (k2, s2), c2 in other.terms.items():
                products = list(_product(k1, s1, k2, s2))
                c = c1 * c2
                if products[0][2]:
                    c = c * half
                for mode, sign, _ in products:
                    _accumulate(acc, mode, c if sign > 0 else -c)
        return TrigPoly(self.ring, self.n, {m: c for m, c in acc.items() if c})

    __rmul__ = __mul__

    # ------------------------------------------------------------ calculus and maps

    def diff_angle(self, j: int) -> TrigPoly:
        r"""∂/∂q_j of the angle dependence.

        :math:`\partial_j \cos(k q) = -k_j \sin(k q)`, :math:`\partial_j \sin(k q) = k_j \cos(k q)`.
        """
        terms: dict[Mode, PolyElement] = {}
        for (k, sine), c in self.terms.items():
            if k[j]:
                terms[(k, not sine)] = c * (k[j] if sine else -k[j])
        return TrigPoly(self.ring, self.n, terms)

    def diff(self, i: int) -> TrigPoly:
        """∂/∂x_i of the coefficients, x_i the ring's generator number i (a parameter, a velocity, a position)."""
        return self.map(lambda c: diff_generator(c, i))

    def split_linear(self, indices: Sequence[int]) -> dict[int, TrigPoly]:
        """The coefficient of each generator x_i, i in ``indices``, of a quantity linear in them.

        Equal to ``{i: self.diff(i)}`` when no term has degree 2 or more in those generators,
        in one pass over the terms.
        """
        wanted = set(indices)
        parts: dict[int, dict[Mode, dict[tuple[int, ...], Any]]] = {i: {} for i in indices}
        for mode, c in self.terms.items():
            deadline.check()
            for monom, coeff in c.items():
                for i in wanted.intersection(j for j, e in enumerate(monom) if e):
                    if monom[i] != 1:
                        raise ValueError(f"not linear in generator {self.ring.symbols[i]}: exponent {monom[i]}")
                    reduced = (*monom[:i], 0, *monom[i + 1 :])
                    parts[i].setdefault(mode, {})[reduced] = coeff
        return {
            i: TrigPoly(self.ring, self.n, {m: self.ring.from_dict(d) for m, d in modes.items()})
            for i, modes in parts.items()
        }

    def map(self, f: Any) -> TrigPoly:
        """The same modes with coefficients ``f(c)`` (zero results dropped); ``f`` maps into ``self.ring``."""
        deadline.check()
        return TrigPoly(self.ring, self.n, {m: p for m, c in self.terms.items() if (p := f(c))})

    def __bool__(self) -> bool:
        return bool(self.terms)

    def __iter__(self) -> Iterator[tuple[Mode, PolyElement]]:
        return iter(self.terms.items())

    def __len__(self) -> int:
        return len(self.terms)

    def __repr__(self) -> str:
        return f"TrigPoly({len(self.terms)} modes)"


def trig(mode: Mode, angles: Sequence[sp.Symbol]) -> sp.Expr:
    """cos(k · q) or sin(k · q) of a mode, in ``angles`` (1 for the constant mode)."""
    k, sine = mode
    arg = sp.Add(*(kj * qj for kj, qj in zip(k, angles, strict=True) if kj))
    if arg == 0:
        return sp.Integer(1)
    return sp.sin(arg) if sine else sp.cos(arg)


def dot(a: Iterable[TrigPoly], b: Iterable[TrigPoly]) -> TrigPoly:
    """Σ a_i b_i of two equally long sequences (at least one entry)."""
    pairs = list(zip(a, b, strict=True))
    total = pairs[0][0] * pairs[0][1]
    for x, y in pairs[1:]:
        total = total + x * y
    return total


def diff_generator(c: PolyElement, i: int) -> PolyElement:
    """∂c/∂x_i for the ring's generator number i (sympy's ``diff`` looks the generator up by equality: slow)."""
    terms = {}
    for monom, coeff in c.items():
        e = monom[i]
        if e:
            terms[(*monom[:i], e - 1, *monom[i + 1 :])] = coeff * e
    return c.ring.from_dict(terms) if terms else c.ring.zero


def _unit(n: int, j: int) -> tuple[int, ...]:
    return tuple(1 if i == j else 0 for i in range(n))


def _accumulate(acc: dict[Mode, PolyElement], mode: Mode, c: PolyElement) -> None:
    if mode in acc:
        acc[mode] = acc[mode] + c
    else:
        acc[mode] = c


def _product(k1: tuple[int, ...], s1: bool, k2: tuple[int, ...], s2: bool) -> Iterator[tuple[Mode, int, bool]]:
    """The modes of the product of two modes, with signs and whether a factor ½ applies.

    cos a cos b = ½[cos(a − b) + cos(a + b)], sin a sin b = ½[cos(a − b) − cos(a + b)],
    sin a cos b = ½[sin(a + b) + sin(a − b)], cos a sin b = ½[sin(a + b) − sin(a − b)];
    a product with the constant mode is the other mode.
    """
    if not any(k1):
        yield (k2, s2), 1, False
        return
    if not any(k2):
        yield (k1, s1), 1, False
        return
    plus = tuple(x + y for x, y in zip(k1, k2, strict=True))
    minus = tuple(x - y for x, y in zip(k1, k2, strict=True))
    if s1 == s2:  # cos·cos or sin·sin: cosines of the difference and the sum
        for k, sign in ((minus, 1), (plus, 1 if not s1 else -1)):
            mode, flip = _normal(k, False)
            yield (mode, False), sign * flip, True
    else:  # sin a cos b, or cos a sin b = sin b cos a
        diff_sign = 1 if s1 else -1
        for k, sign in ((plus, 1), (minus, diff_sign)):
            mode, flip = _normal(k, True)
            if flip:
                yield (mode, True), sign * flip, True
