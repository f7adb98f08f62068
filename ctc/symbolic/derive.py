r"""``ctc derive``: a robot's M(q), C(q, q̇), G(q) and regressor Y in closed form, from its URDF.

:func:`derive` is the entry point; it returns a :class:`Derivation` (the sympy matrices, the
symbols, the base parameters) whose methods write it for reading (Markdown, LaTeX) or as code
(a Python module on NumPy, a C header and source)::

    from ctc.robot import load_robot
    from ctc.symbolic.derive import derive

    d = derive(load_robot("two_link"))  # Table 1's symbols: M, C, G equal the paper's Sec. 4
    d.M[0, 0]  # I1 + I2 + lc1**2*m1 + m2*(l1**2 + 2*l1*lc2*cos(q2) + lc2**2)

The pipeline, one module each: :mod:`~ctc.symbolic.kinematics` (the URDF's tree, exact;
body velocities), :mod:`~ctc.symbolic.dynamics` (T, U, M = ∂²T/∂q̇², Christoffel C,
G = ∂U/∂q, Y = ∂τ/∂Φ), :mod:`~ctc.symbolic.base_parameters` (grouping, rank),
:mod:`~ctc.symbolic.expressions` (the paper's shape), :mod:`~ctc.symbolic.render` and
:mod:`~ctc.symbolic.codegen` (formats). All arithmetic is exact, in the canonical form of
:mod:`~ctc.symbolic.trigpoly`: no ``simplify``.

Limits, measured (one core of a shared 2-core machine, sympy 1.14 without gmpy2, seconds for
``derive`` with the symbolic parameters; ``--numeric`` costs the same, it substitutes at the end):

=====================================================  ======  =========
robot                                                  DOF     derive
=====================================================  ======  =========
the paper's arm, Table 1's symbols                     2       0.1
random chain, generic axes and ``rpy``                 3       0.4
random chain, generic axes and ``rpy``                 4       4
random chain, revolute and prismatic mixed             4       1
random chain, generic axes and ``rpy``                 5       60–90
UR5 (``load_robot("ur5")``)                            6       15
random chain, generic axes and ``rpy``                 6       > 600
Panda, fingers locked                                  7       > 600
=====================================================  ======  =========

A generic chain multiplies the number of Fourier modes by about 5 per joint; industrial arms
(parallel and perpendicular axes, exact rotations) stay far smaller. ``timeout`` (default
60 s) stops a derivation that swells with :class:`~ctc.exceptions.DerivationTimeout`, which
names the DOF count.
"""

from __future__ import annotations

import time
import types
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import sympy as sp
from sympy.polys.domains import QQ

from ctc.exceptions import InvalidConfig
from ctc.robot import Robot
from ctc.symbolic import deadline
from ctc.symbolic.base_parameters import BaseParameters, base_parameters
from ctc.symbolic.dynamics import Symbols, TreeDynamics, derive_tree, index
from ctc.symbolic.expressions import compose, shaped, substitute
from ctc.symbolic.kinematics import KinematicTree, exact, kinematic_tree
from ctc.symbolic.paper import PAPER_INERTIAL, PAPER_SYMBOLS, paper_standard_parameters, paper_tree, paper_values
from ctc.symbolic.trigpoly import TrigPoly

#: The sets of symbols a derivation can be written in.
SYMBOL_SETS = ("standard", "paper")
#: Default time limit of :func:`derive` [s].
DEFAULT_TIMEOUT = 60.0

SymbolSet = Literal["standard", "paper"]


