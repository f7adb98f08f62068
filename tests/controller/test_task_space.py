"""Computed torque in task space (issue 23): the frame's error obeys eq. (5) in task space, in both engines."""

import numpy as np
import pinocchio as pin
import pytest

import ctc
from ctc.controller.task_space import TaskSpace
from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.gains import Gains, gains_from_wn_zeta
from ctc.trajectories.task import Pose, TaskLine

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
UR5_Q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
KP, KD = 25.0, 8.0  # ω_n = 5 rad/s, ζ = 0.8


@pytest.fixture(scope="module")
def robots():
    return {
        "two_link": ctc.load_robot("two_link"),
        "ur5": ctc.load_robot("ur5"),
        "panda": ctc.load_robot("panda", lock=PANDA_FINGERS),
    }


def start_of(name, robot):
    """A non-singular start: the paper's arm bent, the UR5 in a usual pose, the Panda at its reference."""
    return {"two_link": np.array([0.4, 0.8]), "ur5": UR5_Q0, "panda": robot.q_ref}[name]


def axes_of(name):
    """The paper's arm moves in its x-z plane (joint axes along y): a planar position task on x and z."""
    return ("x", "z") if name == "two_link" else None


def frame_pose(model, frame, q):
    """The frame's pose by Pinocchio's forward kinematics (independent of the controller's code)."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    m = pin.updateFramePlacement(model, data, model.getFrameId(frame))
    return m.translation.copy(), m.rotation.copy()


def eq5(e0, t, kp=KP, kd=KD):
    """The solution of ë + K_d ė + K_p e = 0 from e(0) = e0, ė(0) = 0 (underdamped), shape (N, len(e0))."""
    wn = np.sqrt(kp)
    zeta = kd / (2 * wn)
    wd = wn * np.sqrt(1 - zeta**2)
    shape = np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    return shape[:, None] * np.asarray(e0)[None, :]


def position_run(robot, name, engine, posture=None, duration=1.0):
    """A position task along a line that starts 2.4 cm off the frame: the run, the controller, the path, the start."""
    axes = axes_of(name)
    m = 2 if axes else 3
    ctrl = TaskSpace(robot, Gains.from_values(KP, KD, m), axes=axes, posture_gains=posture)
    q0 = start_of(name, robot)
    p0, _ = frame_pose(robot.model, ctrl.frame, q0)
    offset = np.array([0.02, 0.01 if not axes else 0.0, -0.01])
    traj = TaskLine(
        end=list(p0 + np.array([0.05, -0.04 if not axes else 0.0, 0.03])), duration=0.6, start=list(p0 + offset)
    )
    res = ctc.simulate(robot, ctrl, traj, duration=duration, q0=q0, v0=np.zeros(robot.nv), engine=engine)
    return res, ctrl, traj


def task_position_error(robot, ctrl, traj, res):
    """p_des − p on the task axes at the record's rows, from forward kinematics."""
    rot0 = frame_pose(robot.model, ctrl.frame, res.q[0])[1]
    p_start = frame_pose(robot.model, ctrl.frame, start_of_q(res))[0]
    x = traj.task_sample(res.t, Pose(p_start, rot0))
    p = np.array([frame_pose(robot.model, ctrl.frame, q)[0] for q in res.q])
    return (x.p - p)[:, list(ctrl.rows)]


def start_of_q(res):
    return res.q[0]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_position_error_is_the_solution_of_eq5(robots, name):
    """Exact model, continuous control, non-singular: p_des − p equals the solution of eq. (5) from e(0) to 1e-8."""
    robot = robots[name]
    res, ctrl, traj = position_run(robot, name, "python")
    e = task_position_error(robot, ctrl, traj, res)
    assert np.max(np.abs(e[0])) > 0.01  # the run starts off the path
    assert np.max(np.abs(e - eq5(e[0], res.t))) < 1e-8
    assert res.info.task["axes"] == (["x", "z"] if name == "two_link" else ["x", "y", "z"])
    assert res.info.task_warnings == ()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
