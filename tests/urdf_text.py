"""Tiny URDF documents as text, for the URDF tests: links, joints, a two-link arm, rotated inertias.

``from urdf_text import arm`` works from any test module (pytest puts ``tests/`` on ``sys.path``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

ROD = (0.1, 0.0, 0.0, 0.1, 0.0, 0.01)  # ixx ixy ixz iyy iyz izz [kg m²], a valid rod


def link(name: str, mass: object = 1.0, inertia: tuple = ROD, com: str = "0 0 -0.1", inertial: bool = True) -> str:
    if not inertial:
        return f'<link name="{name}"/>'
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    attrs = " ".join(f'{k}="{v}"' for k, v in zip(keys, inertia, strict=True))
    return (
        f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass}"/><inertia {attrs}/></inertial></link>'
    )


LIMIT = '<limit lower="-3" upper="3" effort="10" velocity="5"/>'


def joint(
    name: str,
    parent: str,
    child: str,
    kind: str = "revolute",
    axis: str = "0 1 0",
    xyz: str = "0 0 -0.3",
    extra: str = "",
    limit: str | None = None,
) -> str:
    """A joint; ``extra`` is appended inside it (a <mimic>), ``limit`` replaces the default <limit>."""
    if limit is None:
        limit = LIMIT if kind in ("revolute", "prismatic") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}{extra}</joint>'
    )


def robot(*items: str) -> str:
    return '<robot name="r">' + "".join(items) + "</robot>"


def arm(**link2: object) -> str:
    """Base, two links, two revolute joints; ``link2`` overrides the second link's inertial."""
    return robot(
        link("base", inertial=False),
        link("l1"),
        link("l2", **link2),
        joint("j1", "base", "l1"),
        joint("j2", "l1", "l2"),
    )


def rotated(moments: tuple[float, float, float]) -> tuple:
    """Inertia with the given principal moments, seen in a frame rotated by a fixed rotation."""
    r = pin.rpy.rpyToMatrix(0.3, -0.7, 1.1)
    i = r @ np.diag(moments) @ r.T
    return (i[0, 0], i[0, 1], i[0, 2], i[1, 1], i[1, 2], i[2, 2])


def mimic_pair_arm(multiplier: float, offset: float) -> str:
    """j1 about z; j2 (damping 0.5, friction 0.2); j3 on l1 mimics j2 (q3 = multiplier · q2 + offset; 0.25, 0.1)."""
    return robot(
        link("base", inertial=False),
        link("l1"),
        link("l2", mass=0.7, com="0.05 0 -0.1"),
        link("l3", mass=0.4, com="0 0.02 -0.15"),
        joint("j1", "base", "l1", axis="0 0 1"),
        joint("j2", "l1", "l2", extra='<dynamics damping="0.5" friction="0.2"/>'),
        joint(
            "j3",
            "l1",
            "l3",
            axis="1 0 0",
            xyz="0 0.1 -0.3",
            extra=f'<mimic joint="j2" multiplier="{multiplier}" offset="{offset}"/>'
            '<dynamics damping="0.25" friction="0.1"/>',
        ),
    )


#: A cart on a rail (prismatic "slide", along x) carrying a pole (revolute "hinge", about y): SI units per joint.
SLIDER_ARM = """<robot name="slider_arm">
  <link name="base"/>
  <link name="cart"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="pole"><inertial><origin xyz="0 0 0.25"/><mass value="0.3"/>
    <inertia ixx="0.006" iyy="0.006" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="2"/></joint>
  <joint name="hinge" type="revolute"><parent link="cart"/><child link="pole"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
</robot>
"""