@dataclass(frozen=True)
class Derivation:
    r"""A robot's dynamics in closed form.

    .. math:: \tau = M(q)\,\ddot q + C(q, \dot q)\,\dot q + G(q) = Y(q, \dot q, \ddot q)\,\Phi

    Angles of continuous joints are angles here (Pinocchio's (cos, sin) pair is atan2'ed).

    Attributes:
        robot: the robot's name.
        dof_names: the joints, in Pinocchio's order, length n.
        joint_kinds: their URDF types ("revolute", "continuous", "prismatic"), length n.
        numeric: True when the URDF's numbers replace the parameters.
        symbols: "standard" (per body m, mx, my, mz, Ixx … Izz, and g) or "paper"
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
        kinetic: T(q, q̇) [J].
        potential: U(q) [J].
        M: inertia matrix [kg m²], (n, n).
        C: Coriolis matrix, Christoffel symbols of M, (n, n); C q̇ [N m].
        G: gravity torques [N m], (n, 1).
        Y: regressor, (n, 10 n), in q, v, a (and g, l1 when symbolic).
        base: the base-parameter grouping of Y's columns.
        seconds: time the derivation took [s].
    """

    robot: str
    dof_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    numeric: bool
    symbols: str
    q: tuple[sp.Symbol, ...]
    v: tuple[sp.Symbol, ...]
    a: tuple[sp.Symbol, ...]
    parameters: tuple[sp.Symbol, ...]
    values: tuple[float, ...]
    standard: tuple[sp.Symbol, ...]
    standard_values: tuple[float, ...]
    gravity: float
    kinetic: sp.Expr
    potential: sp.Expr
    M: sp.ImmutableMatrix
    C: sp.ImmutableMatrix
    G: sp.ImmutableMatrix
    Y: sp.ImmutableMatrix
    base: BaseParameters
    seconds: float = 0.0
    _module: list[types.ModuleType] = field(default_factory=list, repr=False, compare=False)

    @property
    def n(self) -> int:
        """Degrees of freedom."""
        return len(self.q)

    @property
    def tau(self) -> sp.ImmutableMatrix:
        """τ = M q̈ + C q̇ + G [N m], (n, 1), eq. (1) without friction."""
        a, v = sp.Matrix(self.a), sp.Matrix(self.v)
        return sp.ImmutableMatrix(self.M * a + self.C * v + self.G)

    @property
    def base_expressions(self) -> tuple[sp.Expr, ...]:
        """The base parameters in this derivation's symbols (Table 1's for "paper"), length ``base.count``."""
        if self.symbols != "paper" or self.numeric:
            return self.base.expressions
        subs = paper_standard_parameters(self.standard)
        return tuple(sp.expand(x.xreplace(subs)) for x in self.base.expressions)

    def base_matrix(self) -> np.ndarray:
        """K of β = K Φ at the URDF's values (K holds l1 in Table 1's symbols), shape (nb, 10 n)."""
        return self.base.matrix(dict(zip(self.parameters, self.values, strict=True)))

    def to_markdown(self) -> str:
        """The equations for reading, as Markdown with LaTeX math (``$$ … $$``)."""
        from ctc.symbolic.render import to_markdown

        return to_markdown(self)

    def to_latex(self) -> str:
        """The equations as a LaTeX document body (``align*`` blocks)."""
        from ctc.symbolic.render import to_latex

        return to_latex(self)

    def to_python(self) -> str:
        """An importable Python module: ``M(q)``, ``C(q, v)``, ``G(q)``, ``Y(q, v, a)`` on NumPy, batched.

        See :func:`ctc.symbolic.codegen.to_python` for the signatures.
        """
        from ctc.symbolic.codegen import to_python

        return to_python(self)

    def to_c(self, prefix: str | None = None) -> tuple[str, str]:
        """A C99 header and source with the same functions (``gcc -Wall -Werror`` clean).

        See :func:`ctc.symbolic.codegen.to_c` for the signatures.
        """
        from ctc.symbolic.codegen import to_c

        return to_c(self, prefix)

    def module(self) -> types.ModuleType:
        """The module of :meth:`to_python`, executed (once) and returned."""
        if not self._module:
            mod = types.ModuleType(f"ctc_derived_{self.robot}")
            exec(compile(self.to_python(), mod.__name__, "exec"), mod.__dict__)  # our own generated code
            self._module.append(mod)
        return self._module[0]


def derive(
    robot: Robot,
    *,
    numeric: bool = False,
    symbols: SymbolSet | None = None,
    timeout: float | None = DEFAULT_TIMEOUT,
) -> Derivation:
    """Derive the robot's M, C, G and Y from its URDF, symbolically.

    Args:
        robot: the robot (its URDF file is read; locked joints are folded at their
            reference value, gravity is the model's).
        numeric: substitute the URDF's numbers for the parameters (the output the paper
            prints: numbers where the URDF has them).
        symbols: "standard" (per body m_i, first moments mx_i my_i mz_i, the six inertia
            entries about the joint frame, and g) or "paper" (Table 1's symbols, the
            paper's arm only); default "paper" for ``load_robot("two_link")``, else
            "standard". Ignored when ``numeric``.
        timeout: time limit [s]; None for none.

    Returns:
        the :class:`Derivation`.

    Raises:
        RobotFileError: the robot has no URDF file, or it does not match the model.
        InvalidConfig: an unknown ``symbols``, "paper" for another robot, or a timeout ≤ 0.
        DerivationTimeout: the derivation took longer than ``timeout``; it names the DOF count.
    """
    kind = symbols if symbols is not None else ("paper" if robot.is_paper_arm else "standard")
    if kind not in SYMBOL_SETS:
        raise InvalidConfig("symbols", f"expected one of {', '.join(SYMBOL_SETS)}, got {kind!r}", valid=SYMBOL_SETS)
    if timeout is not None and not (isinstance(timeout, (int, float)) and timeout > 0):
        raise InvalidConfig("timeout", f"expected a time limit > 0 s or None, got {timeout!r}")
    tree = kinematic_tree(robot)
    paper = kind == "paper" and not numeric
    if paper:
        tree = paper_tree(tree)
    start = time.monotonic()
    with deadline.deadline(timeout, tree.n):
        d = derive_tree_expressions(tree, numeric=numeric, paper=paper)
    return replace(d, seconds=time.monotonic() - start)


