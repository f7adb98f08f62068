r"""The URDF's kinematic tree as exact data, and the motion of every body frame in it.

:func:`kinematic_tree` reads the robot's URDF (:func:`ctc.urdf.parse.parse_urdf`, independent
of Pinocchio) into a :class:`KinematicTree`: one *body* per moving joint (revolute,
prismatic, continuous — a continuous joint is described by its angle), in Pinocchio's joint
order. Links hanging from a body through fixed joints, or through joints locked at their
reference value, are folded into it: their inertia is moved into the body frame (the
joint's frame, the frame of its child link), and the joints they carry get their origin
composed with the fixed transforms. Numbers become exact rationals (the decimal the file
holds); rotation entries within :data:`SNAP` of 0 or ±1 (the rounding of π/2 in an ``rpy``)
become exactly 0 or ±1 (a larger ``snap`` also cleans a π/2 written with few digits).

:func:`body_motions` then propagates, from the fixed base outwards, for body i with parent λ,
rotation :math:`{}^{i}R_{\lambda}(q_i)` and joint origin :math:`p_i` in the parent frame:

.. math::

    \omega_i = {}^{i}R_{\lambda}\,\omega_\lambda + u_i \dot q_i \ \text{(revolute)},\qquad
    v_i = {}^{i}R_{\lambda}\,(v_\lambda + \omega_\lambda \times p_i) + u_i \dot q_i \ \text{(prismatic)},

    \gamma_i = {}^{i}R_{\lambda}\,\gamma_\lambda,\qquad
    \eta_i = \eta_\lambda + \gamma_\lambda \cdot p_i,

the angular and linear velocity of the body frame's origin in body coordinates [rad/s, m/s],
the unit gravity direction in body coordinates and the displacement of the origin along
gravity [m] (γ = ĝ and η = 0 at the base), all as :class:`~ctc.symbolic.trigpoly.TrigPoly`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import sympy as sp
from sympy.polys.rings import PolyElement, PolyRing

from ctc.exceptions import RobotFileError
from ctc.robot import Robot
from ctc.symbolic.trigpoly import TrigPoly, dot
from ctc.urdf.numbers import rotation
from ctc.urdf.parse import Inertial, child_joints, parse_urdf
from ctc.urdf.tree import check_tree

#: Rotation entries within SNAP of 0, 1 or −1 are taken as exact (cos(π/2) in double precision is 6e-17).
SNAP = 1e-15
#: Names of the ten standard parameters of a body, Pinocchio's order (``Inertia.toDynamicParameters``).
PARAMETER_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

Vec3 = tuple[sp.Expr, sp.Expr, sp.Expr]


@dataclass(frozen=True)
class TreeJoint:
    """A moving joint: body ``index`` hangs from body ``parent`` through it.

    Attributes:
        name: the joint's name in the URDF.
        kind: "revolute" or "prismatic" (a continuous joint is "revolute").
        urdf_kind: the URDF's type ("revolute", "continuous", "prismatic").
        parent: index of the parent body, −1 for the fixed base.
        xyz: origin of the joint frame in the parent body frame [m], 3 exact expressions.
        rot: orientation of the joint frame in the parent body frame, (3, 3) exact.
        axis: unit joint axis in the joint frame, 3 exact numbers.
    """

    name: str
    kind: str
    urdf_kind: str
    parent: int
    xyz: Vec3
    rot: sp.ImmutableMatrix
    axis: Vec3


@dataclass(frozen=True)
class KinematicTree:
    """The bodies of a fixed-base robot, exact, independent of Pinocchio.

    Attributes:
        name: the robot's name.
        joints: the moving joints in Pinocchio's order; body i is the child of joint i.
        inertias: the URDF's standard parameters per body in the body frame, Pinocchio's
            layout [m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about the frame's
            origin [kg, kg m, kg m²], shape (n, 10).
        gravity: the gravity vector in the base frame [m/s²], shape (3,).
    """

    name: str
    joints: tuple[TreeJoint, ...]
    inertias: np.ndarray
    gravity: np.ndarray

    @property
    def n(self) -> int:
        """Number of bodies (= degrees of freedom)."""
        return len(self.joints)

    @property
    def is_exact(self) -> bool:
        """True when every joint rotation and axis is made of 0 and ±1: the kinematics are then exact."""
        return all(x.is_Integer for j in self.joints for x in (*j.rot, *j.axis))

    def with_origin(self, joint: str, xyz: Vec3) -> KinematicTree:
        """The same tree with the origin of ``joint`` replaced (e.g. by a symbolic length)."""
        joints = tuple(replace(j, xyz=tuple(xyz)) if j.name == joint else j for j in self.joints)
        if joints == self.joints and joint not in [j.name for j in self.joints]:
            raise KeyError(f"no moving joint {joint!r} (joints: {', '.join(j.name for j in self.joints)})")
        return replace(self, joints=joints)


@dataclass(frozen=True)
class BodyMotion:
    """The motion of one body frame, in its own coordinates (see the module docstring).

    Attributes:
        omega: angular velocity ω [rad/s], 3 entries linear in the joint velocities.
        velocity: linear velocity of the frame's origin [m/s], 3 entries.
        gravity_dir: unit gravity direction γ = Rᵀ ĝ, 3 entries.
        height: η = ĝ · p, the origin's displacement along gravity [m].
    """

    omega: tuple[TrigPoly, TrigPoly, TrigPoly]
    velocity: tuple[TrigPoly, TrigPoly, TrigPoly]
    gravity_dir: tuple[TrigPoly, TrigPoly, TrigPoly]
    height: TrigPoly


# ---------------------------------------------------------------- exact numbers


def exact(x: float) -> sp.Rational:
    """The decimal a float prints as, exactly (``0.26`` -> 13/50)."""
    return sp.Rational(repr(float(x)))


def exact_rotation(r: np.ndarray, snap: float = SNAP) -> sp.ImmutableMatrix:
    """A rotation matrix with exact entries, those within ``snap`` of 0 or ±1 snapped to them."""
    entries = []
    for x in np.asarray(r, dtype=float).ravel():
        nearest = round(float(x))
        entries.append(sp.Integer(nearest) if abs(x - nearest) <= snap else exact(x))
    return sp.ImmutableMatrix(3, 3, entries)


# ---------------------------------------------------------------- the tree from the URDF


def kinematic_tree(robot: Robot, snap: float = SNAP) -> KinematicTree:
    """The robot's URDF as a :class:`KinematicTree`, bodies in the order of ``robot.model``.

    Args:
        robot: the robot.
        snap: joint-frame rotation entries and axis components within ``snap`` of 0 or ±1
            become exactly that (default :data:`SNAP`, the rounding of π/2 in double precision;
            1e-9 also takes a π/2 written as 1.57079632679 as exact).

    Raises:
        RobotFileError: the robot has no URDF file, has mimic joints (named), or its moving joints are
            not those of the model.
    """
    if robot.urdf_path is None:
        raise RobotFileError(f"robot {robot.name!r} has no URDF file to derive its dynamics from")
    path = Path(robot.urdf_path)
    for follower, leader in robot.mimic_joints.items():
        raise RobotFileError(
            f"joint {follower!r} mimics joint {leader!r}: ctc derive derives trees of independent joints only; "
            f"lock it (--lock {leader} locks both) or load the mimic as a joint of its own ([robot] mimic = false)",
            path=str(path),
            joint=follower,
        )
    urdf = parse_urdf(path.read_bytes(), str(path), lock=frozenset(robot.locked_joints))
    check_tree(urdf)
    order = {name: i for i, name in enumerate(robot.joint_names)}
    locked = _locked_values(robot)
    joints: dict[int, TreeJoint] = {}
    inertias = np.zeros((len(order), 10))
    # (link, its body (−1: the base), the link's frame in the body frame: rotation, position)
    stack: list[tuple[str, int, np.ndarray, np.ndarray]] = [(urdf.root, -1, np.eye(3), np.zeros(3))]
    while stack:
        link, body, rot, pos = stack.pop()
        if body >= 0 and urdf.links[link] is not None:
            inertias[body] += body_parameters(urdf.links[link], rot, pos)  # type: ignore[arg-type]
        for j in child_joints(urdf, link):
            r_j, p_j = rot @ j.rot, pos + rot @ j.xyz  # the joint frame in the body frame
            if j.name in order:
                i = order[j.name]
                kind = "prismatic" if j.kind == "prismatic" else "revolute"
                xyz = tuple(exact(x) for x in p_j)
                axis = tuple(exact(x) for x in _snap(_as_library_axis(j.axis), snap))
                joints[i] = TreeJoint(j.name, kind, j.kind, body, xyz, exact_rotation(r_j, snap), axis)
                stack.append((j.child, i, np.eye(3), np.zeros(3)))
            elif j.kind == "prismatic":
                stack.append((j.child, body, r_j, p_j + r_j @ j.axis * locked.get(j.name, 0.0)))
            else:  # fixed, or a revolute / continuous joint locked at its reference angle
                stack.append((j.child, body, r_j @ rotation(j.axis, locked.get(j.name, 0.0)), p_j))
    missing = sorted(set(order) - {joints[i].name for i in joints}, key=order.__getitem__)
    if missing:
        raise RobotFileError(f"moving joints of the model not found in the URDF: {', '.join(missing)}", path=str(path))
    gravity = np.array(robot.model.gravity.linear, dtype=float)
    return KinematicTree(robot.name, tuple(joints[i] for i in range(len(order))), inertias, gravity)


#: Pinocchio's URDF reader takes an axis within this (relative) distance of a unit axis as that axis
#: (Eigen's ``isApprox`` at double precision) and builds a joint about exactly +x, +y or +z.
LIBRARY_AXIS_PRECISION = 1e-12


def _as_library_axis(axis: np.ndarray) -> np.ndarray:
    """The axis Pinocchio's URDF reader makes of ``axis``: exactly +x, +y or +z when it is that near one.

    (A negative axis is kept as written, as Pinocchio keeps it: a joint about an unaligned axis.)
    """
    u = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    for unit in np.eye(3):
        if np.linalg.norm(u - unit) <= LIBRARY_AXIS_PRECISION:
            return unit.copy()
    return u


def _snap(axis: np.ndarray, snap: float) -> np.ndarray:
    return np.array([round(float(x)) if abs(x - round(float(x))) <= snap else float(x) for x in axis])


def _locked_values(robot: Robot) -> dict[str, float]:
    """Locked joint -> its value [rad or m]: a continuous joint's angle from cos, sin; a mimic's from its leader."""
    if robot.unlocked is None:
        return {}
    full, q_full = robot.unlocked
    values = {}
    for name in robot.locked_joints:
        j = full.joints[full.getJointId(name)]
        if "Mimic" in j.shortname():  # q = multiplier · q_leader + offset; idx_q is the leader's
            mimic = j.extract()
            values[name] = float(mimic.scaling * q_full[j.idx_q] + mimic.offset)
            continue
        q = q_full[j.idx_q : j.idx_q + j.nq]
        values[name] = float(math.atan2(q[1], q[0]) if j.nq == 2 else q[0])
    return values


def body_parameters(inertial: Inertial, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    r"""A link's standard parameters in a body frame where the link frame sits at (rot, pos).

    .. math::

        c = p + R\,c_l,\quad I_o = R_c I_c R_c^\top + m\,(\lVert c\rVert^2 E - c c^\top)

    Returns:
        [m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about the body frame's origin, shape (10,).
    """
    m = inertial.mass
    com = pos + rot @ inertial.com  # (3,)
    r_c = rot @ inertial.rot
    i_o = r_c @ inertial.inertia @ r_c.T + m * (com @ com * np.eye(3) - np.outer(com, com))  # (3, 3)
    return np.array([m, *(m * com), i_o[0, 0], i_o[0, 1], i_o[1, 1], i_o[0, 2], i_o[1, 2], i_o[2, 2]])


# ---------------------------------------------------------------- motion of the body frames


def joint_rotation(joint: TreeJoint, j: int, ring: PolyRing, n: int) -> list[list[TrigPoly]]:
    """Rotation of joint ``j``'s child frame in its joint frame: I + sin q K + (1 − cos q) K² (Rodrigues), 3×3."""
    if joint.kind == "prismatic":
        return [[TrigPoly.constant(ring, n, int(r == c)) for c in range(3)] for r in range(3)]
    x, y, z = (ring.from_expr(a) for a in joint.axis)
    k = [[ring.zero, -z, y], [z, ring.zero, -x], [-y, x, ring.zero]]
    k2 = [[sum((k[r][i] * k[i][c] for i in range(3)), ring.zero) for c in range(3)] for r in range(3)]
    cos, sin = TrigPoly.cos(ring, n, j), TrigPoly.sin(ring, n, j)
    return [
        [TrigPoly.constant(ring, n, int(r == c) + k2[r][c]) + sin * k[r][c] - cos * k2[r][c] for c in range(3)]
        for r in range(3)
    ]


def body_motions(
    tree: KinematicTree,
    ring: PolyRing,
    q: tuple[PolyElement | None, ...],
    v: tuple[PolyElement, ...],
    gravity_dir: Vec3,
) -> list[BodyMotion]:
    """Velocity, gravity direction and height of every body frame (module docstring).

    Args:
        tree: the bodies.
        ring: the coefficient ring; holds the velocities, the prismatic positions and the
            symbols of the tree's lengths.
        q: per joint the ring generator of its position for a prismatic joint, None for a revolute one.
        v: per joint the ring generator of its velocity.
        gravity_dir: the unit gravity direction ĝ in the base frame, exact.

    Returns:
        one :class:`BodyMotion` per body, in the tree's order.
    """
    n = tree.n
    zero = TrigPoly(ring, n)
    base = BodyMotion(
        (zero, zero, zero),
        (zero, zero, zero),
        tuple(TrigPoly.constant(ring, n, ring.from_expr(g)) for g in gravity_dir),  # type: ignore[arg-type]
        zero,
    )
    motions: list[BodyMotion] = []
    for i, joint in enumerate(tree.joints):
        parent = base if joint.parent < 0 else motions[joint.parent]
        r0 = [[ring.from_expr(joint.rot[r, c]) for c in range(3)] for r in range(3)]
        rj = joint_rotation(joint, i, ring, n)
        # ⁱR_λ = R_j(q)ᵀ R0ᵀ: entry (r, c) = Σ_k R_j[k][r] R0[c][k]
        e = [
            [
                dot([rj[k][r] for k in range(3)], [TrigPoly.constant(ring, n, r0[c][k]) for k in range(3)])
                for c in range(3)
            ]
            for r in range(3)
        ]
        p = [ring.from_expr(x) for x in joint.xyz]  # (3,) joint origin in the parent frame
        u = [ring.from_expr(a) for a in joint.axis]
        if joint.kind == "prismatic":
            qi = q[i]
            assert qi is not None
            p = [p[r] + sum((r0[r][k] * u[k] for k in range(3)), ring.zero) * qi for r in range(3)]
        pt = [TrigPoly.constant(ring, n, x) for x in p]
        w_l, v_l = parent.omega, parent.velocity
        w_cross_p = _cross(w_l, pt)
        omega = [dot(e[r], w_l) for r in range(3)]
        velocity = [dot(e[r], [v_l[k] + w_cross_p[k] for k in range(3)]) for r in range(3)]
        rates = omega if joint.kind == "revolute" else velocity
        for r in range(3):
            if u[r]:
                rates[r] = rates[r] + TrigPoly.constant(ring, n, u[r] * v[i])
        gamma = tuple(dot(e[r], parent.gravity_dir) for r in range(3))
        height = parent.height + dot(parent.gravity_dir, pt)
        motions.append(BodyMotion(tuple(omega), tuple(velocity), gamma, height))  # type: ignore[arg-type]
    return motions


def _cross(a: tuple[TrigPoly, ...] | list[TrigPoly], b: list[TrigPoly]) -> list[TrigPoly]:
    """The cross product a × b of two 3-vectors."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
