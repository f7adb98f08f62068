r"""The base parameters: the linear combinations of the standard parameters that τ depends on.

τ = Y(q, q̇, q̈) Φ with Φ the 10 n standard parameters; some columns of Y are zero
(a parameter that never moves, such as the mass of a body on the base's axis) and others
are linear combinations of earlier ones (the mass of body 2 acts through the first moment
and inertia of body 1). Writing every column of Y in the basis of the functions it is made of
(the Fourier modes of :mod:`~ctc.symbolic.trigpoly` times monomials in q̇, q̈ and the
prismatic positions — linearly independent functions) turns Y into a constant matrix A with
one column per parameter, and

.. math::

    A = A_B\,[\,I \;\; K\,]\,P \quad\Longrightarrow\quad
    \tau = Y_B(q, \dot q, \ddot q)\,(\Phi_B + K \Phi_D),

with B the independent columns (the first ones in Pinocchio's parameter order, so the
parameters of bodies near the base absorb those of their children), D the dependent ones
and K their coefficients. The number of base parameters is rank A, the rank of Y stacked
over generic states. A is exact when its entries hold symbols (the paper's lengths):
row reduction over the field of fractions of those symbols. Otherwise A is computed in
floating point and the independent columns are found by Gram–Schmidt on unit-scaled
columns in order (a column is dependent when less than :data:`RANK_RTOL` of it is left),
K by least squares.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.matrices import DomainMatrix

from ctc.symbolic import deadline
from ctc.symbolic.trigpoly import TrigPoly

#: A column counts as dependent when the part of it (scaled to unit norm) outside the earlier ones is below this.
RANK_RTOL = 1e-8


@dataclass(frozen=True)
class BaseParameters:
    """The grouping of the standard parameters into base parameters.

    Attributes:
        standard: the standard parameters, shape (p,) (Pinocchio's order).
        independent: indices into ``standard`` of the columns kept, shape (nb,).
        zero: indices of the identically zero columns (parameters τ does not depend on).
        K: coefficients of the dependent parameters, shape (nb, p) with K[:, independent] = I:
            the base parameters are β = K Φ.
        expressions: β as sympy expressions in the standard parameters, shape (nb,).
    """

    standard: tuple[sp.Symbol, ...]
    independent: tuple[int, ...]
    zero: tuple[int, ...]
    K: sp.ImmutableMatrix
    expressions: tuple[sp.Expr, ...]

    @property
    def count(self) -> int:
        """Number of base parameters (rank of the stacked regressor)."""
        return len(self.independent)

    def matrix(self, constants: dict[sp.Symbol, float] | None = None) -> np.ndarray:
        """K as numbers, shape (nb, p); ``constants`` give the symbols K may hold (l1, g)."""
        k = self.K.subs(constants) if constants else self.K
        return np.array(k.tolist(), dtype=float).reshape(self.count, len(self.standard))


Row = tuple[int, object, tuple[int, ...]]
#: Per row of A, per column, the entry as {monomial in the constant generators: coefficient}.
Entries = dict[Row, dict[int, dict[tuple[int, ...], object]]]


def coefficient_matrix(y: Sequence[Sequence[TrigPoly]], state: Sequence[int]) -> Entries:
    """A: the columns of Y in the basis (row of Y, Fourier mode, monomial in the state generators).

    Args:
        y: the regressor, n × p trigonometric polynomials.
        state: ring indices of the generators that vary with the state (q̇, q̈, prismatic q);
            the others (g, symbolic lengths) are constants and stay in the entries.

    Returns:
        row label -> column -> the entry, a polynomial in the constants as ``{monomial: coefficient}``.
    """
    rows: Entries = {}
    wanted = set(state)
    for i, row in enumerate(y):
        deadline.check()
        for col, entry in enumerate(row):
            for mode, c in entry:
                for monom, coeff in c.items():
                    key = (i, mode, tuple(monom[s] for s in state))
                    constant = tuple(0 if k in wanted else e for k, e in enumerate(monom))
                    rows.setdefault(key, {}).setdefault(col, {})[constant] = coeff
    return rows


def base_parameters(
    y: Sequence[Sequence[TrigPoly]],
    standard: Sequence[sp.Symbol],
    state: Sequence[int],
    constants: dict[int, object] | None = None,
    exact: bool = False,
) -> BaseParameters:
    """Group the standard parameters (module docstring).

    Args:
        y: the regressor, n × p, columns in the order of ``standard``.
        standard: the p standard parameters.
        state: ring indices of the state generators (see :func:`coefficient_matrix`).
        constants: values (domain numbers) of the other generators of the ring by index
            (g ...): the independent columns are then found numerically; ``None`` keeps them
            as symbols (exact row reduction).
        exact: with ``constants``, the entries of A are exact (rotations of 0 and ±1): K is
            then solved exactly on rows where the independent columns are independent, and
            kept if it reproduces A; otherwise K is the least-squares solution.
    """
    rows = coefficient_matrix(y, state)
    p = len(standard)
    ring = y[0][0].ring
    labels = sorted(rows, key=str)
    if constants is None:
        entries = [
            [ring.from_dict(rows[key][c]).as_expr() if c in rows[key] else sp.Integer(0) for c in range(p)]
            for key in labels
        ]
        independent, k = _exact_grouping(entries, p)
    else:
        exact_a = [[_value(rows[key].get(c, {}), constants) for c in range(p)] for key in labels]
        a = np.zeros((len(labels), p))  # (rows, p)
        for r, row in enumerate(exact_a):
            a[r] = [float(x) for x in row]  # type: ignore[arg-type]
        independent, k = _numeric_grouping(a)
        if exact and independent:
            k = _exact_coefficients(exact_a, a, independent) or k
    used = {c for key in labels for c in rows[key]}
    zero = tuple(c for c in range(p) if c not in used)
    phi = sp.Matrix(standard)
    expressions = tuple(sp.expand(x) for x in (k * phi)) if k.rows else ()
    return BaseParameters(tuple(standard), tuple(independent), zero, sp.ImmutableMatrix(k), expressions)


def _value(poly: dict[tuple[int, ...], object], constants: dict[int, object]) -> object:
    """An entry of A with the constants substituted, exactly (domain arithmetic)."""
    total: object = 0
    for monom, coeff in poly.items():
        term = coeff
        for k, e in enumerate(monom):
            if e:
                term = term * constants[k] ** e  # type: ignore[operator]
        total = total + term  # type: ignore[operator]
    return total


def _exact_coefficients(exact_a: list[list[object]], a: np.ndarray, independent: list[int]) -> sp.Matrix | None:
    """K solved exactly on nb rows where A_B is regular; None unless it reproduces all of A to 1e-12."""
    rows = _independent_rows(a[:, independent])
    nb, p = len(independent), a.shape[1]
    if len(rows) < nb:
        return None
    lhs = DomainMatrix([[QQ.convert(exact_a[r][c]) for c in independent] for r in rows], (nb, nb), QQ)
    rhs = DomainMatrix([[QQ.convert(exact_a[r][c]) for c in range(p)] for r in rows], (nb, p), QQ)
    k = lhs.lu_solve(rhs).to_Matrix()  # (nb, p)
    k_float = np.array(k.tolist(), dtype=float)
    misfit = np.max(np.abs(a[:, independent] @ k_float - a), initial=0.0)
    return k if misfit <= 1e-12 * max(float(np.max(np.abs(a))), 1e-300) else None


def _independent_rows(a_b: np.ndarray) -> list[int]:
    """Rows of A_B (rows, nb) that are linearly independent, greedily (Gram–Schmidt on unit rows)."""
    basis: list[np.ndarray] = []
    chosen: list[int] = []
    norms = np.linalg.norm(a_b, axis=1)
    for r in np.argsort(-norms):
        if norms[r] == 0 or len(chosen) == a_b.shape[1]:
            break
        x = a_b[r] / norms[r]
        for _ in range(2):
            for b in basis:
                x = x - (b @ x) * b
        left = float(np.linalg.norm(x))
        if left > 1e-6:
            basis.append(x / left)
            chosen.append(int(r))
    return chosen


def _exact_grouping(entries: list[list[sp.Expr]], p: int) -> tuple[list[int], sp.Matrix]:
    """Pivots and K of the reduced row echelon form of A, over the fractions of its symbols."""
    if not entries:
        return [], sp.zeros(0, p)
    a = DomainMatrix.from_list_sympy(len(entries), p, entries)
    a = a.convert_to(a.domain.get_field())
    rref, pivots = a.rref()
    rows = rref.to_Matrix()
    k = sp.Matrix([[sp.factor(rows[r, c]) for c in range(p)] for r in range(len(pivots))])
    return list(pivots), k


def _numeric_grouping(a: np.ndarray) -> tuple[list[int], sp.Matrix]:
    """Independent columns of A (rows, p) by ordered Gram–Schmidt on unit columns, K by least squares."""
    p = a.shape[1]
    norms = np.linalg.norm(a, axis=0)  # (p,)
    basis: list[np.ndarray] = []
    independent = []
    for c in range(p):
        if norms[c] == 0:
            continue
        r = a[:, c] / norms[c]
        for _ in range(2):  # twice: Gram–Schmidt is then orthogonal to working precision
            for b in basis:
                r = r - (b @ r) * b
        left = float(np.linalg.norm(r))
        if left > RANK_RTOL:
            basis.append(r / left)
            independent.append(c)
    if not independent:
        return [], sp.zeros(0, p)
    scale = np.where(norms > 0, norms, 1.0)  # (p,)
    unit = a / scale  # (rows, p), unit columns: least squares on them is well conditioned
    coef, *_ = np.linalg.lstsq(unit[:, independent], unit, rcond=None)  # (nb, p): A ≈ A_B coef
    coef = coef * scale[None, :] / scale[independent][:, None]
    coef[:, independent] = np.eye(len(independent))
    coef[np.abs(coef) < 1e-14 * max(1.0, float(np.max(np.abs(coef))))] = 0.0
    return independent, sp.Matrix([[_number(x) for x in row] for row in coef])


def _number(x: float) -> sp.Expr:
    """An exact number for a coefficient: the integer or decimal of ≤ 12 places within 1e-14 of it, else the float."""
    x = float(x)
    for digits in range(0, 13):
        r = round(x, digits)
        if abs(r - x) <= 1e-14 * abs(x):
            return sp.Integer(int(r)) if digits == 0 else sp.Rational(repr(r))
    return sp.Float(x, 15)
