"""The benchmark's MuJoCo side: the same arm, written as MJCF from the ``pin.Model``, and the same loop.

Imported only by :mod:`ctc.bench.suite`; ``mujoco`` itself is imported when a function runs.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.controller import PAPER_KD, PAPER_KP
from ctc.robot import Robot
from ctc.trajectories import Trajectory

#: Integration step of the comparison [s].
DT = 1e-3

MUJOCO_NOTES = {
    "sampled": "mj_step (RK4, 1 ms) with qfrc_applied = mj_inverse(qacc = y) held over the step; from Python with "
    "mj_resetCallbacks() first (the bindings' timer callback costs ~2.5 us a step); from C (mujoco_loop.c): tight, "
    "tau = M y + bias at the step's first stage, held; loose, as from Python",
    "continuous": "mj_step (RK4, 1 ms); mjcb_control recomputes qfrc_applied = mj_inverse(qacc = y) at each "
    "RK4 stage, on a second MjData; from Python (callbacks reset); from C (mujoco_loop.c): tight, tau = M y + bias "
    "at each stage from its own forward pass; loose, as from Python",
}
_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


def mjcf_from_model(model: pin.Model, dt: float = DT) -> str:
    """MJCF of a revolute chain, body by body from the pin.Model: same frames, inertias, armature and gravity.

    No geometry; contacts, constraints, joint limits, friction loss and equality constraints disabled;
    no damping; integrator RK4 with step ``dt``; ``nuserdata`` = 2 nv, where the C loops of
    :mod:`ctc.bench.mujoco_c` read each run's gains (K_p, K_d diagonals).

    Raises:
        ValueError: a joint that is not revolute.
    """

    def num(xs) -> str:
        return " ".join(repr(float(x)) for x in xs)

    def body(i: int) -> str:
        j = model.joints[i]
        kind = j.shortname()
        if kind in _AXES:
            axis = _AXES[kind]
        elif kind == "JointModelRevoluteUnaligned":
            axis = tuple(j.extract().axis)
        else:
            raise ValueError(f"joint {model.names[i]!r}: the MuJoCo comparison takes revolute joints, got {kind}")
        place, inertia = model.jointPlacements[i], model.inertias[i]
        quat, c = pin.Quaternion(place.rotation), inertia.inertia  # c: about the COM, in the joint frame
        children = "".join(body(k) for k in range(1, model.njoints) if model.parents[k] == i)
        return (
            f'<body name="{model.names[i]}" pos="{num(place.translation)}" '
            f'quat="{num([quat.w, quat.x, quat.y, quat.z])}">'
            f'<joint name="{model.names[i]}" type="hinge" axis="{num(axis)}" '
            f'armature="{float(model.armature[j.idx_v])!r}"/>'
            f'<inertial pos="{num(inertia.lever)}" mass="{float(inertia.mass)!r}" '
            f'fullinertia="{num([c[0, 0], c[1, 1], c[2, 2], c[0, 1], c[0, 2], c[1, 2]])}"/>'
            f"{children}</body>"
        )

    world = "".join(body(k) for k in range(1, model.njoints) if model.parents[k] == 0)
    return (
        '<mujoco model="ctc_benchmark">'
        '<compiler angle="radian" inertiafromgeom="false" balanceinertia="false" boundmass="0" boundinertia="0"/>'
        f'<size nuserdata="{2 * model.nv}"/>'
        f'<option timestep="{dt!r}" integrator="RK4" gravity="{num(model.gravity.linear)}">'
        '<flag contact="disable" constraint="disable" limit="disable" frictionloss="disable" equality="disable"/>'
        f"</option><worldbody>{world}</worldbody></mujoco>"
    )


def mujoco_model(robot: Robot):
    """The robot as a ``mujoco.MjModel`` (see :func:`mjcf_from_model`); None when mujoco is not installed."""
    try:
        import mujoco
    except ImportError:
        return None
    return mujoco.MjModel.from_xml_string(mjcf_from_model(robot.model))


def mujoco_loop(model, trajectory: Trajectory, duration: float, dt: float, continuous: bool):
    """The paper run in MuJoCo (computed torque by ``mj_inverse``, paper gains); returns the final (q, v).

    Sampled control: τ_k = mj_inverse(q_k, v_k, qacc = y_k) as ``qfrc_applied``, held by ``mj_step``
    over its four RK4 stages (ours too). ``mj_inverse`` runs on the stepping MjData: ``mj_step``
    recomputes everything from qpos, qvel, qfrc_applied and time. Continuous control: a control
    callback sets τ at each RK4 stage (stage time t → desired sample 2t/dt), with ``mj_inverse`` on
    a second MjData so that the stage's own data is left alone. ``mujoco.mj_resetCallbacks()`` runs
    first: the Python bindings install a timer callback that costs ~2.5 µs a step (a fair comparison
    leaves it out).
    """
    import mujoco

    n = round(duration / dt)
    s = trajectory.sample(np.arange(2 * n + 1) * (dt / 2))
    q_des, v_des, a_des = s.q, s.v, s.a
    nv = model.nv
    kp, kd = PAPER_KP * np.eye(nv), PAPER_KD * np.eye(nv)
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = q_des[0], v_des[0]
    step, inverse = mujoco.mj_step, mujoco.mj_inverse
    mujoco.mj_resetCallbacks()
    if not continuous:
        for k in range(2 * n)[::2]:
            q, v = d.qpos, d.qvel
            d.qacc[:] = a_des[k] + kd @ (v_des[k] - v) + kp @ (q_des[k] - q)
            inverse(model, d)
            d.qfrc_applied[:] = d.qfrc_inverse
            step(model, d)
        return d.qpos.copy(), d.qvel.copy()
    inv = mujoco.MjData(model)

    def control(m, stage) -> None:
        j = round(2 * stage.time / dt)
        q, v = stage.qpos, stage.qvel
        inv.qpos[:], inv.qvel[:] = q, v
        inv.qacc[:] = a_des[j] + kd @ (v_des[j] - v) + kp @ (q_des[j] - q)
        inverse(m, inv)
        stage.qfrc_applied[:] = inv.qfrc_inverse

    mujoco.set_mjcb_control(control)
    try:
        for _ in range(n):
            step(model, d)
    finally:
        mujoco.set_mjcb_control(None)
    return d.qpos.copy(), d.qvel.copy()
