r"""The derived model: a robot's M, C, G, τ, Y as exact trigonometric polynomials and as sympy.

:class:`DerivedModel` is what :func:`ctc.symbolic.derive.derive` computes, without the output
formats: the symbols, the URDF's values, the base parameters, the exact trigonometric
polynomials (:attr:`DerivedModel.model`) and, built from them when first asked for, the sympy
matrices in the paper's shape (:mod:`~ctc.symbolic.expressions`). The identity checks of
property 2.3 and of the Christoffel symmetry run on the exact form.
:class:`ctc.symbolic.derive.Derivation` adds the outputs (Markdown, LaTeX, Python, C).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import sympy as sp

from ctc.symbolic.base_parameters import BaseParameters
from ctc.symbolic.dynamics import TreeDynamics, christoffel_defect, skew_defect
from ctc.symbolic.expressions import shaped
from ctc.symbolic.paper import paper_standard_parameters
from ctc.symbolic.trigpoly import TrigPoly


@dataclass(frozen=True)
class DerivedModel:
    r"""A robot's dynamics in closed form, without the output formats.

    .. math:: \tau = M(q)\,\ddot q + C(q, \dot q)\,\dot q + G(q) = Y(q, \dot q, \ddot q)\,\Phi

    Angles of continuous joints are angles here (Pinocchio's (cos, sin) pair is atan2'ed).
    The sympy matrices (:attr:`M`, :attr:`C`, :attr:`G`, :attr:`Y`, :attr:`tau`) are built
    from :attr:`model` when first used; the code outputs and the identity checks work on
    :attr:`model` directly.

    Attributes:
        robot: the robot's name.
        dof_names: the joints, in Pinocchio's order, length n.
        joint_kinds: their URDF types ("revolute", "continuous", "prismatic"), length n.
        numeric: True when the URDF's numbers replace the parameters.
        symbol_set: "standard" (per body m, mx, my, mz, Ixx … Izz, and g) or "paper"
            (Table 1's l1, lc1, lc2, m1, m2, I1, I2, g).
        q: joint positions q1 … qn [rad or m].
        v: joint velocities v1 … vn (q̇) [rad/s or m/s].
        a: joint accelerations a1 … an (q̈) [rad/s² or m/s²].
        parameters: the symbols besides q, v, a that M, C, G hold (empty when numeric).
        values: the URDF's numbers for ``parameters`` [SI].
        standard: the 10 n standard parameters, Y's columns, Pinocchio's order.
        standard_values: the URDF's numbers for ``standard`` (Pinocchio's
            ``inertias[i].toDynamicParameters()``) [kg, kg m, kg m²].
        gravity: |g| [m/s²] of the robot.
        base: the base-parameter grouping of Y's columns.
        model: the exact trigonometric polynomials of T, U, M, C, G, τ, Y in this
            derivation's symbols (numbers when numeric).
        inertial: ring indices of the parameters the expressions are grouped by.
        seconds: time the derivation took [s].
    """

    robot: str
    dof_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    numeric: bool
    symbol_set: str
    q: tuple[sp.Symbol, ...]
    v: tuple[sp.Symbol, ...]
    a: tuple[sp.Symbol, ...]
    parameters: tuple[sp.Symbol, ...]
    values: tuple[float, ...]
    standard: tuple[sp.Symbol, ...]
    standard_values: tuple[float, ...]
    gravity: float
    base: BaseParameters
    model: TreeDynamics = field(repr=False, compare=False)
    inertial: tuple[int, ...] = field(default=(), repr=False)
    seconds: float = 0.0

    @property
    def n(self) -> int:
        """Degrees of freedom."""
        return len(self.q)

    @property
    def symbols(self) -> dict[str, sp.Symbol]:
        """Every symbol by name: q1 …, v1 …, a1 …, the parameters and the standard parameters."""
        return {s.name: s for s in (*self.q, *self.v, *self.a, *self.parameters, *self.standard)}

    def expression(self, f: TrigPoly) -> sp.Expr:
        """One entry of :attr:`model` as a sympy expression in the paper's shape (numbers as doubles if numeric)."""
        return shaped(f, self.q, self.inertial, digits=15 if self.numeric else None)

    def _matrix(self, rows: list[list[TrigPoly]]) -> sp.ImmutableMatrix:
        return sp.ImmutableMatrix([[self.expression(f) for f in row] for row in rows])

    @cached_property
    def M(self) -> sp.ImmutableMatrix:  # noqa: N802 (the paper's name)
        """The inertia matrix [kg m²], (n, n), symmetric, in q."""
        n = self.n
        upper = {(j, k): self.expression(self.model.M[j][k]) for j in range(n) for k in range(j, n)}
        return sp.ImmutableMatrix(n, n, lambda j, k: upper[(min(j, k), max(j, k))])

    @cached_property
    def C(self) -> sp.ImmutableMatrix:  # noqa: N802 (the paper's name)
        """The Coriolis matrix, Christoffel symbols of M, (n, n), in q and q̇; C q̇ [N m]."""
        return self._matrix(self.model.C)

    @cached_property
    def G(self) -> sp.ImmutableMatrix:  # noqa: N802 (the paper's name)
        """The gravity torques ∂U/∂q [N m], (n, 1), in q."""
        return self._matrix([[f] for f in self.model.G])

    @cached_property
    def Y(self) -> sp.ImmutableMatrix:  # noqa: N802 (the paper's name)
        """The regressor, (n, 10 n), in q, q̇, q̈: τ = Y Φ, columns in Pinocchio's order."""
        return self._matrix(self.model.Y)

    @cached_property
    def tau(self) -> sp.ImmutableMatrix:
        """τ = M q̈ + C q̇ + G [N m], (n, 1), eq. (1) without friction."""
        return self._matrix([[f] for f in self.model.tau])

    @cached_property
    def kinetic(self) -> sp.Expr:
        """Kinetic energy T(q, q̇) [J]."""
        return self.expression(self.model.kinetic)

    @cached_property
    def potential(self) -> sp.Expr:
        """Potential energy U(q) [J]."""
        return self.expression(self.model.potential)

    @property
    def base_expressions(self) -> tuple[sp.Expr, ...]:
        """The base parameters in this derivation's symbols (Table 1's for "paper"), length ``base.count``."""
        if self.symbol_set != "paper" or self.numeric:
            return self.base.expressions
        subs = paper_standard_parameters(self.standard)
        return tuple(sp.expand(x.xreplace(subs)) for x in self.base.expressions)

    def skew_defect(self) -> int:
        """Entries of (Ṁ − 2C) + (Ṁ − 2C)ᵀ not identically 0: 0 when property 2.3 holds exactly."""
        return skew_defect(self.model)

    def christoffel_defect(self) -> int:
        """Christoffel symbols Γ_ijk ≠ Γ_ikj: 0 when C(q, q̇) w = C(q, w) q̇ identically."""
        return christoffel_defect(self.model)

    def base_matrix(self) -> np.ndarray:
        """K of β = K Φ at the URDF's values (K holds l1 in Table 1's symbols), shape (nb, 10 n)."""
        return self.base.matrix(dict(zip(self.parameters, self.values, strict=True)))
