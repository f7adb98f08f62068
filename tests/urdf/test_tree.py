"""The kinematic tree: a bounded depth before Pinocchio reads it, and mimics checked against Pinocchio's order."""

from __future__ import annotations

import subprocess
import sys

import pinocchio as pin
import pytest
from urdf_text import joint, link, robot

from ctc.exceptions import RobotFileError
from ctc.robot import load_robot
from ctc.urdf.parse import parse_urdf
from ctc.urdf.tree import MAX_TREE_DEPTH, check_tree, pinocchio_order
from ctc.urdf.validation import validate_urdf_text


def deep_chain(n: int) -> str:
    """One revolute joint, then n − 1 fixed joints, each link 1 kg."""
    items = [link("base", inertial=False)]
    for i in range(1, n + 1):
        items.append(link(f"l{i}"))
        kind = "revolute" if i == 1 else "fixed"
        items.append(joint(f"j{i}", "base" if i == 1 else f"l{i - 1}", f"l{i}", kind=kind, xyz="0 0 0.01"))
    return robot(*items)


def test_a_tree_past_the_depth_limit_is_refused_before_pinocchio(tmp_path, monkeypatch):
    """One joint then 5 999 fixed ones (Pinocchio would crash): refused by name, Pinocchio never called."""
    path = tmp_path / "deep.urdf"
    path.write_text(deep_chain(6000))
    monkeypatch.setattr(pin, "buildModelFromUrdf", lambda *a, **k: pytest.fail("Pinocchio was called"))
    with pytest.raises(RobotFileError) as err:
        load_robot(path)
    assert f"more than {MAX_TREE_DEPTH} joints deep" in str(err.value) and err.value.link == f"l{MAX_TREE_DEPTH + 1}"


def test_the_depth_limit_itself_passes():
    """A chain exactly MAX_TREE_DEPTH joints deep passes the check."""
    assert validate_urdf_text(deep_chain(MAX_TREE_DEPTH)) == []


@pytest.mark.slow
def test_the_limit_is_well_below_where_pinocchio_crashes(tmp_path):
    """Pinocchio loads a 3 600-deep chain here and crashes (signal 11) on a 6 000-deep one: the limit is < 1/3 of it."""
    code = "import sys, pinocchio as pin; pin.buildModelFromUrdf(sys.argv[1])"
    results = {}
    for n in (3600, 6000):
        path = tmp_path / f"deep{n}.urdf"
        path.write_text(deep_chain(n))
        results[n] = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True).returncode
    assert results == {3600: 0, 6000: -11}
    assert 3 * MAX_TREE_DEPTH < 3600


def test_pinocchio_order_is_depth_first_with_siblings_by_name():
    """The order of pinocchio_order is the order of model.names (urdfdom sorts a link's child joints by name)."""
    text = robot(
        link("base", inertial=False),
        *(link(n) for n in ("a", "b", "c", "d", "e")),
        joint("zeta", "base", "a"),
        joint("alpha", "base", "b"),
        joint("mid", "base", "c"),
        joint("k_z", "a", "d"),
        joint("k_a", "b", "e"),
    )
    urdf = parse_urdf(text, "x")
    check_tree(urdf)
    assert [j.name for j in pinocchio_order(urdf)] == list(pin.buildModelFromXML(text).names)[1:]


def mimic_arm(target: str, *, name: str = "j3", kind: str = "revolute", j2_kind: str = "revolute") -> str:
    return robot(
        link("base", inertial=False),
        link("l1"),
        link("l2"),
        link("l3"),
        joint("j1", "base", "l1"),
        joint("j2", "l1", "l2", kind=j2_kind),
        joint(name, "l1", "l3", kind=kind, xyz="0 0.1 -0.3", extra=f'<mimic joint="{target}" multiplier="-1"/>'),
    )


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        (mimic_arm("ghost"), ["'j3' mimics joint 'ghost', which does not exist"]),
        (mimic_arm("j3"), ["cannot mimic itself"]),
        (mimic_arm("j2", j2_kind="fixed"), ["cannot mimic a fixed joint"]),
        (mimic_arm("j2", kind="continuous"), ["a continuous joint cannot mimic a revolute one"]),
        (mimic_arm("j2", name="a3"), ["'a3' mimics joint 'j2', which Pinocchio builds after it"]),
    ],
)
def test_bad_mimics_name_both_joints(text, needles):
    """A mimic of a missing, own, fixed, other-sized or later-built joint names both joints (Pinocchio refuses each)."""
    with pytest.raises(ValueError):
        pin.buildModelFromXML(text, mimic=True)
    with pytest.raises(RobotFileError) as err:
        validate_urdf_text(text)
    assert all(n in str(err.value) for n in needles) and "\n" not in str(err.value)


def test_a_mimic_of_a_mimic_is_refused():
    """j3 mimics j2, which mimics j1: refused, pointing at j1 (Pinocchio refuses it too)."""
    text = robot(
        link("base", inertial=False),
        link("l1"),
        link("l2"),
        link("l3"),
        joint("j1", "base", "l1"),
        joint("j2", "l1", "l2", extra='<mimic joint="j1"/>'),
        joint("j3", "l1", "l3", xyz="0 0.1 -0.3", extra='<mimic joint="j2"/>'),
    )
    with pytest.raises(ValueError):
        pin.buildModelFromXML(text, mimic=True)
    with pytest.raises(RobotFileError, match="itself a mimic of 'j1'"):
        validate_urdf_text(text)


def test_without_mimic_the_mimic_element_is_ignored():
    """mimic=False reads <mimic> joints as independent ones (as Pinocchio then builds them)."""
    assert validate_urdf_text(mimic_arm("ghost"), mimic=False) == []