def gravity_direction(tree: KinematicTree) -> tuple[tuple[sp.Expr, sp.Expr, sp.Expr], float]:
    """ĝ exact (snapped like rotations) and |g| [m/s²]; ĝ = (0, 0, −1) when g = 0."""
    g = float(np.linalg.norm(tree.gravity))
    unit = tree.gravity / g if g > 0 else np.array([0.0, 0.0, -1.0])
    return tuple(sp.Integer(round(x)) if abs(x - round(x)) <= 1e-15 else exact(x) for x in unit), g  # type: ignore[return-value]


def derive_tree_expressions(tree: KinematicTree, *, numeric: bool, paper: bool) -> Derivation:
    """The :class:`Derivation` of a tree (:func:`derive` without the checks and the time limit)."""
    s = Symbols.for_tree(tree, extra=PAPER_SYMBOLS[:-1] if paper else ())
    g_dir, g = gravity_direction(tree)
    with deadline.stage("T, U, M, C, G and Y"):
        dyn = derive_tree(tree, s, g_dir)
    ring = dyn.ring
    phi_values = tree.inertias.ravel()
    numbers = {index(ring, p): QQ.from_sympy(exact(x)) for p, x in zip(s.phi, phi_values, strict=True)}
    g_index = index(ring, s.g)
    numbers[g_index] = QQ.from_sympy(exact(g))
    if numeric:
        to_numbers = lambda f: substitute(f, numbers)  # noqa: E731
        inertial: list[int] = []
        parameters: tuple[sp.Symbol, ...] = ()
        values: tuple[float, ...] = ()
    elif paper:
        polys = {index(ring, p): ring.from_expr(e) for p, e in paper_standard_parameters(s.phi).items()}
        to_numbers = lambda f: compose(f, polys)  # noqa: E731
        inertial = [index(ring, x) for x in PAPER_INERTIAL]
        parameters, values = PAPER_SYMBOLS, paper_values()
    else:
        to_numbers = lambda f: f  # noqa: E731
        inertial = [index(ring, p) for p in s.phi]
        parameters, values = (*s.phi, s.g), (*map(float, phi_values), g)
    with deadline.stage("the expressions"):
        m, c, gv, t, u = _expressions(dyn, to_numbers, inertial, numeric)
        y_polys = [[substitute(e, {g_index: numbers[g_index]}) if numeric else e for e in row] for row in dyn.Y]
        y = sp.ImmutableMatrix([[_finish(shaped(e, s.q, []), numeric) for e in row] for row in y_polys])
    with deadline.stage("the base parameters"):
        state = [index(ring, x) for x in (*s.v, *s.a)]
        state += [index(ring, q) for q, j in zip(s.q, tree.joints, strict=True) if j.kind == "prismatic"]
        constants = None if paper else {g_index: g}
        base = base_parameters(y_polys, s.phi, state, constants)
    return Derivation(
        robot=tree.name,
        dof_names=tuple(j.name for j in tree.joints),
        joint_kinds=tuple(j.urdf_kind for j in tree.joints),
        numeric=numeric,
        symbols="paper" if paper else "standard",
        q=s.q,
        v=s.v,
        a=s.a,
        parameters=tuple(parameters),
        values=tuple(float(x) for x in values),
        standard=s.phi,
        standard_values=tuple(map(float, phi_values)),
        gravity=g,
        kinetic=t,
        potential=u,
        M=m,
        C=c,
        G=gv,
        Y=y,
        base=base,
    )


def _finish(expr: sp.Expr, numeric: bool) -> sp.Expr:
    """Numbers as floats (double precision) in numeric mode; exact otherwise."""
    if not numeric:
        return expr
    return expr.xreplace({r: sp.Float(r) for r in expr.atoms(sp.Rational) if not r.is_Integer})


def _expressions(
    dyn: TreeDynamics, convert: object, inertial: list[int], numeric: bool
) -> tuple[sp.ImmutableMatrix, sp.ImmutableMatrix, sp.ImmutableMatrix, sp.Expr, sp.Expr]:
    """M, C, G, T, U as sympy, after ``convert`` (numbers or Table 1's symbols), in the paper's shape."""
    q = dyn.symbols.q
    n = len(q)

    def expr(f: TrigPoly) -> sp.Expr:
        deadline.check()
        return _finish(shaped(convert(f), q, inertial), numeric)  # type: ignore[operator]

    upper = {(j, k): expr(dyn.M[j][k]) for j in range(n) for k in range(j, n)}
    m = sp.ImmutableMatrix(n, n, lambda j, k: upper[(min(j, k), max(j, k))])
    c = sp.ImmutableMatrix(n, n, lambda j, k: expr(dyn.C[j][k]))
    g = sp.ImmutableMatrix([expr(x) for x in dyn.G])
    return m, c, g, expr(dyn.kinetic), expr(dyn.potential)
