"""The kinematic skeleton: a bone per joint offset, the joint axes, the frame triads, sized from the reach."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from visual_arms import CHAIN_AXES, CHAIN_OFFSETS, CHAIN_REACH, CHAIN_TOOL, chain_urdf, geometry_of, scene_objects

from ctc.robot import load_robot
from ctc.viz import viewer
from ctc.viz.skeleton import BONE_RADIUS_FRACTION, reach, skeleton_model

T2 = np.array([0.0, 1.0])  # two samples: the scene at one configuration


@pytest.fixture
def chain(tmp_path):
    """The three-joint chain of visual_arms, with a tool frame and no geometry at all."""
    return load_robot(chain_urdf(tmp_path))


def placed(robot, q: np.ndarray) -> dict[str, tuple[pin.GeometryObject, pin.SE3]]:
    """Each skeleton object by name, with its world placement at configuration ``q``."""
    geom = skeleton_model(robot)
    data, gdata = robot.data(), geom.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, geom, gdata)
    return {g.name: (g, gdata.oMg[i]) for i, g in enumerate(geom.geometryObjects)}


def ends(obj: pin.GeometryObject, world: pin.SE3) -> np.ndarray:
    """The two end points [m] of a cylinder placed at ``world`` (its axis is its local z), shape (2, 3)."""
    half = obj.geometry.halfLength * world.rotation[:, 2]
    return np.array([world.translation - half, world.translation + half])


def test_the_reach_is_the_farthest_joint_or_tool_from_the_base(chain):
    """ρ of the chain is |(0.4, 0, 0.4)| m, its tool's distance from the base at q = 0 (to 1e-12 m)."""
    assert reach(chain) == pytest.approx(CHAIN_REACH, abs=1e-12)


def test_the_page_holds_a_bone_per_joint_as_long_as_its_offset(chain):
    """The skeleton page draws 3 bones for 3 joints, each a cylinder as long as its joint's offset, 2 % of ρ thick."""
    html = viewer.scene_html(chain, T2, np.zeros((2, 3)), geometry="skeleton", warn=pytest.fail)
    objects = scene_objects(html)
    prefix = "/meshcat/robot/visuals/skeleton/bone/"
    bones = {path.removeprefix(prefix): geometry_of(obj) for path, obj in objects.items() if path.startswith(prefix)}
    assert sorted(bones) == ["j1", "j2", "j3"] == list(chain.model.names)[1:]
    for name, offset in zip(["j1", "j2", "j3"], CHAIN_OFFSETS, strict=True):
        assert bones[name]["type"] == "CylinderGeometry"
        assert bones[name]["height"] == pytest.approx(np.linalg.norm(offset), abs=1e-12)
        assert bones[name]["radiusTop"] == pytest.approx(BONE_RADIUS_FRACTION * CHAIN_REACH, abs=1e-12)


def test_bones_join_the_joints_in_any_configuration(chain, rng):
    """At random q, each bone runs from its parent joint's origin to its joint's, the tip to the tool (1e-12 m)."""
    for q in rng.uniform(-2.0, 2.0, (5, 3)):
        objects = placed(chain, q)
        data = chain.data()
        pin.framesForwardKinematics(chain.model, data, q)
        joints = [data.oMi[j].translation for j in range(chain.model.njoints)]
        for j in (1, 2, 3):
            got = ends(*objects[f"skeleton/bone/j{j}"])
            assert np.allclose(got, [joints[j - 1], joints[j]], atol=1e-12)
        tool = data.oMf[chain.model.getFrameId("tool")].translation
        assert np.allclose(ends(*objects["skeleton/tip/tool"]), [joints[3], tool], atol=1e-12)
        assert np.linalg.norm(tool - joints[3]) == pytest.approx(np.linalg.norm(CHAIN_TOOL), abs=1e-12)


