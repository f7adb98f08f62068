"""The loader: names, files, locking, floating bases, gravity, continuous joints and mesh folders."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ctc.exceptions import InvalidConfig, RobotFileError, RobotNotFound
from ctc.robot import available_robots, load_robot, mesh_package_dirs, two_link_urdf_path

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
STL = (
    "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\nvertex 0 0.1 0\n"
    "endloop\nendfacet\nendsolid t\n"
)


def _urdf(mesh: str = "", joint_type: str = "revolute") -> str:
    visual = f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>' if mesh else ""
    limit = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if joint_type == "revolute" else ""
    return (
        '<robot name="tiny"><link name="base"/><link name="l1"><inertial><mass value="1"/>'
        '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>'
        f'{visual}</link><joint name="j1" type="{joint_type}"><parent link="base"/><child link="l1"/>'
        f'<axis xyz="0 0 1"/>{limit}</joint></robot>'
    )


def test_panda_by_name_and_its_fingers_locked():
    """'panda' loads 8 DoF (finger 2 mimics finger 1); locking both fingers leaves the 7 arm joints, SRDF posture."""
    full = load_robot("panda")
    arm = load_robot("panda", lock=FINGERS)
    assert (full.nq, full.nv, arm.nq, arm.nv) == (8, 8, 7, 7)
    assert full.mimic_joints == {"panda_finger_joint2": "panda_finger_joint1"}
    assert arm.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert np.allclose(arm.q_ref, full.q_ref[:7])
    assert not np.allclose(full.q_ref, 0.0)  # the SRDF's "default" posture, not the neutral one
    assert arm.locked_joints == tuple(FINGERS)


def test_the_default_is_the_paper_arm_at_9_8():
    """With no source the loader gives the two-link arm with |g| = 9.8 along −z; any other robot gets 9.81."""
    robot = load_robot()
    assert robot.name == "two_link" and robot.urdf_path == two_link_urdf_path()
    assert np.allclose(robot.gravity, [0, 0, -9.8])
    assert np.allclose(load_robot(two_link_urdf_path()).gravity, [0, 0, -9.81])
    assert np.allclose(load_robot("ur5").gravity, [0, 0, -9.81])


def test_gravity_option():
    """A magnitude acts along −z, a 3-vector as given; a negative or non-finite one is refused naming gravity."""
    assert np.allclose(load_robot("two_link", gravity=3.7).gravity, [0, 0, -3.7])
    assert np.allclose(load_robot("two_link", gravity=[1.0, 0.0, 0.0]).gravity, [1, 0, 0])
    for bad in (-9.81, float("nan"), [0.0, 1.0], "heavy"):
        with pytest.raises(InvalidConfig, match="gravity"):
            load_robot("two_link", gravity=bad)


def test_continuous_joints_have_nq_different_from_nv():
    """double_pendulum_continuous: nq = 4, nv = 2, no limits on the (cos, sin) pairs, zero efforts mean none."""
    robot = load_robot("double_pendulum_continuous")
    assert (robot.nq, robot.nv, robot.has_continuous_joints) == (4, 2, True)
    lower, upper = robot.position_limits()
    assert np.all(np.isinf(lower)) and np.all(np.isinf(upper))
    assert np.all(np.isinf(robot.effort_limits()))
    q = pin.integrate(robot.model, robot.q_ref, np.array([0.3, -0.2]))
    assert np.allclose(pin.difference(robot.model, robot.q_ref, q), [0.3, -0.2])


def test_floating_base_by_name_is_refused_with_the_urdf_to_use():
    """so100, which example-robot-data loads with a free flyer, is refused; the message names the fixed-base URDF."""
    with pytest.raises(RobotFileError, match="floating base") as err:
        load_robot("so100")
    urdf = str(err.value).rsplit("--robot ", 1)[1]
    assert Path(urdf).is_file()
    assert load_robot(urdf).nv >= 5  # the same arm, fixed base, by path


@pytest.mark.parametrize("kind", ["floating", "planar"])
def test_floating_joint_in_a_urdf_is_refused(tmp_path, kind):
    """A URDF whose joint is floating or planar is refused, naming the joint."""
    path = tmp_path / "float.urdf"
    path.write_text(_urdf(joint_type=kind))
    with pytest.raises(RobotFileError, match="j1") as err:
        load_robot(path)
    assert err.value.joint == "j1" and "fixed-base" in str(err.value)


def test_unknown_names_and_joints():
    """An unknown robot name lists close matches; an unknown joint to lock names it; locking all is refused."""
    with pytest.raises(RobotNotFound, match="panda"):
        load_robot("pandaa")
    with pytest.raises(RobotFileError, match="panda_finger_joint9"):
        load_robot("panda", lock=["panda_finger_joint9"])
    with pytest.raises(RobotFileError, match="no movable joint"):
        load_robot("two_link", lock=["joint1", "joint2"])


def test_a_folder_named_like_a_robot_does_not_shadow_the_name(tmp_path, monkeypatch):
    """A directory 'ur5' in the working folder does not turn the name into a file path."""
    (tmp_path / "ur5").mkdir()
    monkeypatch.chdir(tmp_path)
    assert load_robot("ur5").nv == 6


def test_erd_robots_get_the_folders_of_their_meshes():
    """The Panda's package://example-robot-data/... meshes resolve with its package dirs, fingers locked or not."""
    for lock in ([], FINGERS):
        robot = load_robot("panda", lock=lock)
        geom = robot.geometry_model()
        assert geom.ngeoms > 5 and all(Path(g.meshPath).is_file() for g in geom.geometryObjects)
        assert max(g.parentJoint for g in geom.geometryObjects) == robot.model.njoints - 1


