r"""Lagrange's equations of a kinematic tree: energies, M, Christoffel C, G, τ and the regressor Y.

Each body i carries the ten standard (barycentric) parameters of Pinocchio, in its own frame
(the frame of its joint): mass :math:`m_i` [kg], first moment :math:`h_i = m_i c_i` [kg m] and
inertia :math:`I_i` about the frame's origin [kg m²], named ``m{i} mx{i} my{i} mz{i} Ixx{i}
Ixy{i} Iyy{i} Ixz{i} Iyz{i} Izz{i}`` (:data:`~ctc.symbolic.kinematics.PARAMETER_NAMES`).
With the body velocities :math:`\omega_i, v_i`, gravity direction :math:`\gamma_i` and
height :math:`\eta_i` of :func:`~ctc.symbolic.kinematics.body_motions`:

.. math::

    T = \sum_i \tfrac12 m_i v_i^\top v_i + v_i^\top(\omega_i \times h_i) + \tfrac12 \omega_i^\top I_i \omega_i,
    \qquad U = -g \sum_i (m_i \eta_i + \gamma_i^\top h_i),

    M_{jk} = \frac{\partial^2 T}{\partial \dot q_j \partial \dot q_k},\qquad
    C_{jk} = \sum_l \tfrac12\Big(\frac{\partial M_{jk}}{\partial q_l} + \frac{\partial M_{jl}}{\partial q_k}
        - \frac{\partial M_{kl}}{\partial q_j}\Big)\dot q_l,\qquad
    G_j = \frac{\partial U}{\partial q_j},

    \tau = M(q)\,\ddot q + C(q, \dot q)\,\dot q + G(q) = Y(q, \dot q, \ddot q)\,\Phi \quad \text{eq. (1), (1.a)}.

C is built from the Christoffel symbols of M, the choice that makes :math:`\dot M - 2C`
skew-symmetric (property 2.3). Every quantity is linear in Φ, so the columns of Y are the
derivatives of τ with respect to the parameters, in Pinocchio's order
(``computeJointTorqueRegressor``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.rings import PolyRing

from ctc.symbolic import deadline
from ctc.symbolic.kinematics import PARAMETER_NAMES, BodyMotion, KinematicTree, Vec3, body_motions
from ctc.symbolic.trigpoly import TrigPoly, dot

Matrix = list[list[TrigPoly]]


@dataclass(frozen=True)
class Symbols:
    """The symbols of a derivation.

    Attributes:
        q: joint positions q1 … qn [rad or m].
        v: joint velocities v1 … vn (q̇) [rad/s or m/s].
        a: joint accelerations a1 … an (q̈) [rad/s² or m/s²].
        phi: the standard parameters, 10 per body in Pinocchio's order, shape (10 n,).
        g: gravity's magnitude [m/s²].
        extra: other symbols the tree or a substitution uses (lengths such as l1).
    """

    q: tuple[sp.Symbol, ...]
    v: tuple[sp.Symbol, ...]
    a: tuple[sp.Symbol, ...]
    phi: tuple[sp.Symbol, ...]
    g: sp.Symbol
    extra: tuple[sp.Symbol, ...] = ()

    @classmethod
    def for_tree(cls, tree: KinematicTree, extra: tuple[sp.Symbol, ...] = ()) -> Symbols:
        """Symbols for the tree's n bodies, plus the free symbols of its origins and ``extra``."""
        n = tree.n
        phi = tuple(sp.Symbol(f"{name}{i}") for i in range(1, n + 1) for name in PARAMETER_NAMES)
        g = sp.Symbol("g")
        found = {s for j in tree.joints for x in j.xyz for s in sp.sympify(x).free_symbols}
        more = tuple(x for x in dict.fromkeys([*extra, *sorted(found, key=str)]) if x not in {*phi, g})
        return cls(
            q=tuple(sp.Symbol(f"q{i}") for i in range(1, n + 1)),
            v=tuple(sp.Symbol(f"v{i}") for i in range(1, n + 1)),
            a=tuple(sp.Symbol(f"a{i}") for i in range(1, n + 1)),
            phi=phi,
            g=g,
            extra=more,
        )


