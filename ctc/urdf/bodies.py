"""The URDF's links welded into rigid bodies, one per movable joint, as Pinocchio folds them.

Links joined by fixed joints move as one body. :func:`fold` walks the tree once (no
recursion, linear in the links) and gives each movable joint its body: the links it
moves up to the next movable joints, their total mass, first moment and rotational
inertia about the joint frame, and the joint frame's placement in its parent body.
Pinocchio builds the same sums (``model.inertias[i]``, ``model.jointPlacements[i]``),
which :mod:`ctc.urdf.agreement` compares, and :mod:`ctc.urdf.mass_matrix` builds M(q)
from the bodies alone.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np

from ctc.urdf.numbers import EYE3 as _EYE
from ctc.urdf.parse import Joint, Urdf, child_joints


@dataclass
class Body:
    """Links that move together, and their inertia in the body frame (the frame of the joint moving them).

    Attributes:
        joint: the movable joint moving the body (None for the root body).
        parent: index of the parent body in :func:`fold`'s list (-1 for the root body).
        links: the links welded into it, the joint's child link first.
        rot: (3, 3) joint frame in the parent body's frame (origins of the fixed joints between composed).
        xyz: (3,) [m] joint frame origin in the parent body's frame.
        mass: total mass [kg].
        first: (3,) first moment Σ m c [kg m] in the body frame.
        inertia: (3, 3) rotational inertia about the body frame origin, in the body frame [kg m²].
        scale: (3,) magnitudes Σ m, Σ m |c|, Σ (‖I_c‖ + m |c|²) of the parts, for rounding tolerances.
    """

    joint: Joint | None
    parent: int
    links: list[str]
    rot: np.ndarray
    xyz: np.ndarray
    mass: float = 0.0
    first: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    scale: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def add(self, urdf: Urdf, link: str, rot: np.ndarray, xyz: np.ndarray) -> None:
        """Add ``link``'s inertial, the link frame being (``rot``, ``xyz``) in the body frame."""
        self.links.append(link)
        inertial = urdf.links[link]
        if inertial is None:
            return
        m = inertial.mass
        com = xyz + rot @ inertial.com  # (3,) body frame
        r_c = rot @ inertial.rot
        i_c = r_c @ inertial.inertia @ r_c.T  # (3, 3) about the COM, body frame
        c2 = float(com @ com)
        self.mass += m
        self.first += m * com
        self.inertia += i_c + m * (c2 * _EYE - np.outer(com, com))  # parallel axis
        self.scale += (abs(m), abs(m) * math.hypot(*com), float(abs(i_c).max()) + abs(m) * c2)  # hypot: no underflow


def fold(urdf: Urdf, rigid: Collection[str] = ()) -> list[Body]:
    """The bodies of the tree, parents before children; body 0 is the root's.

    Args:
        urdf: a document that passed :func:`ctc.urdf.tree.check_tree`.
        rigid: movable joints to treat as fixed as well (locked ones); fixed joints always are.
    """
    bodies = [Body(None, -1, [], np.eye(3), np.zeros(3))]
    bodies[0].add(urdf, urdf.root, np.eye(3), np.zeros(3))
    # (link, its body, its frame in the body frame)
    stack: list[tuple[str, int, np.ndarray, np.ndarray]] = [(urdf.root, 0, np.eye(3), np.zeros(3))]
    while stack:
        link, b, rot, xyz = stack.pop()
        for j in child_joints(urdf, link):
            r_j, p_j = rot @ j.rot, xyz + rot @ j.xyz  # joint frame in body b
            if j.kind == "fixed" or j.name in rigid:
                bodies[b].add(urdf, j.child, r_j, p_j)
                stack.append((j.child, b, r_j, p_j))
            else:
                bodies.append(Body(j, b, [], r_j, p_j))
                bodies[-1].add(urdf, j.child, np.eye(3), np.zeros(3))
                stack.append((j.child, len(bodies) - 1, np.eye(3), np.zeros(3)))
    return bodies


def root_welded(urdf: Urdf) -> list[str]:
    """The root link and the links joined to it by fixed joints only: they never move."""
    links, stack = [urdf.root], [urdf.root]
    while stack:
        for j in child_joints(urdf, stack.pop()):
            if j.kind == "fixed":
                links.append(j.child)
                stack.append(j.child)
    return links
