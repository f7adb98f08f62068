"""What Pinocchio built against what the URDF check read: equal on real robots, any difference named.

The comparison is shown to fail on models built from a slightly different text than the
one checked (as urdfdom builds when it misreads a file), naming the link or joint.
"""

from __future__ import annotations

from pathlib import Path

import pinocchio as pin
import pytest
from hypothesis import given, settings
from strategies import random_chain_urdf
from urdf_text import arm, joint, link, robot

from ctc.exceptions import RobotFileError
from ctc.robot import load_robot, two_link_urdf_path
from ctc.urdf.agreement import check_agreement
from ctc.urdf.build import build_model
from ctc.urdf.validation import check_urdf_text

WELDED = robot(
    link("base", inertial=False),
    link("l1"),
    link("tool", mass=0.5),
    joint("j1", "base", "l1"),
    joint("t", "l1", "tool", kind="fixed", xyz="0.1 0 0"),
)


def checked(text: str, **kwargs: object):
    return check_urdf_text(text, "r.urdf", **kwargs).urdf


def disagreement(checked_text: str, built_text: str) -> RobotFileError:
    with pytest.raises(RobotFileError) as info:
        check_agreement(checked(checked_text), pin.buildModelFromXML(built_text))
    assert "\n" not in str(info.value) and "different documents" in str(info.value)
    return info.value


@pytest.mark.parametrize(
    ("name", "mimic"), [("ur5", True), ("panda", True), ("panda", False), ("double_pendulum_continuous", True)]
)
def test_pinocchio_builds_what_the_check_read_on_real_robots(name, mimic):
    """ur5, panda (mimic fingers or not) and the continuous pendulum: the comparison passes."""
    from example_robot_data.robots_loader import ROBOTS

    path = ROBOTS[name]().df_path
    urdf = check_urdf_text(Path(path).read_bytes(), path, mimic=mimic).urdf
    check_agreement(urdf, pin.buildModelFromUrdf(path, mimic=mimic))


def test_the_two_link_arm_and_a_welded_tool_agree():
    """robots/two_link.urdf and a link with a tool welded on (folded into its body) agree with Pinocchio."""
    text = two_link_urdf_path().read_text()
    check_agreement(checked(text), pin.buildModelFromXML(text))
    check_agreement(checked(WELDED), pin.buildModelFromXML(WELDED))


@pytest.mark.parametrize("com", ["8.584657078427009e-213 0 0", "0 0 1.8093065004051614e-257"])
def test_a_tiny_centre_of_mass_agrees(com):
    """A centre of mass of 1e-213 m or 1e-257 m (|c|² underflows to 0) agrees: the tolerance scales with |c|."""
    inertia = (0.21752333756545103, 0.0, 0.0, 0.21752333756545103, 0.0, 0.21752333756545103)
    l1 = link("l1", mass=3.4803734010472165, inertia=inertia, com=com)
    text = robot(link("base", inertial=False), l1, joint("j1", "base", "l1"))
    check_agreement(checked(text), pin.buildModelFromXML(text))


@settings(max_examples=25, deadline=None)
@given(random_chain_urdf())
def test_random_chains_agree(text):
    """Random serial chains (random origins, axes, inertias, joint kinds) agree with Pinocchio's build."""
    check_agreement(checked(text), pin.buildModelFromXML(text))


def test_a_dropped_inertial_is_named_with_both_masses():
    """A model whose l2 inertial was dropped: 'Pinocchio read link 'l2' with mass 0 kg, the file says 2.0458 kg'."""
    err = disagreement(arm(mass="2.0458"), arm(mass="0"))
    assert "Pinocchio read link 'l2' with mass 0 kg, the file says 2.0458 kg" in str(err) and err.link == "l2"


def test_a_misread_welded_link_is_the_one_named():
    """A welded tool read with another mass is named (not the body's first link)."""
    err = disagreement(WELDED, WELDED.replace('<mass value="0.5"/>', '<mass value="0.25"/>'))
    assert err.link == "tool" and "links l1, tool together" in str(err)


def test_a_misread_inertia_or_com_is_named():
    """The same mass with another inertia, or another centre of mass, names the link."""
    assert disagreement(arm(), arm(inertia=(0.2, 0, 0, 0.1, 0, 0.15))).link == "l2"
    assert "centre of mass" in str(disagreement(arm(), arm(com="0 0 -0.2")))


def test_misread_limits_dynamics_and_placements_name_the_joint():
    """An effort limit, a damping or a joint origin read otherwise names the joint and both values."""
    err = disagreement(arm(), arm().replace('effort="10"', 'effort="0"', 1))
    assert err.joint == "j1" and "effort limit 0, the file says 10" in str(err)
    damped = arm().replace("</joint>", '<dynamics damping="0.5"/></joint>', 1)
    assert "damping 0, the file says 0.5" in str(disagreement(damped, arm()))
    err = disagreement(arm(), arm().replace('xyz="0 0 -0.3"', 'xyz="0 0 -0.4"', 1))
    assert err.joint == "j1" and "placed joint 'j1'" in str(err)


def test_other_joints_are_named():
    """A model with another joint set (a mimic built as independent, a missing joint) names the joint."""
    err = disagreement(arm(), arm().replace('name="j2"', 'name="k2"'))
    assert "only the file: j2" in str(err) and "only Pinocchio: k2" in str(err)


def test_a_mimic_built_as_an_independent_joint_is_named():
    """Checked with mimic joints, built without: the mimic joint's kind differs."""
    text = robot(
        link("base", inertial=False),
        link("l1"),
        link("l2"),
        joint("j1", "base", "l1"),
        joint("j2", "base", "l2", extra='<mimic joint="j1"/>'),
    )
    with pytest.raises(RobotFileError, match="'j2' as JointModelRY, the file says revolute"):
        check_agreement(checked(text, mimic=True), pin.buildModelFromXML(text, mimic=False))


def test_urdfdom_refusals_are_one_line_with_its_message():
    """An item the check does not read (a <calibration> number) refused by urdfdom: one line quoting urdfdom."""
    text = arm().replace("</joint>", '<calibration rising="x"/></joint>', 1)
    with pytest.raises(RobotFileError) as err:
        build_model(checked(text), None, mimic=True)
    assert "Pinocchio cannot load it" in str(err.value) and "(urdfdom: rising value (x) is not a valid float)" in str(
        err.value
    )
    assert "\n" not in str(err.value)


def test_urdfdom_messages_for_a_model_that_loads_are_warnings(tmp_path, capfd):
    """A visual urdfdom cannot read: the robot loads, its messages become warnings, nothing reaches stderr."""
    visual = '<visual><geometry><box size="1 1 abc"/></geometry></visual>'
    path = tmp_path / "r.urdf"
    path.write_text(arm().replace("</inertial></link>", "</inertial>" + visual + "</link>", 1))
    robot_ = load_robot(path)
    assert capfd.readouterr().err == ""
    assert any("Pinocchio's URDF parser: Could not parse visual element for Link [l1]" in w for w in robot_.warnings)