def test_joint_axes_point_along_the_urdf_axes(chain, rng):
    """Each joint's axis cylinder lies along its URDF <axis> turned into the world, its ball 5 r out on the + side."""
    r = BONE_RADIUS_FRACTION * CHAIN_REACH
    q = rng.uniform(-2.0, 2.0, 3)
    objects = placed(chain, q)
    data = chain.data()
    pin.forwardKinematics(chain.model, data, q)
    for j, axis in enumerate(CHAIN_AXES, start=1):
        origin, u = data.oMi[j].translation, data.oMi[j].rotation @ np.array(axis)
        got = ends(*objects[f"skeleton/axis/j{j}"])
        assert np.allclose(got, [origin - 3 * r * u, origin + 5 * r * u], atol=1e-12)
        assert np.allclose(objects[f"skeleton/axis/j{j}/positive"][1].translation, origin + 5 * r * u, atol=1e-12)


def test_a_prismatic_axis_is_its_direction_of_travel(tmp_path):
    """A prismatic j3 along x gets its axis along x (its motion subspace's linear part), not none."""
    axes = (*CHAIN_AXES[:2], (1.0, 0.0, 0.0))
    robot = load_robot(chain_urdf(tmp_path, kinds=("revolute", "revolute", "prismatic"), axes=axes))
    _, world = placed(robot, np.zeros(3))["skeleton/axis/j3"]
    assert np.allclose(world.rotation[:, 2], [1.0, 0.0, 0.0], atol=1e-12)


def test_each_joint_and_the_tool_get_a_triad_of_their_frame(chain, rng):
    """x, y, z cylinders 4 r long leave each joint frame and the tool frame along that frame's own axes."""
    r = BONE_RADIUS_FRACTION * CHAIN_REACH
    q = rng.uniform(-2.0, 2.0, 3)
    objects = placed(chain, q)
    data = chain.data()
    pin.framesForwardKinematics(chain.model, data, q)
    frames = {f"j{j}": data.oMi[j] for j in (1, 2, 3)} | {"tool": data.oMf[chain.model.getFrameId("tool")]}
    triads = [name for name in objects if name.startswith("skeleton/frame/")]
    assert len(triads) == 3 * len(frames)
    for name, frame in frames.items():
        for k, axis in enumerate("xyz"):
            got = ends(*objects[f"skeleton/frame/{name}/{axis}"])
            assert np.allclose(got, [frame.translation, frame.translation + 4 * r * frame.rotation[:, k]], atol=1e-12)


def test_a_leaf_without_a_tool_gets_a_tip_to_its_centre_of_mass(tmp_path):
    """No tool frame: the last link's tip ends at its centre of mass, 0.1 m along its x (to 1e-12 m)."""
    robot = load_robot(chain_urdf(tmp_path, tool=False))
    obj, world = placed(robot, np.zeros(3))["skeleton/tip/j3"]
    data = robot.data()
    pin.forwardKinematics(robot.model, data, np.zeros(3))
    assert np.allclose(ends(obj, world), [data.oMi[3].translation, data.oMi[3].act(np.array([0.1, 0, 0]))], atol=1e-12)
    assert [name for name in placed(robot, np.zeros(3)) if name.startswith("skeleton/tip/")] == ["skeleton/tip/j3"]


def test_the_ghost_shows_only_bones_and_tips(chain):
    """With a desired motion, the ghost's nodes are the 3 bones and the tool's tip: no axes, no triads."""
    html = viewer.scene_html(chain, T2, np.zeros((2, 3)), np.zeros((2, 3)), geometry="skeleton", warn=pytest.fail)
    ghost = sorted(p.removeprefix("/meshcat/desired/visuals/") for p in scene_objects(html) if "/desired/" in p)
    assert ghost == ["skeleton/bone/j1", "skeleton/bone/j2", "skeleton/bone/j3", "skeleton/tip/tool"]


def test_the_skeleton_sizes_follow_the_reach(tmp_path):
    """The same chain scaled 10x gets a reach 10x as long and bones 10x thicker (rel. 1e-12)."""
    (tmp_path / "big").mkdir()
    robots = [load_robot(chain_urdf(tmp_path)), load_robot(chain_urdf(tmp_path / "big", scale=10.0))]
    assert reach(robots[1]) == pytest.approx(10 * CHAIN_REACH, rel=1e-12)
    radii = [skeleton_model(robot).geometryObjects[0].geometry.radius for robot in robots]
    assert radii[1] == pytest.approx(10 * radii[0], rel=1e-12)
