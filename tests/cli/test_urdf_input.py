"""The URDF messages through the ``ctc`` command: exit 2 and one stderr line naming the item (a smoke test each).

The library-level tests are in test_urdf_*.py and test_robot*.py; here each message is
checked once to reach the user as one line (no urdfdom output, no traceback).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from urdf_text import arm, rotated

from ctc.bench.urdf_check import comb_urdf
from ctc.cli import main
from ctc.robot import two_link_urdf_path


def one_error_line(capfd, argv: list[str]) -> str:
    code = main(argv)
    err = capfd.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip() and ": warning: " not in ln]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def check(capfd, tmp_path: Path, text: str, *extra: str) -> str:
    path = tmp_path / "r.urdf"
    path.write_text(text)
    return one_error_line(capfd, ["check", "--robot", str(path), *extra])


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('<!DOCTYPE robot [<!ENTITY m "2.0">]>' + arm(mass="&m;"), "has a <!DOCTYPE>"),
        (arm() + arm(), "a second root element"),
        (arm(mass="2.0458 "), "link 'l2' mass: '2.0458 ' has a blank after the number"),
        (arm(inertia=("0.1\u00a0", 0, 0, 0.1, 0, 0.01)), "no-break space"),
        (arm().replace('xyz="0 0 -0.3"', 'xyz="0\t0 -0.3"', 1), "separates numbers with a tab"),
        (arm().replace('effort="10"', 'effort="-10"', 1), "joint 'j1' <limit> effort must be ≥ 0"),
        (arm().replace('upper="3"', 'upper="1e300"', 1), "joint 'j1' <limit> upper 1e+300 is beyond"),
        (arm().replace('velocity="5"', 'velocity="1e-300"', 1), "joint 'j1' <limit> velocity 1e-300 is below"),
        (arm(mass="1e-12", inertia=(1e-13, 0, 0, 1e-13, 0, 1e-14)), "numerically singular"),
        (arm(inertia=rotated((1.0, 1.0, 2.014))), "--balance-inertia"),
        (
            '<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:include filename="a"/></robot>',
            "this is a xacro file (xacro:include found): expand it first with `xacro r.urdf > robot.urdf`",
        ),
    ],
)
def test_urdf_refusals_are_one_line(capfd, tmp_path, text, needle):
    """Each refused URDF gives exit 2 and one line naming the item."""
    assert needle in check(capfd, tmp_path, text)


def test_a_deep_tree_exits_2_instead_of_crashing(capfd, tmp_path):
    """One joint then 5 999 fixed ones: exit 2 and one line (Pinocchio alone would crash, signal 11)."""
    text = comb_urdf(6000, 1)
    assert "joints deep" in check(capfd, tmp_path, text)


def test_a_missing_package_dir_and_a_locked_fixed_joint(capfd, tmp_path):
    """--package-dir that does not exist, --lock on a fixed joint: one line each."""
    robot = str(two_link_urdf_path())
    line = one_error_line(capfd, ["check", "--robot", robot, "--package-dir", str(tmp_path / "nope")])
    assert "no such folder" in line
    line = one_error_line(capfd, ["check", "--robot", robot, "--lock", "tool_joint"])
    assert "it is fixed in the URDF" in line