@dataclass(frozen=True)
class TreeDynamics:
    """The derived model as trigonometric polynomials (see the module docstring).

    Attributes:
        tree: the bodies derived.
        ring: the coefficient ring: Φ, the extra symbols, g, prismatic positions, v, a.
        symbols: the symbols behind the ring and the angles.
        kinetic: T [J].
        potential: U [J].
        M: inertia matrix [kg m²], n × n.
        C: Coriolis matrix, n × n, linear in v.
        G: gravity torques [N m], n.
        tau: M a + C v + G [N m], n.
        Y: regressor, n × 10 n, with τ = Y Φ.
    """

    tree: KinematicTree
    ring: PolyRing
    symbols: Symbols
    kinetic: TrigPoly
    potential: TrigPoly
    M: Matrix
    C: Matrix
    G: list[TrigPoly]
    tau: list[TrigPoly]
    Y: Matrix


def coefficient_ring(tree: KinematicTree, s: Symbols) -> PolyRing:
    """The ring of the coefficients: Φ, the extra symbols, g, the prismatic positions, v and a, over ℚ."""
    prismatic = [q for q, j in zip(s.q, tree.joints, strict=True) if j.kind == "prismatic"]
    return PolyRing([*s.phi, *s.extra, s.g, *prismatic, *s.v, *s.a], QQ)


def energies(motions: list[BodyMotion], ring: PolyRing, s: Symbols) -> tuple[TrigPoly, TrigPoly]:
    """Kinetic and potential energy T, U [J] (module docstring)."""
    n = len(motions)
    kinetic, potential = TrigPoly(ring, n), TrigPoly(ring, n)
    half = QQ(1, 2)
    g = ring(s.g)
    for i, body in enumerate(motions):
        m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (ring(p) for p in s.phi[10 * i : 10 * i + 10])
        w, vel = body.omega, body.velocity
        h = [TrigPoly.constant(ring, n, x) for x in (hx, hy, hz)]
        w_cross_h = [w[1] * h[2] - w[2] * h[1], w[2] * h[0] - w[0] * h[2], w[0] * h[1] - w[1] * h[0]]
        inertia = ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))
        i_w = [w[0] * inertia[r][0] + w[1] * inertia[r][1] + w[2] * inertia[r][2] for r in range(3)]
        kinetic = kinetic + dot(vel, vel) * (m * half) + dot(vel, w_cross_h) + dot(w, i_w) * half
        potential = potential - (body.height * m + dot(body.gravity_dir, h)) * g
    return kinetic, potential


def index(ring: PolyRing, x: sp.Symbol) -> int:
    """The number of the generator ``x`` in ``ring``."""
    return ring.symbols.index(x)


def mass_matrix(kinetic: TrigPoly, ring: PolyRing, s: Symbols) -> Matrix:
    """M = ∂²T/∂q̇², n × n, symmetric."""
    v = [index(ring, x) for x in s.v]
    n = len(v)
    grad = [kinetic.diff(vj) for vj in v]
    m: Matrix = [[TrigPoly(ring, n)] * n for _ in range(n)]
    for j in range(n):
        for k in range(j, n):
            m[j][k] = m[k][j] = grad[j].diff(v[k])
    return m


def position_derivative(f: TrigPoly, tree: KinematicTree, ring: PolyRing, s: Symbols, j: int) -> TrigPoly:
    """∂f/∂q_j: on the angle for a revolute joint, on the coefficients for a prismatic one."""
    return f.diff(index(ring, s.q[j])) if tree.joints[j].kind == "prismatic" else f.diff_angle(j)


def christoffel(m: Matrix, tree: KinematicTree, ring: PolyRing, s: Symbols) -> Matrix:
    """C_jk = Σ_l c_jkl q̇_l, c_jkl = ½(∂_l M_jk + ∂_k M_jl − ∂_j M_kl), n × n."""
    n = len(m)
    dm = [[[position_derivative(m[j][k], tree, ring, s, i) for i in range(n)] for k in range(n)] for j in range(n)]
    v = [ring(x) for x in s.v]
    half = QQ(1, 2)
    c: Matrix = [[TrigPoly(ring, n)] * n for _ in range(n)]
    for j in range(n):
        for k in range(n):
            total = TrigPoly(ring, n)
            for i in range(n):  # the summation index l of the formula
                symbol = dm[j][k][i] + dm[j][i][k] - dm[k][i][j]
                if symbol:
                    total = total + symbol * (v[i] * half)
            c[j][k] = total
    return c


def gravity_torques(potential: TrigPoly, tree: KinematicTree, ring: PolyRing, s: Symbols) -> list[TrigPoly]:
    """G_j = ∂U/∂q_j, n."""
    return [position_derivative(potential, tree, ring, s, j) for j in range(tree.n)]


