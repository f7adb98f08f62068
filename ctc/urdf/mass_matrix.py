r"""The URDF's own joint-space inertia matrix M(q), and the refusal of a singular one.

M(q) is built from the file with our own kinematics, independent of Pinocchio: the
links are welded into bodies (:func:`ctc.urdf.bodies.fold`), and eq. (1)'s
M = Σ Jᵀ diag(I, m 1) J over bodies is summed the composite-rigid-body way. With
I_k^c the spatial inertia of body k and everything it carries (6 × 6, root frame, about
the root origin, motion as (ω, v₀)) and s_k the spatial axis of its joint
(s = (a, p × a) for a revolute joint of axis a through p, (0, a) for a prismatic one),

.. math::

    M_{d(i)\,d(k)} \mathrel{+}= f_i f_k\, s_i^T I_k^c s_k
    \quad \text{for every joint } i \text{ on the path from the root to } k,

d(k) being the degree of freedom that moves joint k and f_k its factor (1, or a mimic
joint's multiplier). The cost is linear in the links (the welding) plus O(Σ depth) in
the movable joints, and an eigenvalue decomposition O(nv³) per configuration; M(q)
is built at q = 0 and at three seeded random configurations (see
:mod:`ctc.urdf.validation` for what is refused).
"""

from __future__ import annotations

import math

import numpy as np

from ctc.exceptions import RobotFileError
from ctc.urdf.bodies import Body, fold
from ctc.urdf.numbers import rotation
from ctc.urdf.parse import Urdf, file_error, movable_joints

#: M(q) counts as singular when λ_min(M) ≤ MASS_MATRIX_RTOL · λ_max(M).
MASS_MATRIX_RTOL = 1e-12
#: A joint's own M(q) entry counts as structurally zero below this fraction of the trace of what it carries.
_STRUCTURAL_RTOL = 1e-9


def _columns(urdf: Urdf) -> dict[str, tuple[int, float, float]]:
    """Joint name -> (degree of freedom, factor, offset) for each joint with a column: the DoFs and their mimics."""
    index = {j.name: (k, 1.0, 0.0) for k, j in enumerate(movable_joints(urdf))}
    for j in urdf.joints:
        if j.mimic is not None and j.name not in urdf.lock and j.mimic.joint in index:
            index[j.name] = (index[j.mimic.joint][0], j.mimic.multiplier, j.mimic.offset)
    return index


