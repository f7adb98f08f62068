"""What the animation draws of a robot without meshes: its collision geometry, else its skeleton, said in one line.

Each page's objects are read back from the HTML (visual_arms.scene_objects): what a browser is given to draw.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from browser import color_pixels, screenshot
from visual_arms import BOX_RGB, CHAIN_OFFSETS, chain_urdf, color_of, geometry_of, scene_objects, visual

from ctc.exceptions import InvalidConfig
from ctc.robot import Robot, load_robot
from ctc.viz import viewer
from ctc.viz.camera import CAMERA_ASPECT, CAMERA_FOV_DEG, camera_for
from ctc.viz.geometry import COLLISION_RGBA, shown_geometry
from ctc.viz.server import LocalScene, import_meshcat
from ctc.viz.skeleton import AXIS_RGBA

T2, Q2 = np.array([0.0, 1.0]), np.zeros((2, 3))  # the chain at rest: two samples
ROBOT = "/meshcat/robot/visuals/"
SKELETON = ": the animation shows the kinematic skeleton instead"
COLLISION = ": the animation shows the <collision> geometry instead"


def missing(i: int) -> str:
    """A visual mesh of link ``l{i}`` in a package that is nowhere."""
    return f'<visual><geometry><mesh filename="package://ghost/meshes/l{i}.stl"/></geometry></visual>'


def boxes(i: int) -> str:
    """A collision box of link ``l{i}``, 0.05 x 0.05 x 0.1·i m."""
    return f'<collision><geometry><box size="0.05 0.05 {0.1 * i:g}"/></geometry></collision>'


def robot_objects(html: str) -> dict[str, dict]:
    """The page's objects of the robot (not the ghost, not the paths), by name below ``robot/visuals/``."""
    return {p.removeprefix(ROBOT): obj for p, obj in scene_objects(html).items() if p.startswith(ROBOT)}


def page(robot: Robot, said: list[str], geometry: str = "visual") -> dict[str, dict]:
    """The robot's objects in the page of a motion at rest, the warnings going to ``said``."""
    return robot_objects(viewer.scene_html(robot, T2, Q2, Q2, geometry=geometry, warn=said.append))


def test_missing_meshes_fall_back_to_the_skeleton(tmp_path):
    """Every visual mesh missing, no collision: the page draws the skeleton (3 bones), said in a second line."""
    robot = load_robot(chain_urdf(tmp_path, missing))
    said: list[str] = []
    objects = page(robot, said)
    assert objects and all(name.startswith("skeleton/") for name in objects)
    bones = sorted(name for name in objects if name.startswith("skeleton/bone/"))
    assert bones == ["skeleton/bone/j1", "skeleton/bone/j2", "skeleton/bone/j3"]
    assert said == [
        *robot.warnings,
        f"{robot.urdf_path}: none of its 3 <visual> loads and no <collision> in the URDF{SKELETON}",
    ]
    assert "and 2 other visual meshes not found" in said[0]


def test_a_urdf_without_any_visual_shows_its_skeleton(tmp_path):
    """No <visual> and no <collision> at all: the skeleton, and one line saying why."""
    robot = load_robot(chain_urdf(tmp_path))
    said: list[str] = []
    objects = page(robot, said)
    assert sum(name.startswith("skeleton/bone/") for name in objects) == len(CHAIN_OFFSETS)
    assert said == [f"{robot.urdf_path}: no <visual> in the URDF and no <collision> in the URDF{SKELETON}"]


@pytest.mark.parametrize("visual", [missing, lambda i: ""], ids=["missing meshes", "no visual"])
def test_collision_boxes_stand_in_for_visuals(tmp_path, visual):
    """Visual meshes missing (or no visuals), collision boxes: the page draws those boxes, in the collision colour."""
    robot = load_robot(chain_urdf(tmp_path, lambda i: visual(i) + boxes(i)))
    said: list[str] = []
    objects = page(robot, said)
    assert sorted(objects) == ["l1_0", "l2_0", "l3_0"]
    for i in (1, 2, 3):
        box = geometry_of(objects[f"l{i}_0"])
        assert box["type"] == "BoxGeometry"
        assert (box["width"], box["height"], box["depth"]) == pytest.approx((0.05, 0.05, 0.1 * i), abs=1e-12)
        assert color_of(objects[f"l{i}_0"]) == pytest.approx(COLLISION_RGBA[:3], abs=1 / 255)
    reason = "none of its 3 <visual> loads" if visual is missing else "no <visual> in the URDF"
    assert said[-1] == f"{robot.urdf_path}: {reason}{COLLISION}"
    assert len(said) == (2 if visual is missing else 1)


def visual_box(i: int) -> str:
    """An orange visual box of link ``l{i}``, 0.08 m on a side."""
    return visual('<box size="0.08 0.08 0.08"/>', BOX_RGB)


def missing_collision(i: int) -> str:
    """A collision mesh of link ``l{i}`` that is nowhere."""
    return f'<collision><geometry><mesh filename="meshes/c{i}.stl"/></geometry></collision>'


@pytest.mark.parametrize("geometry", ["visual", "collision", "skeleton"])
def test_the_geometry_asked_for_is_drawn_without_a_word(tmp_path, geometry):
    """A robot with visual and collision boxes: --geometry visual, collision or skeleton draws that one, no warning."""
    robot = load_robot(chain_urdf(tmp_path, lambda i: visual_box(i) + boxes(i)))
    said: list[str] = []
    objects = page(robot, said, geometry)
    assert said == []
    if geometry == "skeleton":
        assert sum(name.startswith("skeleton/bone/") for name in objects) == 3
        return
    depth = {"visual": 0.08, "collision": 0.3}[geometry]  # l3's box
    assert geometry_of(objects["l3_0"])["depth"] == pytest.approx(depth, abs=1e-12)
    assert sorted(objects) == ["l1_0", "l2_0", "l3_0"]


