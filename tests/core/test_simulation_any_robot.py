"""The controller and simulator work unchanged on other robots: Panda, UR5, continuous joints, random chains."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from strategies import random_chain_urdf

from ctc.cli import main
from ctc.robot import load_robot
from ctc.simulation import simulate

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda", lock=PANDA_FINGERS)


@pytest.mark.parametrize("name", ["panda", "ur5", "double_pendulum_continuous"])
def test_exact_model_tracks_any_robot(name, panda):
    """Exact model, continuous control, 2 s of the default reach: |e| ≤ 1e-8 rad on every joint."""
    robot = panda if name == "panda" else load_robot(name)
    result = simulate(robot, duration=2.0)
    assert result.status == "completed"
    assert result.e.shape == (2001, robot.nv) and result.q.shape == (2001, robot.nq)
    assert np.max(np.abs(result.q_des[-1] - result.q_des[0])) > 0.05  # it really moves
    assert np.all(result.max_abs_error() <= 1e-8)


def test_continuous_joints_keep_unit_cos_sin_pairs():
    """A continuous joint's configuration stays on the unit circle (pin.integrate, not q + v dt)."""
    robot = load_robot("double_pendulum_continuous")
    assert robot.nq == 4 and robot.nv == 2
    result = simulate(robot, duration=1.0, initial_error=0.3)
    radius = np.hypot(result.q[:, 0::2], result.q[:, 1::2])
    assert np.allclose(radius, 1.0, atol=1e-12)
    assert np.allclose(result.e[0], -0.3)


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)
@given(text=random_chain_urdf())
def test_exact_model_tracks_random_chains(tmp_path, text):
    """Random serial chains (1–7 revolute joints): |e| ≤ 1e-8 rad over 2 s."""
    path = tmp_path / "chain.urdf"
    path.write_text(text)
    robot = load_robot(path)
    result = simulate(robot, duration=2.0, dt=2e-3)
    assert np.all(result.max_abs_error() <= 1e-8)


@pytest.mark.slow
def test_cli_simulates_the_panda_with_fingers_locked(tmp_path):
    """`ctc simulate --robot panda --lock fingers --duration 2` writes the same outputs as the paper run."""
    out = tmp_path / "panda"
    argv = [
        "simulate",
        "--robot",
        "panda",
        "--lock",
        ",".join(PANDA_FINGERS),
        "--duration",
        "2",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robot"] == "panda" and len(summary["max_abs_error_rad"]) == 7
    assert max(summary["max_abs_error_rad"]) <= 1e-8
    for name in ("positions.png", "velocities.png", "errors.png", "torques.png", "record.parquet", "config.toml"):
        assert (out / name).stat().st_size > 0
