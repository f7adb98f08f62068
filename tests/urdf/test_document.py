"""The URDF as Pinocchio's parser reads it: where lxml and urdfdom would see different documents, refused.

Each case is first shown to be a real disagreement (Pinocchio builds another robot
from the text than lxml reads), then refused by the check with one line naming the
item; and ``load_robot`` never builds the misread robot.
"""

from __future__ import annotations

import pinocchio as pin
import pytest
from urdf_text import arm, joint, link, robot

from ctc.exceptions import RobotFileError
from ctc.robot import load_robot
from ctc.urdf.parse import parse_urdf
from ctc.urdf.validation import validate_urdf_text

EVIL = (
    "<robot name='evil'><link name='base'/><link name='x'/>"
    "<joint name='e1' type='continuous'><parent link='base'/><child link='x'/></joint></robot>"
)


def refused(text: str, **kwargs: object) -> RobotFileError:
    with pytest.raises(RobotFileError) as info:
        validate_urdf_text(text, **kwargs)
    assert "\n" not in str(info.value)
    return info.value


def pinocchio_mass(text: str, link_index: int = 2) -> float:
    """The mass Pinocchio gives body ``link_index`` of the arm (stderr of urdfdom aside)."""
    return float(pin.buildModelFromXML(text).inertias[link_index].mass)


# ------------------------------------------------------------ the DTD


def test_entity_in_a_mass_is_a_real_disagreement_and_refused():
    """&m; (an internal entity, 2.0 to lxml) is dropped by urdfdom (mass 0); the DOCTYPE is refused."""
    text = '<!DOCTYPE robot [<!ENTITY m "2.0">]>' + arm(mass="&m;")
    assert pinocchio_mass(text) == 0.0
    err = refused(text)
    assert "DOCTYPE" in str(err) and "entities" in str(err)


def test_robot_hidden_in_the_dtd_is_a_real_disagreement_and_refused():
    """A DTD can hide a second <robot> that only Pinocchio reads; refused."""
    text = '<!DOCTYPE robot [ <!ENTITY e "> ' + EVIL + ' "> ]>' + arm()
    assert list(pin.buildModelFromXML(text).names) == ["universe", "e1"]
    assert "DOCTYPE" in str(refused(text))


def test_a_plain_doctype_is_refused_too():
    """Even a DOCTYPE without entities is refused (urdfdom reads no DTD at all)."""
    assert "DOCTYPE" in str(refused("<!DOCTYPE robot>" + arm()))


def test_two_root_robots_are_named():
    """Two <robot> elements one after the other: 'a second root element', not a bare XML error."""
    err = refused(arm() + arm())
    assert "second root element" in str(err) and "one <robot> per file" in str(err)


def test_load_robot_refuses_the_doctype_before_pinocchio(tmp_path):
    """load_robot on the entity file raises RobotFileError (and builds nothing)."""
    path = tmp_path / "entity.urdf"
    path.write_text('<!DOCTYPE robot [<!ENTITY m "2.0">]>' + arm(mass="&m;"))
    with pytest.raises(RobotFileError, match="DOCTYPE"):
        load_robot(path)


def test_other_encodings_are_refused():
    """A Latin-1 file is refused: urdfdom reads UTF-8 only (names with 'é' would differ)."""
    text = '<?xml version="1.0" encoding="ISO-8859-1"?>' + arm().replace('"l1"', '"lé"')
    err = refused(text.encode("latin-1"))
    assert "ISO-8859-1" in str(err) and "UTF-8" in str(err)


# ------------------------------------------------------------ numbers


def test_trailing_blank_in_a_mass_is_a_real_disagreement_and_refused():
    """A mass '2.0458 ': urdfdom drops the inertial (mass 0); the check names the link and what to write."""
    text = arm(mass="2.0458 ")
    assert pinocchio_mass(text) == 0.0
    err = refused(text)
    assert err.link == "l2" and "'2.0458 '" in str(err) and "blank after the number" in str(err)
    assert "write '2.0458'" in str(err) and "drop the link's whole <inertial>" in str(err)


def test_non_breaking_space_in_ixx_is_refused_by_name():
    """An ixx of 0.1 and a no-break space: Python's float() reads it, urdfdom not; the check names the character."""
    inertia = ("0.1\u00a0", 0, 0, 0.1, 0, 0.01)
    text = arm(inertia=inertia)
    assert not pin.buildModelFromXML(text).inertias[2].inertia.any()  # urdfdom zeroes the whole inertia
    err = refused(text)
    assert err.link == "l2" and "ixx" in str(err) and "no-break space" in str(err) and "U+00A0" in str(err)