@pytest.mark.parametrize("engine", ["kernel", "generated"])
def test_compiled_engines_equal_the_python_loop(robots, name, engine):
    """The kernel (and on generated dynamics) gives the Python loop's record to 1e-12 on a position task."""
    robot = robots[name]
    ref, _, _ = position_run(robot, name, "python")
    out, _, _ = position_run(robot, name, engine)
    assert out.info.engine == engine
    if name == "two_link":  # "auto" takes the generated dynamics for the task-space law too, without a note
        auto, _, _ = position_run(robot, name, "auto")
        assert auto.info.engine == "generated" and auto.info.engine_note is None
    for key in ("q", "v", "tau"):
        assert np.max(np.abs(getattr(out, key) - getattr(ref, key))) <= 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["python", "kernel"])
def test_posture_gains_change_q_but_not_the_task_error(robots, engine):
    """Redundant Panda, position task: other posture gains move the joints, the task error is the same to 1e-10."""
    robot = robots["panda"]
    soft, ctrl, traj = position_run(robot, "panda", engine, posture=Gains.from_values(1.0, 2.0, 7))
    stiff, _, _ = position_run(robot, "panda", engine, posture=Gains.from_values(100.0, 20.0, 7))
    assert np.max(np.abs(soft.q - stiff.q)) > 1e-3
    e_soft = task_position_error(robot, ctrl, traj, soft)
    e_stiff = task_position_error(robot, ctrl, traj, stiff)
    assert np.max(np.abs(e_soft - e_stiff)) < 1e-10
    if engine == "kernel":  # and the kernel's record is the Python loop's
        ref, _, _ = position_run(robot, "panda", "python", posture=Gains.from_values(1.0, 2.0, 7))
        assert np.max(np.abs(soft.q - ref.q)) <= 1e-12 and np.max(np.abs(soft.tau - ref.tau)) <= 1e-12


def pose_run(robot, engine, moving):
    """UR5 pose task, gains of (ω_n, ζ) = (8 rad/s, 0.7), starting 0.19 rad off in orientation (and 1 cm)."""
    ctrl = TaskSpace(robot, gains_from_wn_zeta(8.0, 0.7), task="pose")
    p0, r0 = frame_pose(robot.model, ctrl.frame, UR5_Q0)
    start = Pose(p0 + np.array([0.01, 0.0, 0.0]), pin.exp3(np.array([0.15, -0.1, 0.05])) @ r0)
    end = start.vector()
    if moving:  # the target turns 0.6 rad about z meanwhile: e and ė are not parallel
        end = [
            *(np.array(end[:3]) + np.array([0.03, 0.0, 0.0])),
            *pin.log3(pin.exp3(np.array([0.0, 0.0, 0.6])) @ start.rot),
        ]
    traj = TaskLine(end=end, duration=1.0, start=start.vector())
    res = ctc.simulate(robot, ctrl, traj, duration=2.0, q0=UR5_Q0, v0=np.zeros(6), engine=engine)
    x = traj.task_sample(res.t, Pose(p0, r0))
    e_rot = np.array(
        [pin.log3(rd @ frame_pose(robot.model, ctrl.frame, q)[1].T) for rd, q in zip(x.rot, res.q, strict=True)]
    )
    return res, e_rot


def design_settling(wn, zeta, band=0.02):
    """The exact 2 % settling time of eq. (5) from e(0), ė(0) = 0, on a fine grid (PITFALLS: not 4/(ζω_n))."""
    t = np.linspace(0, 3, 300001)
    r = np.abs(eq5([1.0], t, wn**2, 2 * zeta * wn)[:, 0])
    return t[np.nonzero(r > band)[0][-1] + 1]


def measured_settling(t, e, band=0.02):
    n = np.linalg.norm(e, axis=1)
    return t[np.nonzero(n > band * n[0])[0][-1] + 1]


