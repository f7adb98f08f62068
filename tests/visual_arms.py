"""Small arms with coloured visuals, for the viewer's tests (tests/viz, tests/cli)."""

from __future__ import annotations

from pathlib import Path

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