def test_relative_mesh_paths_resolve_from_the_urdf_folder(tmp_path):
    """A URDF with mesh 'meshes/box.stl' relative to its folder loads its visual geometry."""
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "box.stl").write_text(STL)
    path = tmp_path / "tiny.urdf"
    path.write_text(_urdf("meshes/box.stl"))
    geom = load_robot(path).geometry_model()
    assert Path(geom.geometryObjects[0].meshPath) == tmp_path / "meshes" / "box.stl"


def test_package_meshes_need_the_package_folder(tmp_path):
    """package://desc/... resolves from the ancestor holding 'desc'; a copy elsewhere needs --package-dir.

    Without it the error names the mesh.
    """
    (tmp_path / "ws" / "desc" / "meshes").mkdir(parents=True)
    (tmp_path / "ws" / "desc" / "urdf").mkdir()
    (tmp_path / "ws" / "desc" / "meshes" / "box.stl").write_text(STL)
    inside = tmp_path / "ws" / "desc" / "urdf" / "tiny.urdf"
    inside.write_text(_urdf("package://desc/meshes/box.stl"))
    assert str(tmp_path / "ws") in mesh_package_dirs(inside)
    assert load_robot(inside).geometry_model().ngeoms == 1
    elsewhere = tmp_path / "tiny.urdf"
    shutil.copy(inside, elsewhere)
    with pytest.raises(RobotFileError, match=r"box\.stl"):
        load_robot(elsewhere).geometry_model()
    robot = load_robot(elsewhere, package_dirs=[tmp_path / "ws"])
    assert robot.package_dirs[0] == str(tmp_path / "ws")
    assert robot.geometry_model().ngeoms == 1


def test_available_robots_keeps_fixed_base_names_that_load(monkeypatch):
    """available_robots() skips free-flyer loaders and names that fail to load, keeps the rest (two_link first)."""
    from example_robot_data import robots_loader

    class Broken(robots_loader.RobotLoader):
        def __init__(self, verbose=False):
            raise RuntimeError("broken on purpose")

    subset = {n: robots_loader.ROBOTS[n] for n in ("double_pendulum_continuous", "so100", "anymal", "ur5")}
    monkeypatch.setattr(robots_loader, "ROBOTS", {**subset, "broken": Broken})
    names = [r["name"] for r in available_robots()]
    assert names == ["two_link", "double_pendulum_continuous", "ur5"]


def test_reference_configuration_lies_inside_the_limits(tmp_path):
    """A URDF whose limits exclude q = 0 gets its reference at the middle of that joint's range, with a warning."""
    from ctc.robot import load_robot, two_link_urdf_path

    text = (
        two_link_urdf_path()
        .read_text()
        .replace('lower="-3.141592653589793" upper="3.141592653589793"', 'lower="0.5" upper="1.5"', 1)
    )
    path = tmp_path / "offset.urdf"
    path.write_text(text)
    robot = load_robot(path)
    assert robot.q_ref.tolist() == [1.0, 0.0]
    assert any("'joint1'" in w and "middle of the range" in w for w in robot.warnings)


def test_missing_mesh_is_a_warning_not_an_error(tmp_path):
    """A visual mesh that cannot be found leaves the robot loadable, with a warning naming the file."""
    from ctc.robot import load_robot, two_link_urdf_path

    text = (
        two_link_urdf_path().read_text().replace('<sphere radius="0.032"/>', '<mesh filename="meshes/nowhere.stl"/>', 1)
    )
    path = tmp_path / "mesh.urdf"
    path.write_text(text)
    robot = load_robot(path)
    assert robot.nv == 2 and any("nowhere.stl" in w for w in robot.warnings)


def test_two_link_falls_back_to_the_installed_copy(tmp_path, monkeypatch):
    """Without the repository (pip install .), two_link loads the copy installed inside the package."""
    import shutil

    import ctc.robot as robot_module

    packaged = tmp_path / "pkg"
    packaged.mkdir()
    shutil.copy(robot_module.two_link_urdf_path(), packaged / "two_link.urdf")
    monkeypatch.setattr(robot_module, "_REPO_ROBOTS", tmp_path / "no_repo")
    monkeypatch.setattr(robot_module, "_PACKAGED_ROBOTS", packaged)
    assert robot_module.two_link_urdf_path() == packaged / "two_link.urdf"
    assert robot_module.load_robot("two_link").nv == 2


def test_a_package_dir_that_does_not_exist_is_refused(tmp_path):
    """package_dirs naming a missing folder (or a file) is refused, naming it."""
    with pytest.raises(RobotFileError, match="no such folder") as err:
        load_robot("two_link", package_dirs=[tmp_path / "nope"])
    assert str(tmp_path / "nope") in str(err.value)
    (tmp_path / "file").write_text("x")
    with pytest.raises(RobotFileError, match="is a file, expected a folder"):
        load_robot("two_link", package_dirs=[tmp_path / "file"])


def test_locking_a_fixed_joint_says_it_is_fixed(tmp_path):
    """--lock on a joint that is fixed in the URDF: 'is fixed in the URDF', naming it."""
    with pytest.raises(RobotFileError, match="'tool_joint': it is fixed in the URDF") as err:
        load_robot("two_link", lock=["tool_joint"])
    assert err.value.joint == "tool_joint"


def test_a_missing_xacro_file_is_a_missing_file(tmp_path):
    """A path ending in .xacro that does not exist is 'no such file', not an unknown robot name."""
    with pytest.raises(RobotFileError, match="no such file"):
        load_robot("arm.urdf.xacro")