def _skew(x: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def _spatial_inertia(body: Body, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The body's spatial inertia about the root origin in the root frame, (6, 6), motion as (ω, v₀)."""
    m = body.mass
    h_r = rot @ body.first  # first moment about the body origin, root axes
    i_o = rot @ body.inertia @ rot.T  # about the body origin
    i_o = i_o + m * (pos @ pos * np.eye(3) - np.outer(pos, pos)) + 2 * (pos @ h_r) * np.eye(3)
    i_o = i_o - np.outer(pos, h_r) - np.outer(h_r, pos)  # now about the root origin
    h = m * pos + h_r
    out = np.empty((6, 6))
    out[:3, :3], out[:3, 3:], out[3:, :3], out[3:, 3:] = i_o, _skew(h), _skew(h).T, m * np.eye(3)
    return out


class _Crba:
    """Axes, composite inertias and ancestors of the bodies at one configuration (see the module docstring)."""

    def __init__(self, urdf: Urdf, bodies: list[Body], q: dict[str, float]) -> None:
        cols = _columns(urdf)
        dof_names = [j.name for j in movable_joints(urdf)]
        nb = len(bodies)
        self.nv = len(dof_names)
        self.s, self.point = np.zeros((nb, 6)), np.zeros((nb, 3))
        self.factor, self.dof = np.zeros(nb), np.zeros(nb, dtype=int)
        self.composite = np.zeros((nb, 6, 6))
        self.ancestors: list[np.ndarray] = [np.zeros(0, dtype=int)] * nb
        rots, poss = [np.eye(3)] * nb, [np.zeros(3)] * nb
        for k in range(1, nb):
            body, par = bodies[k], bodies[k].parent
            joint = body.joint
            assert joint is not None  # only the root body has none
            d, f, offset = cols[joint.name]
            q_k = f * q[dof_names[d]] + offset
            r_j, p_j = rots[par] @ body.rot, poss[par] + rots[par] @ body.xyz
            a = r_j @ joint.axis  # (3,) joint axis in the root frame
            if joint.kind == "prismatic":
                self.s[k, 3:] = a
                rots[k], poss[k] = r_j, p_j + a * q_k
            else:
                self.s[k, :3], self.s[k, 3:] = a, np.cross(p_j, a)
                rots[k], poss[k] = r_j @ rotation(joint.axis, q_k), p_j
            self.point[k], self.factor[k], self.dof[k] = p_j, f, d
            self.composite[k] = _spatial_inertia(body, rots[k], poss[k])
            self.ancestors[k] = np.append(self.ancestors[par], k)
        for k in range(nb - 1, 1, -1):
            if bodies[k].parent > 0:
                self.composite[bodies[k].parent] += self.composite[k]

    def matrix(self) -> np.ndarray:
        """M(q), shape (nv, nv)."""
        m_q = np.zeros((self.nv, self.nv))
        for k in range(1, len(self.s)):
            anc = self.ancestors[k]  # (depth,) bodies from the root's child to k
            vals = (self.s[anc] @ (self.composite[k] @ self.s[k])) * self.factor[anc] * self.factor[k]
            np.add.at(m_q, (self.dof[anc], self.dof[k]), vals)
            np.add.at(m_q, (self.dof[k], self.dof[anc[:-1]]), vals[:-1])
        return m_q


def mass_matrix(urdf: Urdf, q: dict[str, float]) -> np.ndarray:
    """Joint-space inertia matrix M(q), shape (nv, nv), rows in the order of :func:`movable_joints`.

    Args:
        urdf: a document that passed :func:`ctc.urdf.tree.check_tree`; locked joints count as fixed.
        q: joint name -> position [rad or m], for each joint of :func:`movable_joints`.
    """
    return _Crba(urdf, fold(urdf, urdf.lock), q).matrix()


def configurations(urdf: Urdf) -> list[dict[str, float]]:
    """The configurations tried: q = 0 and three seeded random ones.

    Angles are drawn in [-π, π] and displacements in [-0.5, 0.5] m whatever the limits:
    an analytic function of q that vanishes on a set of positive measure vanishes
    everywhere, so points outside the limits decide "singular everywhere" as well.
    """
    rng = np.random.default_rng(7)
    movable = movable_joints(urdf)
    samples = [{j.name: 0.0 for j in movable}]
    for _ in range(3):
        samples.append(
            {
                j.name: float(rng.uniform(-0.5, 0.5) if j.kind == "prismatic" else rng.uniform(-math.pi, math.pi))
                for j in movable
            }
        )
    return samples


def _is_singular(m_q: np.ndarray) -> bool:
    values = np.linalg.eigvalsh(m_q)
    return bool(values[0] <= MASS_MATRIX_RTOL * max(values[-1], 0.0))


def check_mass_matrix(urdf: Urdf) -> list[str]:
    """Refuse a singular M(q) (see :mod:`ctc.urdf.validation`); warn when singular at q = 0 only.

    The samples are tried in order and the first regular one after q = 0 ends the search
    (usually two eigenvalue problems, four only for an M(q) singular everywhere).
    """
    singular = []
    with np.errstate(all="ignore"):  # overflow is refused below
        bodies = fold(urdf, urdf.lock)
        _refuse_massless_joints(urdf, bodies)
        for q in configurations(urdf):
            m_q = _Crba(urdf, bodies, q).matrix()
            if not np.all(np.isfinite(m_q)):
                raise file_error(urdf, "masses, inertias or lengths too large: M(q) overflows")
            singular.append(_is_singular(m_q))
            if len(singular) > 1 and not singular[-1]:
                break  # not singular everywhere: the other samples cannot change the verdict
    if all(singular):
        raise _singular_everywhere(urdf, bodies, q)
    if singular[0]:
        return [f"{urdf.source}: M(q) is singular at q = 0 (but not everywhere): avoid starting there"]
    return []


def _refuse_massless_joints(urdf: Urdf, bodies: list[Body]) -> None:
    """Name the first degree of freedom whose joints (with their mimics) carry no mass and no inertia."""
    carries = [b.mass > 0 or bool(np.any(b.inertia)) for b in bodies]
    for k in range(len(bodies) - 1, 0, -1):
        carries[bodies[k].parent] |= carries[k]
    cols = _columns(urdf)
    moving = {cols[b.joint.name][0] for b, c in zip(bodies, carries, strict=True) if c and b.joint is not None}
    for d, j in enumerate(movable_joints(urdf)):
        if d not in moving:
            raise file_error(
                urdf,
                f"joint {j.name!r} moves no mass: no link after it has mass or inertia, so M(q) is singular "
                "(give those links an <inertial>, or lock the joint)",
                joint=j.name,
            )


def _singular_everywhere(urdf: Urdf, bodies: list[Body], q: dict[str, float]) -> RobotFileError:
    """The error for an M(q) singular at every configuration tried (the last one is ``q``), naming the joints."""
    crba = _Crba(urdf, bodies, q)
    m_q = crba.matrix()
    values, vectors = np.linalg.eigh(m_q)
    null = np.abs(vectors[:, 0])
    movable = movable_joints(urdf)
    involved = [movable[k].name for k in np.flatnonzero(null > 0.1 * null.max())]
    if len(involved) > 1:
        message = (
            f"M(q) is singular at every configuration tried: joints {', '.join(involved)} "
            "move no inertia independently (e.g. coaxial joints)"
        )
        return file_error(urdf, message, joint=involved[0])
    d = int(np.argmax(null))
    joint = movable[d]
    k = int(np.flatnonzero(crba.dof == d)[0])  # the body of the joint itself (bodies: parents first)
    own, carried = float(m_q[d, d]), _carried(crba, k, joint.kind)
    unit = "kg" if joint.kind == "prismatic" else "kg m²"
    if own <= _STRUCTURAL_RTOL * carried:
        message = (
            f"joint {joint.name!r}: the links it moves have mass but no inertia about its axis "
            "(e.g. point masses on the axis), so M(q) is singular at every configuration tried"
        )
    else:
        message = (
            f"joint {joint.name!r}: what it moves ({crba.composite[k][3, 3]:.3g} kg in all) gives it only "
            f"{own:.3g} {unit} of M(q), {own / values[-1]:.2g} of M's largest eigenvalue {values[-1]:.3g}: "
            f"below {MASS_MATRIX_RTOL:g}, M(q) is numerically singular (a placeholder mass? give the links their "
            "real <inertial>, or lock the joint)"
        )
    return file_error(urdf, message, joint=joint.name)


def _carried(crba: _Crba, k: int, kind: str) -> float:
    """Size of what joint k carries: the mass (prismatic), or the trace of the inertia about the axis point."""
    ic = crba.composite[k]
    m, h, i_o, p = ic[3, 3], np.array([ic[2, 4], ic[0, 5], ic[1, 3]]), ic[:3, :3], crba.point[k]
    if kind == "prismatic":
        return float(m)
    h_p = h - m * p  # first moment about p
    i_p = (
        i_o - m * (p @ p * np.eye(3) - np.outer(p, p)) - 2 * (p @ h_p) * np.eye(3) + np.outer(p, h_p) + np.outer(h_p, p)
    )
    return float(np.trace(i_p))