def test_a_visual_that_loads_in_part_is_kept(tmp_path):
    """One link's mesh missing, the others' boxes there: the visual geometry stays (no fallback, no second line)."""
    robot = load_robot(chain_urdf(tmp_path, lambda i: missing(i) if i == 2 else visual_box(i)))
    said: list[str] = []
    shown = shown_geometry(robot, "visual", said.append)
    assert (shown.kind, shown.model.ngeoms) == ("visual", 2)
    assert said == list(robot.warnings) and len(said) == 1


def test_missing_collision_meshes_are_one_line_then_the_skeleton(tmp_path):
    """--geometry collision with its 3 meshes missing: one line for the three (first named), then the skeleton."""
    robot = load_robot(chain_urdf(tmp_path, missing_collision))
    said: list[str] = []
    shown = shown_geometry(robot, "collision", said.append)
    assert shown.kind == "skeleton" and shown.requested == "collision"
    first, last = said
    assert first == (
        f"{robot.urdf_path}: link 'l1': collision mesh 'meshes/c1.stl' and 2 other collision meshes not found "
        f"(searched {tmp_path}); give --package-dir DIR, a folder that holds meshes/c1.stl; "
        "the viewer shows those links without them"
    )
    assert last == f"{robot.urdf_path}: none of its 3 <collision> loads{SKELETON}"


def test_a_robot_without_a_urdf_shows_its_skeleton(two_link):
    """A robot built by hand (no URDF): its skeleton, and one line saying so."""
    robot = Robot(model=two_link.model, name="bare", source="memory", tool_frame="tool")
    said: list[str] = []
    objects = robot_objects(viewer.scene_html(robot, T2, np.zeros((2, 2)), warn=said.append))
    assert sorted(name for name in objects if name.startswith("skeleton/bone/")) == ["skeleton/bone/joint2"]
    assert said == [f"robot 'bare' has no URDF file{SKELETON}"]


@pytest.mark.parametrize("bad", ["bogus", "Visual", None, 1])
def test_a_bad_geometry_is_refused_before_any_page_or_server(two_link, tmp_path, bad):
    """A geometry other than visual, collision or skeleton: InvalidConfig listing them, no file, no server started."""
    calls: list[int] = []
    with pytest.raises(InvalidConfig, match=rf"'geometry'.*got {bad!r} \(valid: visual, collision, skeleton\)$"):
        viewer.view_arrays(
            two_link, T2, np.zeros((2, 2)), html=tmp_path / "a.html", live=True, wait=lambda: calls.append(1),
            geometry=bad,
        )  # fmt: skip
    assert calls == [] and not (tmp_path / "a.html").exists()


def _pixels(camera, points: np.ndarray, size: tuple[int, int] = (800, 600)) -> np.ndarray:
    """Pixel (column, row) of world points [m] seen by meshcat's camera (fov CAMERA_FOV_DEG, z up), shape (n, 2)."""
    forward = (camera.target - camera.position) / np.linalg.norm(camera.target - camera.position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - camera.position
    depth = rel @ forward
    tan = np.tan(np.radians(CAMERA_FOV_DEG) / 2)
    x, y = (rel @ right) / depth / (tan * CAMERA_ASPECT), (rel @ up) / depth / tan  # in [-1, 1] when seen
    return np.stack([(x + 1) / 2 * size[0], (1 - y) / 2 * size[1]], axis=1)


@pytest.mark.browser
def test_browser_draws_the_skeleton_of_a_meshless_robot(tmp_path):
    """Chromium draws the page of a robot whose meshes are all missing: pixels change, near the robot, axes amber.

    Timing: each of its two pages (11 frames, ~1 MB) takes 4-6 s of Chromium here, measured with the
    machine's two cores busy elsewhere (load ~2.4); the helper's per-page timeout
    (browser.BROWSER_TIMEOUT_S = 600 s) is 100x that.
    """
    robot = load_robot(chain_urdf(tmp_path, missing))
    t, q = np.linspace(0.0, 1.0, 11), np.zeros((11, 3))
    page_path = viewer.export_html(robot, t, q, path=tmp_path / "meshless.html", warn=lambda m: None)
    camera = camera_for(robot, q)
    vis = import_meshcat().Visualizer(window=LocalScene())
    viewer.style_scene(vis)
    viewer.set_camera(vis, camera)
    (tmp_path / "empty.html").write_text(vis.static_html(), encoding="utf-8")
    img = screenshot(page_path.as_uri(), tmp_path, "meshless", 500)
    empty = screenshot((tmp_path / "empty.html").as_uri(), tmp_path, "empty", 500)
    changed = np.abs(img - empty).max(axis=2) > 40  # (600, 800)
    assert changed.sum() > 1500, f"only {changed.sum()} pixels differ from the empty scene"
    data = robot.data()
    pin.framesForwardKinematics(robot.model, data, q[0])
    points = np.array([*(m.translation for m in data.oMi), data.oMf[robot.model.getFrameId("tool")].translation])
    (c0, r0), (c1, r1) = _pixels(camera, points).min(axis=0) - 40, _pixels(camera, points).max(axis=0) + 40
    rows, cols = np.nonzero(changed)
    near = (cols >= c0) & (cols <= c1) & (rows >= r0) & (rows <= r1)
    assert near.mean() > 0.97, f"{1 - near.mean():.1%} of the changed pixels lie farther than 40 px from the robot"
    assert color_pixels(img, AXIS_RGBA[:3]) > 100
