"""The MuJoCo anchors solve the problem ctc solves: the tight C loop, the loose one, the rollout's callback."""

from __future__ import annotations

import mujoco  # in the test extra
import numpy as np
import pinocchio as pin
import pytest

from ctc.bench.chain import chain_model
from ctc.bench.forward_dynamics import chain_robot as chain_from_urdf
from ctc.bench.mujoco import mjcf_from_model
from ctc.bench.mujoco_c import MujocoC, build_library
from ctc.bench.rollout import INITIAL_ERROR, MujocoRollout
from ctc.controller import PAPER_KD, PAPER_KP
from ctc.robot import load_robot
from ctc.simulation import default_controller, default_trajectory, simulate

DT = 1e-3


@pytest.fixture(scope="module")
def loops(tmp_path_factory: pytest.TempPathFactory) -> MujocoC:
    return MujocoC(build_library(tmp_path_factory.mktemp("mujoco-loops")))


def _rigid(name: str):
    robot = load_robot(name, lock=["panda_finger_joint1", "panda_finger_joint2"] if name == "panda" else [])
    robot.model.damping[:] = 0.0
    robot.model.friction[:] = 0.0
    return robot


def _c_run(loops: MujocoC, robot, duration: float, continuous: bool, tight: bool, q_offset: float = 0.0):
    """One C loop from q_des(0) + offset, paper gains; its final (q, v)."""
    model = mujoco.MjModel.from_xml_string(mjcf_from_model(robot.model, DT))
    data = mujoco.MjData(model)
    n = round(duration / DT)
    s = default_trajectory(robot).sample(np.arange(2 * n + 1) * (DT / 2))
    loops.set_desired(s.q, s.v, s.a, DT)
    gains = np.full(robot.nv, PAPER_KP), np.full(robot.nv, PAPER_KD)
    loops.run(model, data, s.q[0] + q_offset, s.v[0], *gains, n, continuous, tight)
    return MujocoC.end(data)


@pytest.mark.parametrize("name", ["two_link", "panda"])
@pytest.mark.parametrize("continuous", [False, True])
def test_tight_loop_ends_where_the_loose_loop_and_ctc_end(loops, name, continuous):
    """Tight (M y + bias) and loose (mj_inverse) C loops and ctc's kernel end in one state (1e-6), from an error."""
    robot = _rigid(name)
    duration, offset = 0.5, 0.05
    tight = _c_run(loops, robot, duration, continuous, True, offset)
    loose = _c_run(loops, robot, duration, continuous, False, offset)
    ours = simulate(robot, default_controller(robot), default_trajectory(robot), duration=duration, dt=DT,
                    control_period=None if continuous else DT, initial_error=offset, engine="kernel")  # fmt: skip
    for theirs in (tight, loose):
        assert np.max(np.abs(theirs.q - ours.q[-1])) <= 1e-6
        assert np.max(np.abs(theirs.v - ours.v[-1])) <= 1e-6
    assert np.max(np.abs(tight.q - loose.q)) <= 1e-6 and np.max(np.abs(tight.v - loose.v)) <= 1e-6


def test_sampled_and_continuous_c_loops_differ_as_ctcs_do(loops):
    """The tight loop's zero-order hold is a hold: its end differs from the continuous loop's as ctc's two do."""
    robot = _rigid("two_link")
    ends = {c: _c_run(loops, robot, 0.5, c, True, 0.1) for c in (False, True)}
    ours = {
        c: simulate(robot, default_controller(robot), default_trajectory(robot), duration=0.5, dt=DT,
                    control_period=None if c else DT, initial_error=0.1, engine="kernel").v[-1]
        for c in (False, True)
    }  # fmt: skip
    gap = np.max(np.abs(ours[False] - ours[True]))
    assert gap > 1e-5  # the two modes are told apart ...
    assert np.max(np.abs((ends[False].v - ends[True].v) - (ours[False] - ours[True]))) <= 1e-3 * gap  # ... alike