def inverse_dynamics(m: Matrix, c: Matrix, g: list[TrigPoly], ring: PolyRing, s: Symbols) -> list[TrigPoly]:
    """τ_j = Σ_k M_jk q̈_k + C_jk q̇_k + G_j, eq. (1) without friction."""
    v, a = [ring(x) for x in s.v], [ring(x) for x in s.a]
    tau = []
    for j in range(len(g)):
        total = g[j]
        for k in range(len(g)):
            total = total + m[j][k] * a[k] + c[j][k] * v[k]
        tau.append(total)
    return tau


def derive_tree(tree: KinematicTree, s: Symbols, gravity_dir: Vec3) -> TreeDynamics:
    """T, U, M, C, G, τ and Y of a tree with the symbols ``s``.

    Args:
        tree: the bodies (origins may hold the symbols of ``s.extra``).
        s: the symbols.
        gravity_dir: unit gravity direction ĝ in the base frame (gravity = g ĝ), exact.
    """
    ring = coefficient_ring(tree, s)
    q_gen = tuple(ring(q) if j.kind == "prismatic" else None for q, j in zip(s.q, tree.joints, strict=True))
    with deadline.stage("the body velocities"):
        motions = body_motions(tree, ring, q_gen, tuple(ring(x) for x in s.v), gravity_dir)
    with deadline.stage("the kinetic and potential energies"):
        kinetic, potential = energies(motions, ring, s)
    with deadline.stage("M = ∂²T/∂q̇²"):
        m = mass_matrix(kinetic, ring, s)
    with deadline.stage("C from the Christoffel symbols of M"):
        c = christoffel(m, tree, ring, s)
    with deadline.stage("G = ∂U/∂q"):
        g = gravity_torques(potential, tree, ring, s)
    with deadline.stage("τ and the regressor Y"):
        tau = inverse_dynamics(m, c, g, ring, s)
        columns = [index(ring, p) for p in s.phi]
        y = [[parts[i] for i in columns] for parts in (t.split_linear(columns) for t in tau)]
    return TreeDynamics(tree, ring, s, kinetic, potential, m, c, g, tau, y)


def map_dynamics(dyn: TreeDynamics, f: Callable[[TrigPoly], TrigPoly]) -> TreeDynamics:
    """The same dynamics with ``f`` applied to every entry (numbers or other symbols for the parameters)."""
    return replace(
        dyn,
        kinetic=f(dyn.kinetic),
        potential=f(dyn.potential),
        M=[[f(x) for x in row] for row in dyn.M],
        C=[[f(x) for x in row] for row in dyn.C],
        G=[f(x) for x in dyn.G],
        tau=[f(x) for x in dyn.tau],
        Y=[[f(x) for x in row] for row in dyn.Y],
    )


def skew_defect(dyn: TreeDynamics) -> int:
    """Entries (j ≤ k) of N + Nᵀ, N = Ṁ − 2C, Ṁ = Σ_l ∂M/∂q_l q̇_l, that are not identically 0 (property 2.3).

    Exact: the canonical form of :class:`~ctc.symbolic.trigpoly.TrigPoly` is zero only for the zero function.
    """
    n, ring, s = dyn.tree.n, dyn.ring, dyn.symbols
    v = [ring(x) for x in s.v]

    def n_entry(j: int, k: int) -> TrigPoly:
        m_dot = TrigPoly(ring, n)
        for i in range(n):
            m_dot = m_dot + position_derivative(dyn.M[j][k], dyn.tree, ring, s, i) * v[i]
        return m_dot - dyn.C[j][k] * 2

    return sum(1 for j in range(n) for k in range(j, n) if n_entry(j, k) + n_entry(k, j))


def christoffel_defect(dyn: TreeDynamics) -> int:
    """Triples (i, j < k) with Γ_ijk ≠ Γ_ikj, Γ_ijk = ∂C_ij/∂q̇_k: then C(q, q̇) w ≠ C(q, w) q̇ for some w."""
    n, ring = dyn.tree.n, dyn.ring
    v = [index(ring, x) for x in dyn.symbols.v]
    gamma = [[dyn.C[i][j].split_linear(v) for j in range(n)] for i in range(n)]  # Γ_ij[k]
    return sum(1 for i in range(n) for j in range(n) for k in range(j + 1, n) if gamma[i][j][v[k]] - gamma[i][k][v[j]])
