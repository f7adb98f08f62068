"""The viewer's geometry: glTF meshes stand Z up, an unreadable mesh hides only its link, warnings arrive once."""

from __future__ import annotations

import base64
import json
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from browser import color_pixels, screenshot
from visual_arms import BAR_RGB, BOX_RGB, arm_urdf, visual

from ctc.robot import load_robot
from ctc.viz import viewer
from ctc.viz.camera import Camera
from ctc.viz.geometry import visual_model
from ctc.viz.server import LocalScene, import_meshcat


def box_mesh(half: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """A box x in ±half[0], y in ±half[1], z in ±half[2] [m]: vertices (8, 3) float32, triangles (12, 3) uint16."""
    hx, hy, hz = half
    vertices = np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)], dtype=np.float32)
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1)]
    faces += [(2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    return vertices, np.array(faces, dtype=np.uint16)


def box_gltf(path: Path, half: tuple[float, float, float]) -> Path:
    """A glTF 2.0 file of :func:`box_mesh`, its buffer embedded as a data: URI."""
    vertices, faces = box_mesh(half)
    indices = faces.ravel()
    blob = vertices.tobytes() + indices.tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [
            {"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": vertices.nbytes, "target": 34962},
            {"buffer": 0, "byteOffset": vertices.nbytes, "byteLength": indices.nbytes, "target": 34963},
        ],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,  # float
                "count": len(vertices),
                "type": "VEC3",
                "min": vertices.min(axis=0).tolist(),
                "max": vertices.max(axis=0).tolist(),
            },
            {"bufferView": 1, "componentType": 5123, "count": indices.size, "type": "SCALAR"},  # uint16
        ],
    }
    path.write_text(json.dumps(doc))
    return path


@pytest.fixture
def bar_robot(tmp_path):
    """One link whose mesh is a glTF bar 0.4 m long along glTF +Y (0.04 m across)."""
    box_gltf(tmp_path / "bar.gltf", (0.02, 0.2, 0.02))
    return load_robot(arm_urdf(tmp_path, visual('<mesh filename="bar.gltf"/>', BAR_RGB)))


def extents_in_link_frame(geom: pin.GeometryModel, i: int) -> np.ndarray:
    """Extents along x, y, z [m] of geometry ``i``'s triangles placed in its joint's frame, shape (3,)."""
    obj = geom.geometryObjects[i]
    points = np.asarray(obj.geometry.vertices()) @ obj.placement.rotation.T + obj.placement.translation  # (n, 3)
    return np.ptp(points, axis=0)


def test_gltf_mesh_is_turned_z_up(bar_robot):
    """A bar along glTF +Y lies along the link's +Z once loaded (0.4 m along z, 0.04 m along x and y, to 1e-6 m)."""
    geom = visual_model(bar_robot, warn=pytest.fail)
    assert np.allclose(extents_in_link_frame(geom, 0), [0.04, 0.04, 0.4], atol=1e-6)


def test_other_meshes_are_not_turned(tmp_path, bar_robot):
    """The same bar as an STL file (no up convention of its own) keeps its axes: 0.4 m along y, to 1e-6 m."""
    vertices, faces = box_mesh((0.02, 0.2, 0.02))
    lines = ["solid bar"]
    for face in faces:
        lines += ["facet normal 0 0 0", "outer loop", *(f"vertex {x} {y} {z}" for x, y, z in vertices[face])]
        lines += ["endloop", "endfacet"]
    (tmp_path / "bar.stl").write_text("\n".join([*lines, "endsolid bar"]) + "\n")
    robot = load_robot(arm_urdf(tmp_path, visual('<mesh filename="bar.stl"/>', BAR_RGB)))
    assert np.allclose(extents_in_link_frame(visual_model(robot, warn=pytest.fail), 0), [0.04, 0.4, 0.04], atol=1e-6)


def bounding_box(mask: np.ndarray) -> tuple[int, int]:
    """(height, width) [px] of the True pixels of a (H, W) mask."""
    rows, cols = np.nonzero(mask)
    return int(np.ptp(rows)) + 1, int(np.ptp(cols)) + 1