@pytest.mark.slow
def test_pose_task_orientation_error_decays_as_designed(robots):
    """Pose task: the orientation error settles as (ω_n, ζ) design it.

    A fixed target from rest keeps e_R and ω on one axis, where d/dt log₃ is exact: e_R follows eq. (5) to 1e-8.
    A turning target makes e_R and ė not parallel; then d/dt log₃(R_des Rᵀ) = ω_des − ω only to first order in
    |e_R| (the Jacobian of log₃ is I + [e_R]×/2 + ...): with |e_R(0)| = 0.19 rad the 2 % settling time agrees
    with the design to 5 % (measured: 0.8 %) and the response to 5 % of e_R(0) (measured: 2.3 %).
    """
    robot = robots["ur5"]
    res, e_rot = pose_run(robot, "kernel", moving=False)
    assert np.max(np.abs(e_rot - eq5(e_rot[0], res.t, 64.0, 11.2))) < 1e-8
    res, e_rot = pose_run(robot, "kernel", moving=True)
    design = design_settling(8.0, 0.7)
    assert measured_settling(res.t, e_rot) == pytest.approx(design, rel=0.05)
    dev = np.max(np.abs(e_rot - eq5(e_rot[0], res.t, 64.0, 11.2)))
    assert 1e-4 < dev < 0.05 * np.linalg.norm(e_rot[0])  # not exactly linear, close to it


@pytest.mark.slow
def test_pose_task_kernel_equals_python(robots):
    """The kernel gives the Python loop's record to 1e-12 on the pose task with a turning target."""
    robot = robots["ur5"]
    ref, _ = pose_run(robot, "python", moving=True)
    out, _ = pose_run(robot, "kernel", moving=True)
    assert np.max(np.abs(out.q - ref.q)) <= 1e-12 and np.max(np.abs(out.tau - ref.tau)) <= 1e-12


