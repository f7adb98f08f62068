"""Serial chains as URDF text shared by the tests: random ones (a hypothesis strategy) and a plain one.

``from strategies import random_chain_urdf`` works from any test module (pytest puts
``tests/`` on ``sys.path``).
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

_BOUNDED = {"allow_nan": False, "allow_infinity": False}


def _unit_vector(draw) -> np.ndarray:
    """A unit 3-vector from two angles (no rejection)."""
    theta = draw(st.floats(0.0, np.pi, **_BOUNDED))
    phi = draw(st.floats(-np.pi, np.pi, **_BOUNDED))
    return np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])


def _rotation(draw) -> np.ndarray:
    """A rotation matrix from a random axis and angle (Rodrigues)."""
    axis = _unit_vector(draw)
    angle = draw(st.floats(-np.pi, np.pi, **_BOUNDED))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _inertia(draw, mass: float) -> np.ndarray:
    """A physically valid rotational inertia about the centre of mass [kg m²], shape (3, 3).

    Built from the second moments (a, b, c) > 0 of a mass distribution along its principal
    axes, Ixx = m (b + c) etc., so the principal moments are positive and obey the triangle
    inequality; then rotated by a random R.
    """
    a, b, c = (draw(st.floats(1e-3, 0.05, **_BOUNDED)) for _ in range(3))
    principal = mass * np.array([b + c, a + c, a + b])
    r = _rotation(draw)
    inertia = r @ np.diag(principal) @ r.T
    return (inertia + inertia.T) / 2


def _vec(v: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in v)


@st.composite
def random_chain_urdf(
    draw,
    min_joints: int = 1,
    max_joints: int = 7,
    joint_types: tuple[str, ...] = ("revolute",),
) -> str:
    """URDF text of a fixed-base serial chain with random geometry and physically valid links.

    Each joint has a random unit axis and a random origin (offset in ±0.5 m, roll-pitch-yaw
    in ±π) on the previous link; each link a mass in [0.1, 10] kg, a centre of mass in
    ±0.3 m and a valid inertia (see :func:`_inertia`). Revolute joints get random limits
    lower in [−3, −0.1], upper in [0.1, 3] rad, effort and velocity limits > 0.

    Args:
        draw: hypothesis' draw function (supplied by ``st.composite``).
        min_joints: fewest joints.
        max_joints: most joints.
        joint_types: URDF joint types to draw from ("revolute", "continuous").
    """
    n = draw(st.integers(min_joints, max_joints))
    parts = ['<?xml version="1.0"?>', '<robot name="random_chain">', '  <link name="base"/>']
    for i in range(1, n + 1):
        mass = draw(st.floats(0.1, 10.0, **_BOUNDED))
        com = np.array([draw(st.floats(-0.3, 0.3, **_BOUNDED)) for _ in range(3)])
        inertia = _inertia(draw, mass)
        offset = np.array([draw(st.floats(-0.5, 0.5, **_BOUNDED)) for _ in range(3)])
        rpy = np.array([draw(st.floats(-np.pi, np.pi, **_BOUNDED)) for _ in range(3)])
        axis = _unit_vector(draw)
        kind = draw(st.sampled_from(joint_types))
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = inertia.tolist()
        parts += [
            f'  <link name="link{i}">',
            "    <inertial>",
            f'      <origin xyz="{_vec(com)}" rpy="0 0 0"/>',
            f'      <mass value="{mass!r}"/>',
            f'      <inertia ixx="{ixx!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyy="{iyy!r}" iyz="{iyz!r}" izz="{izz!r}"/>',
            "    </inertial>",
            "  </link>",
            f'  <joint name="joint{i}" type="{kind}">',
            f'    <parent link="{"base" if i == 1 else f"link{i - 1}"}"/>',
            f'    <child link="link{i}"/>',
            f'    <origin xyz="{_vec(offset)}" rpy="{_vec(rpy)}"/>',
            f'    <axis xyz="{_vec(axis)}"/>',
        ]
        if kind == "revolute":
            lower = draw(st.floats(-3.0, -0.1, **_BOUNDED))
            upper = draw(st.floats(0.1, 3.0, **_BOUNDED))
            parts.append(f'    <limit lower="{lower!r}" upper="{upper!r}" effort="100.0" velocity="5.0"/>')
        else:
            parts.append('    <limit effort="100.0" velocity="5.0"/>')
        parts.append("  </joint>")
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def chain_urdf(n: int, name: str = "chain") -> str:
    """URDF text of a plain fixed-base chain of ``n`` revolute joints about y (not random).

    Each link is a 1 kg rod hanging 0.3 m below its joint (centre of mass at 0.15 m, inertia
    of a thin rod about its centre), each joint limited to ±3 rad; no visuals.
    """
    rod = 'ixx="0.0075" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="1e-4"'
    parts = ['<?xml version="1.0"?>', f'<robot name="{name}">', '  <link name="base"/>']
    for i in range(1, n + 1):
        parent = "base" if i == 1 else f"link{i - 1}"
        parts += [
            f'  <link name="link{i}"><inertial><origin xyz="0 0 -0.15"/><mass value="1.0"/>'
            f"<inertia {rod}/></inertial></link>",
            f'  <joint name="joint{i}" type="revolute"><parent link="{parent}"/><child link="link{i}"/>'
            f'<origin xyz="0 0 {0 if i == 1 else -0.3}"/><axis xyz="0 1 0"/>'
            '<limit lower="-3" upper="3" effort="100" velocity="5"/></joint>',
        ]
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


@st.composite
def random_mixed_chain_urdf(
    draw,
    min_joints: int = 1,
    max_joints: int = 4,
    joint_types: tuple[str, ...] = ("revolute", "prismatic", "continuous", "fixed"),
) -> str:
    """URDF text of a serial chain mixing revolute, prismatic, continuous and fixed joints.

    Like :func:`random_chain_urdf` (random unit axes, origins with offsets in ±0.5 m and
    roll-pitch-yaw in ±π, masses in [0.1, 10] kg, centres of mass in ±0.3 m, valid
    inertias), with prismatic joints (limits in ±0.5 m) and fixed joints, whose child links
    carry mass too (they fold into the body before them). ``min_joints`` … ``max_joints``
    count the movable joints; the first joint is always movable.

    Args:
        draw: hypothesis' draw function (supplied by ``st.composite``).
        min_joints: fewest movable joints.
        max_joints: most movable joints.
        joint_types: URDF joint types to draw from.
    """
    movable_types = tuple(t for t in joint_types if t != "fixed") or ("revolute",)
    n = draw(st.integers(min_joints, max_joints))
    kinds: list[str] = []
    while sum(k != "fixed" for k in kinds) < n:
        kinds.append(draw(st.sampled_from(movable_types if not kinds else joint_types)))
    parts = ['<?xml version="1.0"?>', '<robot name="random_mixed_chain">', '  <link name="base"/>']
    for i, kind in enumerate(kinds, start=1):
        mass = draw(st.floats(0.1, 10.0, **_BOUNDED))
        com = np.array([draw(st.floats(-0.3, 0.3, **_BOUNDED)) for _ in range(3)])
        inertia = _inertia(draw, mass)
        offset = np.array([draw(st.floats(-0.5, 0.5, **_BOUNDED)) for _ in range(3)])
        rpy = np.array([draw(st.floats(-np.pi, np.pi, **_BOUNDED)) for _ in range(3)])
        axis = _unit_vector(draw)
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = inertia.tolist()
        parts += [
            f'  <link name="link{i}">',
            "    <inertial>",
            f'      <origin xyz="{_vec(com)}" rpy="0 0 0"/>',
            f'      <mass value="{mass!r}"/>',
            f'      <inertia ixx="{ixx!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyy="{iyy!r}" iyz="{iyz!r}" izz="{izz!r}"/>',
            "    </inertial>",
            "  </link>",
            f'  <joint name="joint{i}" type="{kind}">',
            f'    <parent link="{"base" if i == 1 else f"link{i - 1}"}"/>',
            f'    <child link="link{i}"/>',
            f'    <origin xyz="{_vec(offset)}" rpy="{_vec(rpy)}"/>',
        ]
        if kind != "fixed":
            parts.append(f'    <axis xyz="{_vec(axis)}"/>')
        if kind == "revolute":
            lower = draw(st.floats(-3.0, -0.1, **_BOUNDED))
            upper = draw(st.floats(0.1, 3.0, **_BOUNDED))
            parts.append(f'    <limit lower="{lower!r}" upper="{upper!r}" effort="100.0" velocity="5.0"/>')
        elif kind == "prismatic":
            parts.append('    <limit lower="-0.5" upper="0.5" effort="100.0" velocity="1.0"/>')
        elif kind == "continuous":
            parts.append('    <limit effort="100.0" velocity="5.0"/>')
        parts.append("  </joint>")
    parts.append("</robot>")
    return "\n".join(parts) + "\n"