@pytest.mark.browser
def test_browser_draws_the_gltf_bar_upright(bar_robot, tmp_path):
    """Seen from +x with z up, the glTF bar (along glTF +Y, URDF +Z) is drawn at least 4 times taller than wide."""
    vis = import_meshcat().Visualizer(window=LocalScene())
    viewer.build_scene(vis, bar_robot, np.array([0.0, 1.0]), np.zeros((2, 1)), warn=pytest.fail)
    viewer.set_camera(vis, Camera(target=np.zeros(3), position=np.array([0.8, 0.0, 0.0]), extent=0.4))
    page = tmp_path / "bar.html"
    page.write_text(vis.static_html(), encoding="utf-8")
    img = screenshot(page.as_uri(), tmp_path, "bar", 500)
    blue = (img[..., 2] > img[..., 0] + 60) & (img[..., 2] > img[..., 1] + 40)
    assert blue.sum() > 500, f"the bar covers only {blue.sum()} pixels"
    height, width = bounding_box(blue)
    assert height > 4 * width, f"the bar is drawn {height} px tall and {width} px wide"


# ---------------------------------------------------------------- unreadable meshes, and the warnings channel


@pytest.fixture
def corrupt_robot(tmp_path):
    """Two links: a box on the first, on the second an STL file that exists but holds no mesh."""
    (tmp_path / "broken.stl").write_bytes(b"solid broken\x00\x01\x02 this is not an STL file")
    box = visual('<box size="0.1 0.1 0.3"/>', BOX_RGB)
    return load_robot(arm_urdf(tmp_path, box, visual('<mesh filename="broken.stl"/>', BAR_RGB)))


def test_unreadable_mesh_hides_only_its_link(corrupt_robot):
    """A mesh file that exists but cannot be read is dropped with one warning naming its link; the box stays."""
    said: list[str] = []
    geom = visual_model(corrupt_robot, warn=said.append)
    assert [(type(g.geometry).__name__, g.parentJoint) for g in geom.geometryObjects] == [("Box", 1)]
    assert len(said) == 1 and "link 'l2': mesh 'broken.stl' cannot be read (" in said[0], said
    assert said[0].endswith("; the viewer shows that link without it")


@pytest.mark.browser
def test_browser_shows_the_links_whose_meshes_load(corrupt_robot, tmp_path):
    """The page of a robot with one unreadable mesh still draws the other link's orange box (over 1000 pixels)."""
    t = np.linspace(0.0, 1.0, 11)
    page = viewer.export_html(corrupt_robot, t, np.zeros((11, 2)), path=tmp_path / "a.html", warn=lambda m: None)
    img = screenshot(page.as_uri(), tmp_path, "corrupt", 500)
    assert color_pixels(img, BOX_RGB) > 1000


def test_warnings_reach_warn_once_and_never_python(tmp_path, corrupt_robot):
    """view_arrays (file and live) gives each warning to ``warn`` exactly once and raises no Python warning."""
    t, q = np.linspace(0.0, 1.0, 11), np.zeros((11, 2))
    said: list[str] = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        viewer.view_arrays(
            corrupt_robot, t, q, q, html=tmp_path / "b.html", live=True, wait=lambda: None, warn=said.append
        )
    assert len(said) == 1 and "broken.stl" in said[0]


def test_a_missing_mesh_is_said_in_the_load_check_words(tmp_path):
    """A missing mesh reaches ``warn`` as the very line of robot.warnings (a caller printing each line once: once)."""
    box = visual('<box size="0.1 0.1 0.3"/>', BOX_RGB)
    robot = load_robot(arm_urdf(tmp_path, box, visual('<mesh filename="meshes/gone.stl"/>', BAR_RGB)))
    said: list[str] = []
    viewer.scene_html(robot, np.array([0.0]), np.zeros((1, 2)), warn=said.append)
    assert said == [w for w in robot.warnings if "gone.stl" in w] and len(said) == 1


def test_without_warn_the_warnings_are_python_user_warnings(corrupt_robot):
    """With no ``warn``, each warning is one UserWarning (the notebook user's channel)."""
    with pytest.warns(UserWarning, match=r"link 'l2': mesh 'broken.stl' cannot be read") as record:
        viewer.scene_html(corrupt_robot, np.array([0.0]), np.zeros((1, 2)))
    assert len([w for w in record if "broken.stl" in str(w.message)]) == 1
