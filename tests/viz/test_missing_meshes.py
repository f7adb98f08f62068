"""Meshes not found: one warning line for all of them, and --package-dir given as the package or the folder holding it.

Pinocchio resolves ``package://ghost/meshes/x.stl`` as ``DIR/ghost/meshes/x.stl`` only; ctc also takes
``DIR = .../ghost`` (the package itself) by adding its parent to the folders searched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from visual_arms import chain_urdf, scene_objects, stl_box

from ctc.robot import load_robot
from ctc.urdf.meshes import mesh_package_dirs, resolve_mesh
from ctc.viz import viewer
from ctc.viz.geometry import visual_model


def ghost_mesh(i: int) -> str:
    """Link ``l{i}``'s visual: ``package://ghost/meshes/l{i}.stl``."""
    return f'<visual><geometry><mesh filename="package://ghost/meshes/l{i}.stl"/></geometry></visual>'


@pytest.fixture
def workspace(tmp_path) -> Path:
    """``ws/ghost/meshes/l1..l3.stl``: boxes 0.02·i m high, in a package 'ghost' held by ``ws``."""
    for i in (1, 2, 3):
        stl_box(tmp_path / "ws" / "ghost" / "meshes" / f"l{i}.stl", (0.03, 0.03, 0.01 * i))
    return tmp_path / "ws"


@pytest.fixture
def urdf(tmp_path) -> Path:
    """The chain whose links name the ghost package's meshes, in a folder apart from the workspace."""
    (tmp_path / "robot").mkdir()
    return chain_urdf(tmp_path / "robot", ghost_mesh)


def searched(line: str) -> list[str]:
    """The folders a mesh warning says it searched, in order."""
    return line.split("(searched ", 1)[1].split(")", 1)[0].split(", ")


def test_all_missing_meshes_make_one_warning_line(urdf, tmp_path):
    """3 meshes not found: one line with the count, the first mesh and its link, each folder once, a hint."""
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    robot = load_robot(urdf, package_dirs=[a, b])
    (line,) = robot.warnings
    assert line.startswith(
        f"{urdf}: link 'l1': mesh 'package://ghost/meshes/l1.stl' and 2 other visual meshes not found (searched "
    )
    folders = searched(line)
    assert sorted(folders) == sorted([str(a), str(b), str(urdf.parent)])  # the URDF's folder once, not twice
    assert "; give --package-dir DIR, DIR being the package folder 'ghost' itself or the folder that holds it; " in line
    assert line.endswith("; their visuals will be skipped")


def test_the_viewer_says_the_same_one_line(urdf):
    """The page's warnings hold that very line once, and no other about meshes."""
    robot = load_robot(urdf)
    said: list[str] = []
    viewer.scene_html(robot, np.array([0.0]), np.zeros((1, 3)), warn=said.append)
    assert [w for w in said if "mesh" in w] == list(robot.warnings) and len(robot.warnings) == 1


@pytest.mark.parametrize("form", ["holding", "itself"])
def test_package_dir_may_be_the_package_or_the_folder_holding_it(urdf, workspace, form):
    """--package-dir ws or ws/ghost: no warning, and Pinocchio loads the three meshes from ws/ghost/meshes."""
    robot = load_robot(urdf, package_dirs=[workspace if form == "holding" else workspace / "ghost"])
    assert robot.warnings == ()
    paths = [Path(g.meshPath) for g in robot.geometry_model("visual").geometryObjects]
    assert paths == [workspace / "ghost" / "meshes" / f"l{i}.stl" for i in (1, 2, 3)]


def test_both_forms_show_the_same_meshes(urdf, workspace):
    """The pages of both forms draw the same three meshes: equal triangles, placed on the same joints."""
    pages = []
    for folder in (workspace, workspace / "ghost"):
        robot = load_robot(urdf, package_dirs=[folder])
        html = viewer.scene_html(robot, np.array([0.0]), np.zeros((1, 3)), warn=pytest.fail)
        pages.append({p: o["geometries"] for p, o in scene_objects(html).items() if p.startswith("/meshcat/robot/")})
    strip = [{p: [{k: v for k, v in g.items() if k != "uuid"} for g in gs] for p, gs in page.items()} for page in pages]
    assert sorted(strip[0]) == [f"/meshcat/robot/visuals/l{i}_0" for i in (1, 2, 3)]
    assert strip[0] == strip[1]
    geom = visual_model(load_robot(urdf, package_dirs=[workspace]))
    heights = [np.ptp(g.geometry.vertices()[:, 2]) for g in geom.geometryObjects]
    assert heights == pytest.approx([0.02, 0.04, 0.06], abs=1e-6)  # float32 vertices


def test_the_package_itself_is_searched_through_its_parent(urdf, workspace):
    """mesh_package_dirs puts ws right after ws/ghost (Pinocchio's DIR/ghost/... then finds it); resolve_mesh agrees."""
    dirs = mesh_package_dirs(urdf, [str(workspace / "ghost")])
    assert dirs[:3] == (str(workspace / "ghost"), str(workspace), str(urdf.parent))
    found = resolve_mesh("package://ghost/meshes/l2.stl", [workspace / "ghost"])
    assert found == workspace / "ghost" / "meshes" / "l2.stl"


def test_a_folder_named_otherwise_is_not_the_package(urdf, workspace):
    """A copy of the package named 'copy' is not taken for 'ghost': the meshes are not found, one line says so."""
    (workspace / "ghost").rename(workspace / "copy")
    robot = load_robot(urdf, package_dirs=[workspace / "copy"])
    (line,) = robot.warnings
    assert "and 2 other visual meshes not found" in line
    assert sorted(searched(line)) == sorted([str(workspace / "copy"), str(urdf.parent)])
    assert resolve_mesh("package://ghost/meshes/l1.stl", [workspace / "copy"]) is None
