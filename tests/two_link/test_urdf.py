"""The generated URDF of the paper's arm: committed file up to date, conventions as documented."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import yourdfpy

from ctc.robot import two_link_urdf_path
from ctc.two_link.params import TABLE1
from ctc.two_link.urdf import EFFORT_LIMIT_NM, TOOL_FRAME, two_link_urdf_text

ROOT = Path(__file__).resolve().parents[2]


def test_committed_urdf_equals_generator_output(tmp_path):
    """scripts/make_two_link_urdf.py regenerates robots/two_link.urdf byte for byte."""
    out = tmp_path / "two_link.urdf"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "make_two_link_urdf.py"), "--out", str(out)], check=True)
    assert out.read_text() == two_link_urdf_path().read_text()
    assert out.read_text() == two_link_urdf_text()


def test_links_hang_down_at_zero(two_link):
    """At q = 0 the tool frame is l1 + l2 straight below joint 1; at q1 = π/2 it is level with it."""
    model, data = two_link.model, two_link.data()
    fid = model.getFrameId(TOOL_FRAME)
    for q, expected in (
        (np.zeros(2), [0, 0, -(TABLE1.l1 + TABLE1.l2)]),
        (np.array([np.pi / 2, 0.0]), [-(TABLE1.l1 + TABLE1.l2), 0, 0]),
    ):
        pin.framesForwardKinematics(model, data, q)
        assert np.allclose(data.oMf[fid].translation, expected, atol=1e-12)


def test_inertias_are_physically_valid():
    """Each link's inertia is positive, obeys the triangle inequality, and has I about the joint axis."""
    urdf = yourdfpy.URDF.load(str(two_link_urdf_path()), build_scene_graph=False, load_meshes=False)
    links = {link.name: link for link in urdf.robot.links}
    for name, mass, inertia_axis in (("link1", TABLE1.m1, TABLE1.I1), ("link2", TABLE1.m2, TABLE1.I2)):
        inertial = links[name].inertial
        assert inertial.mass == mass
        ev = np.linalg.eigvalsh(inertial.inertia)
        assert np.all(ev > 0)
        assert ev[0] + ev[1] >= ev[2]
        assert inertial.inertia[1, 1] == inertia_axis


def test_limits_are_written(two_link):
    """Both joints carry the documented effort limit and a finite position range."""
    assert np.all(two_link.effort_limits() == EFFORT_LIMIT_NM)
    lower, upper = two_link.position_limits()
    assert np.all(np.isfinite(lower)) and np.all(upper > lower)
