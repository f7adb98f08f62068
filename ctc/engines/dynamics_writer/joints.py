"""The joints as the C writer sees them: kind, axis, placement in the parent from q, and the body's constants.

Conventions are Pinocchio's: a joint's placement in its parent joint's frame is
``liMi = jointPlacements[i] · M_J(q)``, M_J the joint's own motion (a rotation about its axis, or a
translation along it); spatial motion is (linear, angular) in the joint frame. One sin and one cos
of each revolute joint's angle are written per function (gcc makes them one ``sincos`` call); a
continuous joint's (cos θ, sin θ) is used as given, as Pinocchio does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ctc.engines.dynamics_writer.algebra import Code, Mat, Scalar, Vec, add, consts, dot, matvec, mul, neg, sub, vadd

__all__ = ["KINDS", "SNAP", "Joint", "JointKind", "joint_kind", "joints"]

#: Pinocchio's joint models the generator writes (``shortname()`` without "JointModel"), by kind:
#: "R" revolute (nq = 1), "C" continuous (revolute unbounded, nq = 2), "P" prismatic.
KINDS = {
    **dict.fromkeys(("RX", "RY", "RZ", "RevoluteUnaligned"), "R"),
    **dict.fromkeys(("RUBX", "RUBY", "RUBZ", "RevoluteUnboundedUnaligned"), "C"),
    **dict.fromkeys(("PX", "PY", "PZ", "PrismaticUnaligned"), "P"),
}


@dataclass(frozen=True)
class JointKind:
    """What the generator needs of a joint: its kind and its unit axis.

    Attributes:
        kind: "R" (revolute), "C" (continuous: q = (cos θ, sin θ)) or "P" (prismatic).
        axis: the joint axis in the joint frame, shape (3,) (Pinocchio's motion subspace S).
    """

    kind: str
    axis: np.ndarray


def joint_kind(model: pin.Model, i: int) -> JointKind | None:
    """The kind and axis of joint ``i`` (1 … njoints − 1), or None for a joint the generator does not write."""
    joint = model.joints[i]
    kind = KINDS.get(joint.shortname().removeprefix("JointModel"))
    if kind is None:
        return None
    data = joint.createData()
    joint.calc(data, pin.neutral(model))
    s = np.asarray(data.S, dtype=float).reshape(6)  # (linear, angular)
    return JointKind(kind, s[3:].copy() if kind in "RC" else s[:3].copy())


@dataclass
class Joint:
    """One joint of the tree, its placement from q written as C, and its body's constants.

    Attributes:
        name: the joint's name in the model.
        parent: the parent's index in the list of joints (−1: the base).
        kind: "R" (revolute or continuous) or "P" (prismatic).
        axis: the unit axis S in the joint frame, shape (3,).
        iv: its entry of v, a, τ, u, q̈.
        rotation: liMi's rotation, 3×3 (q-dependent).
        translation: liMi's translation [m], shape (3,).
        own_rotation: M_J's rotation, 3×3 (revolute; None for a prismatic joint).
        own_translation: M_J's translation [m], shape (3,) (prismatic; None for a revolute joint).
        placement_rotation: jointPlacements[i]'s rotation, 3×3 constants.
        placement_translation: jointPlacements[i]'s translation [m], shape (3,) constants.
        mass: the body's mass [kg].
        lever: its centre of mass in the joint frame [m], shape (3,).
        inertia: its rotational inertia about the centre of mass [kg m²], 3×3.
        armature: the joint's armature [kg m² | kg].
    """

    name: str
    parent: int
    kind: str
    axis: Vec
    iv: int
    rotation: Mat
    translation: Vec
    own_rotation: Mat | None
    own_translation: Vec | None
    placement_rotation: Mat
    placement_translation: Vec
    mass: float
    lever: Vec
    inertia: Mat
    armature: float


#: A placement's rotation entry this close to 0, 1 or −1 is written as that number when ``snap`` (see :func:`joints`).
SNAP = 1e-15


def _snapped(rotation: np.ndarray) -> Mat:
    r = np.asarray(rotation, dtype=float)
    nearest = np.round(r)
    return [consts(row) for row in np.where(np.abs(r - nearest) <= SNAP, nearest, r)]


def joints(model: pin.Model, code: Code, *, snap: bool = False) -> list[Joint]:
    """Every joint's placement liMi in its parent from q (written into ``code``), with the joint's constants.

    ``snap``: write each entry of a placement's rotation within :data:`SNAP` of 0, 1 or −1 as that number
    (a URDF's rpy of ±π/2 leaves entries of 2.2e-16 where the rotation has zeros: folded, the rotation
    costs no operation); the results change by about that much relative, 1e-16.
    """
    out: list[Joint] = []
    for i in range(1, model.njoints):
        jk = joint_kind(model, i)
        assert jk is not None  # checked by c_source
        iq, iv = model.joints[i].idx_q, model.joints[i].idx_v
        place = model.jointPlacements[i]
        rp: Mat = _snapped(place.rotation) if snap else [consts(row) for row in place.rotation]
        tp = consts(place.translation)
        own_rotation: Mat | None = None
        own_translation: Vec | None = None
        rotation: Mat
        if jk.kind == "P":
            rotation = rp
            own_translation = [mul(float(u), f"q[{iq}]") for u in jk.axis]
            translation = code.vec(vadd(tp, matvec(rp, own_translation)))
        else:
            c: Scalar = f"q[{iq}]"  # a continuous joint's (cos, sin)
            s: Scalar = f"q[{iq + 1}]"
            if jk.kind == "R":
                c, s = code.let(f"cos(q[{iq}])"), code.let(f"sin(q[{iq}])")
            own_rotation = axis_rotation(jk.axis, c, s, code)
            rotation = [
                code.vec([dot(rp[r], [own_rotation[m][col] for m in range(3)]) for col in range(3)]) for r in range(3)
            ]
            translation = tp
        inertia = model.inertias[i]
        out.append(
            Joint(model.names[i], model.parents[i] - 1, "P" if jk.kind == "P" else "R", consts(jk.axis), iv,
                  rotation, translation, own_rotation, own_translation, rp, tp, float(inertia.mass),
                  consts(inertia.lever), [consts(row) for row in inertia.inertia], float(model.armature[iv]))
        )  # fmt: skip
    return out


def axis_rotation(axis: np.ndarray, c: Scalar, s: Scalar, code: Code) -> Mat:
    """The rotation by the joint angle about a unit axis: exact c/s patterns for x, y, z, else Rodrigues."""
    for k in range(3):
        if axis[k] == 1.0 and np.count_nonzero(axis) == 1:
            i, j = (k + 1) % 3, (k + 2) % 3
            r: Mat = [[0.0] * 3 for _ in range(3)]
            r[k][k], r[i][i], r[j][j], r[i][j], r[j][i] = 1.0, c, c, neg(s), s
            return r
    omc = code.let(sub(1.0, c))
    u = [float(x) for x in axis]
    skew = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]]
    outer = [[u[a] * u[b] for b in range(3)] for a in range(3)]
    return [[add(c if a == b else 0.0, mul(s, skew[a][b]), mul(omc, outer[a][b])) for b in range(3)] for a in range(3)]
