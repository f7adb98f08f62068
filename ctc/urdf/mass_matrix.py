"""The URDF's own joint-space inertia matrix M(q), and the refusal of a singular one.

M(q) is built from the file with our own kinematics (eq. (1)'s M as Σ Jᵀ diag(m I, I_c) J
over links, see :func:`mass_matrix`), independent of Pinocchio, at q = 0 and at three
seeded random configurations (see :mod:`ctc.urdf.validation` for what is refused).
"""

from __future__ import annotations

import math

import numpy as np

from ctc.exceptions import RobotFileError
from ctc.urdf.parse import Inertial, Urdf, child_joints, file_error, links_below, movable_joints, rotation

#: M(q) counts as singular when λ_min(M) ≤ MASS_MATRIX_RTOL · λ_max(M).
MASS_MATRIX_RTOL = 1e-12

# A column of a link's Jacobians: (dof index, joint kind, axis, point on the axis), all in the root frame.
_Column = tuple[int, str, np.ndarray, np.ndarray]


def mass_matrix(urdf: Urdf, q: dict[str, float]) -> np.ndarray:
    """Joint-space inertia matrix M(q), shape (nv, nv), joints in file order of :func:`movable_joints`.

    M = Σ_links m Jᵥᵀ Jᵥ + J_ωᵀ I_c J_ω, with Jᵥ the linear Jacobian of the link's COM
    and J_ω its angular Jacobian, both in the root frame; q: joint name -> [rad or m].
    """
    index = {j.name: k for k, j in enumerate(movable_joints(urdf))}
    m_q = np.zeros((len(index), len(index)))
    # (link, rotation, position, columns), all in the root frame
    stack: list[tuple[str, np.ndarray, np.ndarray, list[_Column]]] = [(urdf.root, np.eye(3), np.zeros(3), [])]
    while stack:
        link, rot, pos, cols = stack.pop()
        inertial = urdf.links[link]
        if inertial is not None and cols:
            m_q += _link_mass_matrix(inertial, rot, pos, cols, len(index))
        for j in child_joints(urdf, link):
            r_j, p_j = rot @ j.rot, pos + rot @ j.xyz
            if j.name not in index:
                stack.append((j.child, r_j, p_j, cols))
                continue
            a = r_j @ j.axis  # (3,) joint axis in the root frame
            col = (index[j.name], j.kind, a, p_j)
            if j.kind == "prismatic":
                stack.append((j.child, r_j, p_j + a * q[j.name], [*cols, col]))
            else:
                stack.append((j.child, r_j @ rotation(j.axis, q[j.name]), p_j, [*cols, col]))
    return m_q


def _link_mass_matrix(inertial: Inertial, rot: np.ndarray, pos: np.ndarray, cols: list[_Column], nv: int) -> np.ndarray:
    """One link's m Jᵥᵀ Jᵥ + J_ωᵀ I_c J_ω, shape (nv, nv); ``rot``, ``pos``: its frame in the root frame."""
    com = pos + rot @ inertial.com  # (3,)
    r_c = rot @ inertial.rot
    i_c = r_c @ inertial.inertia @ r_c.T  # (3, 3) about the COM, root frame
    j_v, j_w = np.zeros((3, nv)), np.zeros((3, nv))
    for k, kind, axis, point in cols:
        if kind == "prismatic":
            j_v[:, k] = axis
        else:
            j_w[:, k] = axis
            j_v[:, k] = np.cross(axis, com - point)
    return inertial.mass * (j_v.T @ j_v) + j_w.T @ i_c @ j_w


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


def _is_singular(m_q: np.ndarray) -> tuple[bool, np.ndarray]:
    values, vectors = np.linalg.eigh(m_q)
    return bool(values[0] <= MASS_MATRIX_RTOL * max(values[-1], 0.0)), vectors[:, 0]


def _spectra(urdf: Urdf) -> list[tuple[bool, np.ndarray]]:
    out = []
    with np.errstate(all="ignore"):
        for q in configurations(urdf):
            m_q = mass_matrix(urdf, q)
            if not np.all(np.isfinite(m_q)):
                raise file_error(urdf, "masses, inertias or lengths too large: M(q) overflows")
            out.append(_is_singular(m_q))
    return out


def check_mass_matrix(urdf: Urdf) -> list[str]:
    """Refuse a singular M(q) (see :mod:`ctc.urdf.validation`); warn when singular at q = 0 only."""
    for j in movable_joints(urdf):
        carried = [urdf.links[name] for name in links_below(urdf, j.child)]
        if not any(c is not None and (c.mass > 0 or np.any(c.inertia)) for c in carried):
            raise file_error(
                urdf,
                f"joint {j.name!r} moves no mass: no link after it has mass or inertia, so M(q) is singular "
                "(give those links an <inertial>, or lock the joint)",
                joint=j.name,
            )
    spectra = _spectra(urdf)
    if all(singular for singular, _ in spectra):
        raise _singular_everywhere(urdf, null_vector=spectra[-1][1])
    if spectra[0][0]:
        return [f"{urdf.source}: M(q) is singular at q = 0 (but not everywhere): avoid starting there"]
    return []


def _singular_everywhere(urdf: Urdf, null_vector: np.ndarray) -> RobotFileError:
    """The error for an M(q) singular at every configuration tried, naming the joints of its null vector."""
    null = np.abs(null_vector)
    movable = movable_joints(urdf)
    involved = [movable[k].name for k in np.flatnonzero(null > 0.1 * null.max())]
    if len(involved) == 1 and movable[int(np.argmax(null))].kind != "prismatic":
        message = (
            f"joint {involved[0]!r}: the links it moves have mass but no inertia about its axis "
            "(e.g. point masses on the axis), so M(q) is singular at every configuration tried"
        )
    else:
        message = (
            f"M(q) is singular at every configuration tried: joints {', '.join(involved)} "
            "move no inertia independently (e.g. coaxial joints)"
        )
    return file_error(urdf, message, joint=involved[0])