@pytest.mark.parametrize("engine", ["python", "kernel"])
def test_near_a_singularity_torques_stay_bounded_and_the_warning_names_the_time(robots, engine):
    """Paper's arm driven to the straight arm: damped pseudo-inverse, bounded torques, a warning with the time.

    The kernel's record is the Python loop's to 1e-12 (the damped branch included).
    """
    robot = robots["two_link"]
    ctrl = TaskSpace(robot, Gains.from_values(25.0, 10.0, 2), axes=("x", "z"), singular_threshold=0.05)
    q0 = np.array([0.4, 0.8])
    straight = frame_pose(robot.model, ctrl.frame, np.array([0.3, 0.0]))[0]
    traj = TaskLine(end=list(straight), duration=1.0)
    res = ctc.simulate(robot, ctrl, traj, duration=1.5, q0=q0, v0=np.zeros(2), engine=engine)
    assert np.all(np.isfinite(res.tau)) and np.max(np.abs(res.tau)) < 10.0  # the static load is 4.9 N m
    (warning,) = res.info.task_warnings
    jac = [pin.computeFrameJacobian(robot.model, robot.data(), q, ctrl.frame_id, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
           for q in res.q]  # fmt: skip
    sigma = np.array([np.linalg.svd(j, compute_uv=False)[-1] for j in jac])
    first = res.t[np.argmax(sigma < 0.05)]
    assert f"at t = {first:.4g} s" in warning and warning in res.info.warnings
    if engine == "kernel":
        ref = ctc.simulate(robot, ctrl, traj, duration=1.5, q0=q0, v0=np.zeros(2), engine="python")
        assert np.max(np.abs(res.q - ref.q)) <= 1e-12 and np.max(np.abs(res.tau - ref.tau)) <= 1e-12


def test_damping_acts_only_below_the_threshold(robots):
    """Away from a singularity λ² = 0 (J J⁺ = I); below it λ² = ε² − σ_min², so ‖J⁺‖ ≤ 1/ε."""
    robot = robots["two_link"]
    ctrl = TaskSpace(robot, Gains.from_values(25.0, 10.0, 2), axes=("x", "z"), singular_threshold=0.05)
    for q, damped in ((np.array([0.4, 0.8]), False), (np.array([0.3, 0.01]), True)):
        jac = pin.computeFrameJacobian(robot.model, robot.data(), q, ctrl.frame_id, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
        sigma = np.linalg.svd(jac, compute_uv=False)[-1]
        lam = ctrl.damping(jac @ jac.T)
        assert (lam > 0) == damped and (sigma < 0.05) == damped
        pinv = jac.T @ np.linalg.inv(jac @ jac.T + lam * np.eye(2))
        assert np.linalg.norm(pinv, 2) <= 1 / 0.05 + 1e-9
        if not damped:
            assert np.allclose(jac @ pinv, np.eye(2), atol=1e-13)


def test_bad_input_is_refused_by_name(robots):
    """An unknown frame, more task axes than joints, a pose out of reach at the start: one error naming it."""
    arm = robots["two_link"]
    with pytest.raises(InvalidConfig, match="no frame 'flange'") as err:
        TaskSpace(arm, Gains.from_values(25.0, 10.0, 2), frame="flange", axes=("x", "z"))
    assert err.value.key == "controller.frame" and "tool" in err.value.valid
    with pytest.raises(InvalidConfig, match="has 6 axes, robot 'two_link' has 2 joints"):
        TaskSpace(arm, Gains.from_values(25.0, 10.0, 6), task="pose")
    with pytest.raises(InvalidConfig, match="has 3 axes"):
        TaskSpace(arm, Gains.from_values(25.0, 10.0, 3))
    ctrl = TaskSpace(arm, Gains.from_values(25.0, 10.0, 2), axes=("x", "z"))
    far = TaskLine(end=[0.1, 0.0, -0.3], duration=1.0, start=[0.9, 0.0, 0.0])  # 0.9 m: the arm reaches 0.52 m
    with pytest.raises(InvalidTrajectory, match=r"the start .* out of reach"):
        ctc.simulate(arm, ctrl, far, duration=0.1, q0=np.array([0.4, 0.8]), engine="python")


def test_a_task_controller_takes_a_task_trajectory_and_the_reverse(robots):
    """A task_space controller with a joint motion, or a task motion with joint-space control: refused by key."""
    arm = robots["two_link"]
    ctrl = TaskSpace(arm, Gains.from_values(25.0, 10.0, 2), axes=("x", "z"))
    with pytest.raises(InvalidConfig, match="follows a task trajectory"):
        ctc.simulate(arm, ctrl, ctc.paper_trajectory(), duration=0.1)
    with pytest.raises(InvalidConfig, match="takes controller kind 'task_space'"):
        ctc.simulate(arm, None, TaskLine(end=[0.1, 0.0, -0.3], duration=1.0), duration=0.1, q0=np.array([0.4, 0.8]))


@pytest.mark.parametrize("mode", ["substeps", "sampled", "record_every"])
def test_kernel_equals_python_between_grid_rows_and_under_sampled_control(robots, mode):
    """Between grid rows, sampled with a delay, every 3rd step recorded: kernel = Python loop to 1e-12.

    Sub-steps read the target between grid rows (cubic Hermite on positions, on SO(3) for rotations).
    """
    from ctc.assembly import Settings, assemble
    from ctc.engines import kernel, python_loop
    from ctc.engines.contract import PlantTerms
    from ctc.plant.friction import Friction
    from ctc.plant.plant import Plant

    robot = robots["ur5"]
    ctrl = TaskSpace(robot, gains_from_wn_zeta(8.0, 0.7), task="pose")
    p0, r0 = frame_pose(robot.model, ctrl.frame, UR5_Q0)
    start = Pose(p0 + np.array([0.01, 0.0, 0.0]), pin.exp3(np.array([0.15, -0.1, 0.05])) @ r0)
    end = [*(p0 + np.array([0.04, -0.02, 0.03])), *pin.log3(pin.exp3(np.array([0.0, 0.0, 0.6])) @ r0)]
    traj = TaskLine(end=end, duration=0.3, start=start.vector()).for_robot(robot)
    settings = {
        "substeps": Settings(duration=0.4, q0=UR5_Q0, v0=np.zeros(6)),
        "sampled": Settings(duration=0.4, q0=UR5_Q0, v0=np.zeros(6), control_period=0.005, delay_periods=1),
        "record_every": Settings(duration=0.4, q0=UR5_Q0, v0=np.zeros(6), record_every=3),
    }[mode]
    inp = assemble(Plant.of(robot), ctrl, traj, settings).inp
    if mode == "substeps":
        import dataclasses

        inp = dataclasses.replace(inp, terms=PlantTerms(Friction.none(6), substeps=3, stiff_substeps=3))
    ref, out = python_loop.run_loop(inp), kernel.run_loop(inp)
    assert ref.status == out.status == "completed"
    for key in ("q", "v", "tau"):
        assert np.max(np.abs(getattr(out, key) - getattr(ref, key))) <= 1e-12
