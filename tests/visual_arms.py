"""Small arms with coloured visuals, a three-joint chain, and the objects of a meshcat page, for the viewer's tests."""

from __future__ import annotations

import base64
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

BAR_RGB = (0.1, 0.2, 0.9)  # the glTF bar's URDF material
BOX_RGB = (0.9, 0.5, 0.1)  # the first link's box
INERTIAL = '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'


def arm_urdf(tmp_path: Path, visual1: str, visual2: str | None = None) -> Path:
    """A one-link (or two-link, with ``visual2``) arm: joint 1 about z at the origin, joint 2 about y 0.3 m up."""
    links = f'<link name="base"/><link name="l1">{visual1}{INERTIAL}</link>'
    joints = '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>'
    joints += '<limit effort="1" velocity="1" lower="-1" upper="1"/></joint>'
    if visual2 is not None:
        links += f'<link name="l2">{visual2}{INERTIAL}</link>'
        joints += '<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/>'
        joints += '<axis xyz="0 1 0"/><limit effort="1" velocity="1" lower="-1" upper="1"/></joint>'
    path = tmp_path / "arm.urdf"
    path.write_text(f'<robot name="arm">{links}{joints}</robot>')
    return path


def visual(geometry: str, rgb: tuple[float, float, float]) -> str:
    color = " ".join(str(c) for c in rgb)
    material = f'<material name="m{color}"><color rgba="{color} 1"/></material>'
    return f"<visual><geometry>{geometry}</geometry>{material}</visual>"


# ---------------------------------------------------------------- a three-joint chain, and the scene of a page

#: The chain's joint origins in their parent link's frame [m], its joint axes, and its tool frame on l3.
CHAIN_OFFSETS = ((0.0, 0.0, 0.1), (0.0, 0.0, 0.3), (0.25, 0.0, 0.0))
CHAIN_AXES = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0))
CHAIN_TOOL = (0.15, 0.0, 0.0)
#: Its reach at q = 0: the tool at (0.4, 0, 0.4) [m] is the farthest point from the base.
CHAIN_REACH = float(np.hypot(0.4, 0.4))


def chain_urdf(
    tmp_path: Path,
    body: Callable[[int], str] = lambda i: "",
    tool: bool = True,
    scale: float = 1.0,
    kinds: tuple[str, ...] = ("revolute",) * 3,
    axes: tuple[tuple[float, float, float], ...] = CHAIN_AXES,
) -> Path:
    """Base, links l1..l3 on joints j1..j3 (:data:`CHAIN_OFFSETS`, :data:`CHAIN_AXES`), a tool on l3: ``chain.urdf``.

    ``body(i)`` is the XML put in link ``l{i}`` besides its inertial (its ``<visual>``, ``<collision>``);
    l3's centre of mass is 0.1 m along its x. ``scale`` multiplies every length; ``kinds`` and ``axes``
    replace the joints' types and axes.
    """

    def xyz(v: tuple[float, ...]) -> str:
        return " ".join(str(scale * c) for c in v)

    links = ['<link name="base"/>']
    joints = []
    for i, (offset, kind, axis) in enumerate(zip(CHAIN_OFFSETS, kinds, axes, strict=True), start=1):
        com = (0.1, 0.0, 0.0) if i == 3 else (0.0, 0.0, 0.05)
        inertial = INERTIAL.replace("<mass", f'<origin xyz="{xyz(com)}"/><mass')
        links.append(f'<link name="l{i}">{body(i)}{inertial}</link>')
        parent = "base" if i == 1 else f"l{i - 1}"
        joints.append(
            f'<joint name="j{i}" type="{kind}"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{xyz(offset)}"/><axis xyz="{" ".join(map(str, axis))}"/>'
            '<limit effort="100" velocity="10" lower="-2" upper="2"/></joint>'
        )
    if tool:
        links.append('<link name="tool"/>')
        joints.append(
            '<joint name="tool_joint" type="fixed"><parent link="l3"/><child link="tool"/>'
            f'<origin xyz="{xyz(CHAIN_TOOL)}"/></joint>'
        )
    path = tmp_path / "chain.urdf"
    path.write_text(f'<robot name="chain">{"".join(links)}{"".join(joints)}</robot>')
    return path


def scene_objects(html: str) -> dict[str, dict]:
    """The objects a meshcat page draws: node path (``/meshcat/robot/...``) -> its three.js object JSON.

    Read back from the page's drawing commands (base64 msgpack ``set_object`` commands).
    """
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    commands = [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]
    return {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}


def geometry_of(obj: dict) -> dict:
    """The (one) geometry of a three.js object JSON: its ``type`` and sizes."""
    (geometry,) = obj["geometries"]
    return geometry


def color_of(obj: dict) -> tuple[float, float, float]:
    """The RGB in [0, 1] of a three.js object's (one) material."""
    (material,) = obj["materials"]
    c = int(material["color"])
    return ((c >> 16) & 255) / 255, ((c >> 8) & 255) / 255, (c & 255) / 255


def stl_box(path: Path, half: tuple[float, float, float]) -> Path:
    """An ASCII STL file of a box x in ±half[0], y in ±half[1], z in ±half[2] [m] (folders created)."""
    corners = [(x, y, z) for x in (-half[0], half[0]) for y in (-half[1], half[1]) for z in (-half[2], half[2])]
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1)]
    faces += [(2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    lines = ["solid box"]
    for face in faces:
        vertices = [f"vertex {x} {y} {z}" for x, y, z in (corners[i] for i in face)]
        lines += ["facet normal 0 0 0", "outer loop", *vertices, "endloop", "endfacet"]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join([*lines, "endsolid box"]) + "\n")
    return path
