r"""From trigonometric polynomials to sympy expressions in the shape of the paper's equations.

A derived entry is :math:`\sum_k c_k(\theta)\,\mathrm{trig}(k \cdot q)` with :math:`c_k`
polynomials in the parameters θ. :func:`shaped` writes it in whichever of two groupings
is shorter (fewer sympy operations):

- by inertial parameter, :math:`\sum_\phi \phi \sum_k c_{k\phi}\,\mathrm{trig}(k \cdot q)` —
  the paper's M11 = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2 cos q2) + I1 + I2;
- by mode, :math:`\sum_k c_k\,\mathrm{trig}(k \cdot q)`, each :math:`c_k` with its common monomial
  taken out — the paper's
  G1 = (m1 lc1 + m2 l1) g sin q1 + m2 lc2 g sin(q1 + q2).

Before that, :func:`substitute` replaces ring generators by numbers (``--numeric``) and
:func:`compose` by polynomials (the standard parameters in Table 1's symbols).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy as sp
from sympy.polys.rings import PolyElement, PolyRing

from ctc.symbolic.trigpoly import Mode, TrigPoly, trig


def substitute(f: TrigPoly, values: Mapping[int, object]) -> TrigPoly:
    """``f`` with the ring's generators number i set to the domain numbers ``values[i]``."""
    ring = f.ring

    def numbers(c: PolyElement) -> PolyElement:
        terms: dict[tuple[int, ...], object] = {}
        for monom, coeff in c.items():
            reduced = list(monom)
            for i, x in values.items():
                if monom[i]:
                    coeff = coeff * x ** monom[i]
                    reduced[i] = 0
            key = tuple(reduced)
            terms[key] = terms[key] + coeff if key in terms else coeff
        return ring.from_dict({k: c for k, c in terms.items() if c})

    return f.map(numbers)


def compose(f: TrigPoly, polys: Mapping[int, PolyElement]) -> TrigPoly:
    """``f`` with the ring's generators number i replaced by the ring elements ``polys[i]``."""
    ring = f.ring

    def replaced(c: PolyElement) -> PolyElement:
        total = ring.zero
        for monom, coeff in c.items():
            term = ring({tuple(0 if i in polys else e for i, e in enumerate(monom)): coeff})
            for i, p in polys.items():
                if monom[i]:
                    term = term * p ** monom[i]
            total = total + term
        return total

    return f.map(replaced)


#: Terms by the inertial parameter they hold (ring index, −1 for none): {group: {mode: {monomial: coefficient}}}.
Groups = dict[int, dict[Mode, dict[tuple[int, ...], object]]]


def grouping(f: TrigPoly, inertial: Sequence[int]) -> Groups:
    """The shorter of the two groupings of the module docstring, as terms by group.

    By mode is ``{-1: every mode}``; by parameter puts each term under the inertial parameter
    it holds (with that parameter's exponent removed), ``-1`` for terms that hold none.
    """
    by_mode: Groups = {-1: {m: dict(c.items()) for m, c in f.terms.items()}} if f else {}
    if not inertial or not f:
        return by_mode
    groups = _groups(f, inertial)
    by_parameter = sum(1 + _size(modes) for modes in groups.values())
    return groups if by_parameter < _size(by_mode[-1]) else by_mode


def shaped(f: TrigPoly, angles: Sequence[sp.Symbol], inertial: Sequence[int], digits: int | None = None) -> sp.Expr:
    """The entry as a sympy expression in the grouping of :func:`grouping`.

    Args:
        f: the entry.
        angles: the symbols of q, one per angle of ``f``.
        inertial: ring indices of the parameters to group by (each term holds at most one).
        digits: write non-integer numbers as floats of this many significant digits
            (15: double precision); None keeps them exact (rationals).
    """
    groups = grouping(f, inertial)
    if set(groups) <= {-1}:
        return _by_mode(f.terms, angles, digits)
    return _by_parameter(f.ring, groups, angles, digits)


def _size(modes: Mapping[Mode, Mapping[tuple[int, ...], object]]) -> int:
    """Symbols written (numbers not counted): per mode its trig, the common monomial once, then each term's rest."""
    total = 0
    for (k, _), terms in modes.items():
        monoms = list(terms)
        common = [min(m[i] for m in monoms) for i in range(len(monoms[0]))]
        total += (1 if any(k) else 0) + sum(1 for e in common if e)
        total += sum(sum(1 for e, c in zip(m, common, strict=True) if e > c) for m in monoms)
    return total


def as_expr(c: PolyElement, digits: int | None = None) -> sp.Expr:
    """A ring element as a sympy expression; non-integer numbers as floats of ``digits`` digits if given."""
    if digits is None:
        return c.as_expr()
    symbols = c.ring.symbols
    terms = []
    for monom, coeff in c.items():
        number = sp.Integer(int(coeff)) if coeff.denominator == 1 else sp.Float(float(coeff), digits)
        terms.append(sp.Mul(number, *(x**e for x, e in zip(symbols, monom, strict=True) if e)))
    return sp.Add(*terms)


def _coefficient(c: PolyElement, digits: int | None) -> sp.Expr:
    """The coefficient with its common monomial and a common minus sign taken out: g (l1 m2 + lc1 m1)."""
    if len(c) <= 1:
        return as_expr(c, digits)
    monoms = list(c.keys())
    common = tuple(min(m[i] for m in monoms) for i in range(len(monoms[0])))
    sign = -1 if all(coeff < 0 for coeff in c.values()) else 1
    rest = c.ring.from_dict(
        {tuple(e - k for e, k in zip(m, common, strict=True)): coeff * sign for m, coeff in c.items()}
    )
    factor = sp.Mul(*(x**k for x, k in zip(c.ring.symbols, common, strict=True) if k))
    if factor == 1:
        return as_expr(c, digits)
    return sp.Mul(sign, factor, as_expr(rest, digits), evaluate=True)


def _by_mode(terms: Mapping[Mode, PolyElement], angles: Sequence[sp.Symbol], digits: int | None) -> sp.Expr:
    return sp.Add(*(_coefficient(c, digits) * trig(mode, angles) for mode, c in sorted(terms.items())))


def _groups(f: TrigPoly, inertial: Sequence[int]) -> Groups:
    """Terms by the inertial parameter they hold (its exponent removed), −1 for the others."""
    wanted = set(inertial)
    groups: Groups = {}
    for mode, c in f.terms.items():
        for monom, coeff in c.items():
            found = [i for i in wanted if monom[i]]
            key = found[0] if len(found) == 1 and monom[found[0]] == 1 else -1
            reduced = monom if key < 0 else (*monom[:key], 0, *monom[key + 1 :])
            groups.setdefault(key, {}).setdefault(mode, {})[reduced] = coeff
    return groups


def _by_parameter(
    ring: PolyRing,
    groups: Groups,
    angles: Sequence[sp.Symbol],
    digits: int | None,
) -> sp.Expr:
    parts = []
    for key in sorted(groups):
        inner = _by_mode({m: ring.from_dict(d) for m, d in groups[key].items()}, angles, digits)
        parts.append(inner if key < 0 else ring.symbols[key] * inner)
    return sp.Add(*parts)
