"""Mimic joints (the Panda's fingers): built as Pinocchio mimic joints, whose dynamics are the constrained ones."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ctc.exceptions import RobotFileError
from ctc.robot import load_robot
from ctc.simulation import simulate

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


@pytest.fixture(scope="module")
def independent():
    return load_robot("panda", mimic=False)


def test_the_second_finger_mimics_the_first(panda, independent):
    """8 DoF with mimic joints (9 without); names per DoF and per configuration entry stay consistent."""
    assert (panda.nq, panda.nv, independent.nq, independent.nv) == (8, 8, 9, 9)
    assert panda.mimic_joints == {"panda_finger_joint2": "panda_finger_joint1"}
    assert panda.dof_names == panda.config_names == [*(f"panda_joint{i}" for i in range(1, 8)), FINGERS[0]]
    assert panda.joint_names[-1] == FINGERS[1] and len(panda.q_ref) == panda.nq
    assert panda.q_ref[-1] == independent.q_ref[-2]  # the SRDF posture, by joint name


def test_mimic_dynamics_are_the_constrained_independent_dynamics(panda, independent):
    """With q9 = q8 (T: 8 → 9 coordinates): M = Tᵀ M_ind T and τ = Tᵀ τ_ind, by crba and rnea (1e-12)."""
    t = np.vstack([np.eye(8), np.eye(8)[7]])  # (9, 8): finger 2 = finger 1
    rng = np.random.default_rng(5)
    lower, upper = panda.position_limits()
    for _ in range(3):
        q = rng.uniform(lower, upper)
        v, a = rng.normal(size=8), rng.normal(size=8)
        m = pin.crba(panda.model, panda.data(), q)
        m_ind = pin.crba(independent.model, independent.data(), t @ q)
        np.testing.assert_allclose(m, t.T @ m_ind @ t, rtol=0, atol=1e-12)
        tau = pin.rnea(panda.model, panda.data(), q, v, a)
        tau_ind = pin.rnea(independent.model, independent.data(), t @ q, t @ v, t @ a)
        np.testing.assert_allclose(tau, t.T @ tau_ind, rtol=0, atol=1e-12)


def test_the_fingers_stay_equal_under_crba_forward_dynamics(panda, independent):
    """100 RK4 steps of a = M⁻¹(τ − h) (crba, nonLinearEffects) move finger 1; finger 2 follows it exactly.

    Every joint frame of the mimic model at q is where the independent model puts it with
    finger 2 = finger 1 (to 1e-12 m).
    """
    model, data = panda.model, panda.data()
    q, v, dt = panda.q_ref.copy(), np.zeros(panda.nv), 1e-3
    tau = pin.computeGeneralizedGravity(model, data, q) + 0.5

    def accel(q, v):
        m = pin.crba(model, data, q)
        return np.linalg.solve(m, tau - pin.nonLinearEffects(model, data, q, v))

    for _ in range(100):
        k1v, k1a = v, accel(q, v)
        k2v, k2a = v + dt / 2 * k1a, accel(pin.integrate(model, q, dt / 2 * k1v), v + dt / 2 * k1a)
        k3v, k3a = v + dt / 2 * k2a, accel(pin.integrate(model, q, dt / 2 * k2v), v + dt / 2 * k2a)
        k4v, k4a = v + dt * k3a, accel(pin.integrate(model, q, dt * k3v), v + dt * k3a)
        q = pin.integrate(model, q, dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))
        v = v + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
    assert abs(q[-1] - panda.q_ref[-1]) > 1e-6  # the finger moved
    data_ind = independent.data()
    pin.forwardKinematics(model, data, q)
    pin.forwardKinematics(independent.model, data_ind, np.append(q, q[-1]))
    for name in FINGERS:
        mine = data.oMi[model.getJointId(name)]
        theirs = data_ind.oMi[independent.model.getJointId(name)]
        np.testing.assert_allclose(mine.homogeneous, theirs.homogeneous, rtol=0, atol=1e-12)


def test_ctc_simulates_the_panda_with_its_mimic_fingers():
    """The 8-DoF Panda with its mimic finger simulates in both engines alike (1e-12), and CTC tracks it.

    Forward dynamics by CRBA and a dense solve: Pinocchio's ABA refuses mimic joints.
    """
    robot = load_robot("panda")
    assert robot.nv == 8 and robot.mimic_joints
    runs = [simulate(robot, duration=0.3, engine=engine) for engine in ("python", "kernel")]
    assert [r.info.engine for r in runs] == ["python", "kernel"]
    for name in ("q", "v", "tau", "e"):
        a, b = getattr(runs[0], name), getattr(runs[1], name)
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(a))), name
    assert np.all(np.isfinite(runs[1].q)) and np.max(runs[1].max_abs_error()) < 1e-8


def test_locking_the_first_finger_locks_its_mimic_too():
    """--lock panda_finger_joint1 alone locks finger 2 as well (Pinocchio cannot keep a mimic of a locked joint)."""
    arm = load_robot("panda", lock=[FINGERS[0]])
    assert arm.nv == 7 and arm.locked_joints == tuple(FINGERS)
    assert arm.geometry_model().ngeoms > 5


def test_locking_only_the_mimic_joint_keeps_the_first_finger():
    """--lock panda_finger_joint2 leaves finger 1 as an independent DoF (8 → 8 − 0 DoF, 7 joints + 1 finger)."""
    robot = load_robot("panda", lock=[FINGERS[1]])
    assert robot.nv == 8 and robot.mimic_joints == {}


def test_a_locked_fixed_joint_is_said_to_be_fixed():
    """Locking a joint that is fixed in the URDF says so (not 'no such joint')."""
    with pytest.raises(RobotFileError, match="'panda_joint8': it is fixed in the URDF"):
        load_robot("panda", lock=["panda_joint8"])