def test_leading_blank_is_read_by_both_and_accepted():
    """A mass ' 2.0' (a blank before): urdfdom reads 2.0 too, so it passes."""
    text = arm(mass=" 2.0")
    assert pinocchio_mass(text) == 2.0
    assert validate_urdf_text(text) == []


def test_literal_tab_after_a_mass_is_seen_although_xml_turns_it_into_a_blank():
    """A literal tab after a mass (lxml reads a blank there, urdfdom the tab) is refused, showing the tab."""
    text = arm(mass="2.0\t")
    assert pinocchio_mass(text) == 0.0
    err = refused(text)
    assert "'2.0\\t'" in str(err) and err.link == "l2"


def test_blank_after_a_limit_names_the_joint():
    """An effort '10 ' (urdfdom refuses the whole file, 15 lines) is one line naming the joint."""
    err = refused(arm().replace('effort="10"', 'effort="10 "', 1))
    assert err.joint == "j1" and "refuse the file" in str(err)


@pytest.mark.parametrize(
    ("where", "old", "new"),
    [
        ("joint 'j1' <origin> xyz", 'xyz="0 0 -0.3"', 'xyz="0\t0 -0.3"'),
        ("joint 'j1' <origin> xyz", 'xyz="0 0 -0.3"', 'xyz="0 0\n-0.3"'),
        ("link 'l1' <origin> xyz", '<origin xyz="0 0 -0.1"/>', '<origin xyz="0\r\n0 -0.1"/>'),
    ],
)
def test_tabs_and_line_breaks_inside_vectors_are_one_line(where, old, new):
    """A tab or line break between vector numbers is refused in one line naming the item and its line.

    urdfdom refuses the file for a joint's origin (with many lines of output) and drops
    the inertial for an inertial's origin.
    """
    text = arm().replace(old, new, 1)
    if where.startswith("joint"):
        with pytest.raises(ValueError):
            pin.buildModelFromXML(text)
    else:
        assert pinocchio_mass(text, 1) == 0.0
    err = refused(text)
    assert str(err).count("\n") == 0 and where in str(err) and "separates numbers" in str(err)
    assert "(line " in str(err)


def test_tab_in_a_visual_origin_is_refused_too():
    """A vector that the check does not otherwise read (a visual's origin) is refused the same way."""
    visual = '<visual><origin xyz="0\t0 0"/><geometry><box size="1 1 1"/></geometry></visual>'
    err = refused(arm().replace("</inertial></link>", "</inertial>" + visual + "</link>", 1))
    assert "link 'l1' <origin> xyz" in str(err) and err.link == "l1"


def test_line_breaks_between_attributes_are_fine():
    """Attributes on several lines (the usual layout) pass, and the values are read."""
    text = arm().replace('<limit lower="-3" upper="3"', '<limit\n  lower="-3"\n\tupper="3"', 1)
    assert validate_urdf_text(text) == []
    assert parse_urdf(text, "x").joints[0].limit.upper == 3.0


# ------------------------------------------------------------ xacro


def test_a_xacro_file_gets_the_command_that_expands_it(tmp_path):
    """xacro:include/macro elements: 'this is a xacro file ... expand it first with `xacro FILE > robot.urdf`'."""
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(
        '<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:include filename="a.xacro"/>'
        '<xacro:macro name="m" params="p"><link name="${p}"/></xacro:macro></robot>'
    )
    with pytest.raises(RobotFileError) as err:
        load_robot(path)
    assert "this is a xacro file (xacro:include/macro found)" in str(err.value)
    assert "`xacro arm.urdf.xacro > robot.urdf`" in str(err.value)


def test_xacro_substitutions_alone_are_named():
    """${...} in an attribute, without xacro elements, is named as xacro too."""
    assert "${...} substitutions" in str(refused(arm(mass="${m}")))


def test_an_expanded_urdf_keeping_the_xacro_namespace_passes():
    """The xacro tool leaves xmlns:xacro on the <robot> it writes: no reason to refuse."""
    text = arm().replace('<robot name="r">', '<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">')
    assert validate_urdf_text(text) == []


def test_a_default_namespace_is_ignored_like_urdfdom():
    """<robot xmlns="..."> reads as without a namespace (urdfdom ignores it)."""
    text = robot(link("base", inertial=False), link("l1"), joint("j1", "base", "l1"))
    assert validate_urdf_text(text.replace('<robot name="r">', '<robot name="r" xmlns="http://x.org/urdf">')) == []
