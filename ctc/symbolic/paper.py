r"""The paper's arm in Table 1's symbols, and the paper's Sec. 4 equations in sympy.

``robots/two_link.urdf`` holds Table 1's numbers. To derive the paper's equations rather
than numbers, :func:`paper_tree` puts the symbol l1 at the origin of joint 2 (the URDF's
z = −0.26) and :func:`paper_substitution` writes each body's standard parameters in
Table 1's symbols (the URDF's conventions, ``ctc.two_link.urdf``: centre of mass at
z = −lc_i, inertia about it Ixx = Iyy = I_i, Izz = I_i/10):

.. math::

    m = m_i,\quad h = (0, 0, -m_i l_{ci}),\quad
    I_o = \operatorname{diag}(I_i + m_i l_{ci}^2,\; I_i + m_i l_{ci}^2,\; I_i/10).

:func:`paper_equations` is Sec. 4 as printed, with errata 2 applied (``sin q2`` where the
listing has ``sin((2))``); the derived M, C, G equal it identically.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ctc.exceptions import InvalidConfig
from ctc.symbolic.kinematics import KinematicTree
from ctc.two_link.params import PAPER_GRAVITY, TABLE1, TwoLinkParams

#: Table 1's symbols that the equations use (l2 does not enter M, C, G), then gravity.
L1, LC1, LC2, M1, M2, I1, I2, G = sp.symbols("l1 lc1 lc2 m1 m2 I1 I2 g")
PAPER_SYMBOLS = (L1, LC1, LC2, M1, M2, I1, I2, G)
#: The symbols that multiply the inertial terms: the paper's equations are grouped by them.
PAPER_INERTIAL = (M1, M2, I1, I2)
#: Tolerance of the check that the URDF holds Table 1's numbers in the paper's layout [SI].
LAYOUT_TOL = 1e-12


def paper_values(p: TwoLinkParams = TABLE1, g: float = PAPER_GRAVITY) -> tuple[float, ...]:
    """The numbers of :data:`PAPER_SYMBOLS` (Table 1 and the listing's g = 9.8 m/s²)."""
    return (p.l1, p.lc1, p.lc2, p.m1, p.m2, p.I1, p.I2, g)


def paper_standard_parameters(phi: tuple[sp.Symbol, ...]) -> dict[sp.Symbol, sp.Expr]:
    """The 20 standard parameters of the two bodies in Table 1's symbols (module docstring)."""
    out: dict[sp.Symbol, sp.Expr] = {}
    for body, (m, lc, inertia) in enumerate(((M1, LC1, I1), (M2, LC2, I2))):
        values = (m, 0, 0, -m * lc, inertia + m * lc**2, 0, inertia + m * lc**2, 0, 0, inertia / 10)
        out.update(zip(phi[10 * body : 10 * body + 10], (sp.sympify(x) for x in values), strict=True))
    return out


def paper_tree(tree: KinematicTree, p: TwoLinkParams = TABLE1, g: float = PAPER_GRAVITY) -> KinematicTree:
    """The two-link tree with joint 2's origin at (0, 0, −l1), after checking the URDF is Table 1's arm.

    Raises:
        InvalidConfig: the tree is not two revolute joints about y with joint 2 at
            (0, 0, −l1), or its inertias or gravity are not Table 1's in the paper's layout.
    """
    joints = tree.joints
    phi = sp.symbols("p0:20")
    expected = paper_standard_parameters(phi)
    numbers = dict(zip(PAPER_SYMBOLS, paper_values(p, g), strict=True))
    inertias = np.array([float(expected[s].subs(numbers)) for s in phi]).reshape(2, 10)
    layout_ok = (
        len(joints) == 2
        and all(j.kind == "revolute" and tuple(j.axis) == (0, 1, 0) and j.rot == sp.eye(3) for j in joints)
        and tuple(joints[0].xyz) == (0, 0, 0)
        and joints[1].parent == 0
        and np.allclose(np.array(joints[1].xyz, dtype=float), [0.0, 0.0, -p.l1], rtol=0, atol=LAYOUT_TOL)
        and np.allclose(tree.inertias, inertias, rtol=0, atol=LAYOUT_TOL)
        and np.allclose(tree.gravity, [0.0, 0.0, -g], rtol=0, atol=LAYOUT_TOL)
    )
    if not layout_ok:
        raise InvalidConfig(
            "symbols",
            "'paper' needs the paper's arm as robots/two_link.urdf builds it from Table 1 (two revolute joints "
            "about y, joint 2 at z = −l1, centres of mass at z = −lc_i, Iyy = I_i, g = 9.8 m/s² along −z)",
            valid=("standard",),
        )
    return tree.with_origin(joints[1].name, (sp.Integer(0), sp.Integer(0), -L1))


def paper_equations(
    q: tuple[sp.Symbol, ...], v: tuple[sp.Symbol, ...]
) -> tuple[sp.ImmutableMatrix, sp.ImmutableMatrix, sp.ImmutableMatrix]:
    """M, C, G of the paper's Sec. 4 as printed, errata 2 applied (sin q2 in C12).

    Args:
        q: the symbols of q1, q2 [rad].
        v: the symbols of q̇1, q̇2 [rad/s].

    Returns:
        M (2, 2) [kg m²], C (2, 2) [kg m²/s], G (2, 1) [N m].
    """
    q1, q2 = q
    v1, v2 = v
    m11 = M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * sp.cos(q2)) + I1 + I2
    m12 = M2 * (LC2**2 + L1 * LC2 * sp.cos(q2)) + I2
    m22 = M2 * LC2**2 + I2
    h = M2 * L1 * LC2 * sp.sin(q2)
    g1 = (M1 * LC1 + M2 * L1) * G * sp.sin(q1) + M2 * LC2 * G * sp.sin(q1 + q2)
    g2 = M2 * LC2 * G * sp.sin(q1 + q2)
    return (
        sp.ImmutableMatrix([[m11, m12], [m12, m22]]),
        sp.ImmutableMatrix([[-h * v2, -h * (v1 + v2)], [h * v1, 0]]),
        sp.ImmutableMatrix([g1, g2]),
    )