def test_rollout_callback_closes_the_loop(loops):
    """mujoco.rollout with the C callback ends where the tight C loop ends, per case's gains; without it, elsewhere."""
    kp, kd = np.array([10.0, 40.0, 160.0]), np.array([2.0, 12.6, 26.0])
    side = MujocoRollout(loops, kp, kd, 0.3, DT)
    try:
        ends, rms = side.run()
        tight = np.array([side.tight_end(i) for i in range(len(kp))])
        mujoco.mj_resetCallbacks()  # no callback: zero torque (the open loop)
        state, _ = side.pool.rollout(side.model, side.data, side.initial, nstep=side.n)
    finally:
        side.close()
    assert np.max(np.abs(ends - tight)) <= 1e-12
    assert np.min(np.abs(np.diff(rms[:, 0]))) > 1e-6  # each case ran its own gains
    assert np.max(np.abs(state[:, -1, 1:] - ends)) > 1e-2  # the open loop ends elsewhere
    assert rms.shape == (3, 2) and np.all(rms > 0) and np.all(rms <= INITIAL_ERROR)


def test_rollout_errors_equal_ctc_simulate(loops):
    """The rollout's RMS error per case equals ctc.simulate's for the same gains and initial error (1e-6)."""
    from ctc.controller import ComputedTorque
    from ctc.gains import Gains

    kp, kd = np.array([20.0, 90.0]), np.array([5.0, 19.0])
    side = MujocoRollout(loops, kp, kd, 0.3, DT)
    try:
        _, rms = side.run()
    finally:
        side.close()
    robot = load_robot("two_link")
    for i in range(len(kp)):
        ctrl = ComputedTorque(robot, Gains.from_values(kp[i], kd[i], robot.nv))
        r = simulate(robot, ctrl, default_trajectory(robot), duration=0.3, dt=DT, initial_error=INITIAL_ERROR)
        assert np.max(np.abs(rms[i] - r.rms_error())) <= 1e-6


def test_chain_model_equals_the_urdf_chain(rng):
    """The chain built as a pin.Model has the dynamics of the same chain written as URDF and loaded (1e-12)."""
    built, loaded = chain_model(6), chain_from_urdf(6).model
    assert built.nv == loaded.nv == 6
    bd, ld = built.createData(), loaded.createData()
    for _ in range(20):
        q, v, a = (rng.uniform(-2, 2, 6) for _ in range(3))
        assert np.max(np.abs(pin.crba(built, bd, q) - pin.crba(loaded, ld, q))) <= 1e-12
        assert np.max(np.abs(pin.rnea(built, bd, q, v, a) - pin.rnea(loaded, ld, q, v, a))) <= 1e-12


def test_chain_mjcf_has_pinocchios_dynamics(rng):
    """The 30-joint chain's MJCF (the bench's writer) has Pinocchio's inverse dynamics (1e-9) at random states."""
    model = chain_model(30)
    m = mujoco.MjModel.from_xml_string(mjcf_from_model(model))
    d, pd = mujoco.MjData(m), model.createData()
    for _ in range(10):
        q, v, a = rng.uniform(-1, 1, 30), rng.uniform(-1, 1, 30), rng.uniform(-3, 3, 30)
        d.qpos[:], d.qvel[:], d.qacc[:] = q, v, a
        mujoco.mj_inverse(m, d)
        assert np.max(np.abs(d.qfrc_inverse - pin.rnea(model, pd, q, v, a))) <= 1e-9


def test_c_loop_refuses_a_model_that_does_not_fit(loops):
    """A run longer than the desired samples, or gains of the wrong length, is refused by name, not run."""
    from ctc.exceptions import CtcError

    robot = _rigid("two_link")
    model = mujoco.MjModel.from_xml_string(mjcf_from_model(robot.model, DT))
    data = mujoco.MjData(model)
    s = default_trajectory(robot).sample(np.arange(21) * (DT / 2))  # 10 steps
    loops.set_desired(s.q, s.v, s.a, DT)
    gains = np.full(2, PAPER_KP), np.full(2, PAPER_KD)
    with pytest.raises(CtcError, match="does not fit"):
        loops.run(model, data, s.q[0], s.v[0], *gains, 11, False, True)
    with pytest.raises(CtcError, match="kp, kd"):
        loops.run(model, data, s.q[0], s.v[0], np.ones(3), gains[1], 10, False, True)
