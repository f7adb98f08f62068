"""The long-chain comparison: generated dynamics against the tight MuJoCo-C loop on a 30-joint chain.

The chain is built in Python as a ``pin.Model`` (:func:`chain_model`: revolute joints about alternating
y and x axes, 0.2 m links), written as MJCF by :func:`ctc.bench.mujoco.mjcf_from_model`. Its sampled
paper run (1 ms zero-order hold, 1 ms RK4, paper gains, the seeded reach of
:func:`ctc.simulation.default_trajectory`) goes through ``ctc.simulate`` with engine "generated" and
"kernel" and through the tight C loop of :mod:`ctc.bench.mujoco_c`, in alternating rounds in this
process (:func:`ctc.bench.timing.interleaved`, CPU time). The generated dynamics' first use (writing
and compiling the C, or loading it from the cache) is timed apart, before.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.bench.mujoco import DT, mjcf_from_model
from ctc.bench.mujoco_c import MujocoC
from ctc.bench.timing import interleaved
from ctc.controller import PAPER_KD, PAPER_KP
from ctc.robot import Robot

__all__ = ["CHAIN_DURATION", "CHAIN_JOINTS", "chain_anchor", "chain_model", "chain_robot"]

#: Joints of the chain, and the simulated time of its run [s] (quick: 4 joints, 0.05 s).
CHAIN_JOINTS, CHAIN_DURATION = 30, 5.0
#: End states must agree this well [rad, rad/s]: MuJoCo's arithmetic against ctc's, over a long chain.
CHAIN_TOL = 1e-6


def chain_model(n: int) -> pin.Model:
    """An n-joint serial chain: joint i about y (odd i) or x (even i), 0.2 m below its parent, gravity −9.81 z.

    Link i: mass 1 + 0.1 i [kg], centre of mass 0.1 m below its joint, inertia about it
    diag(0.02, 0.02, 0.004) [kg m²]; limits ±3.14 rad, 1000 N m, 100 rad/s (as
    :func:`ctc.bench.forward_dynamics.chain_urdf`).

    Raises:
        ValueError: n < 1.
    """
    if n < 1:
        raise ValueError(f"chain_model: expected n >= 1 joints, got {n}")
    model = pin.Model()
    parent = 0
    for i in range(1, n + 1):
        joint = pin.JointModelRY() if i % 2 else pin.JointModelRX()
        place = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.0 if i == 1 else -0.2]))
        parent = model.addJoint(parent, joint, place, f"j{i}")
        inertia = pin.Inertia(1.0 + 0.1 * i, np.array([0.0, 0.0, -0.1]), np.diag([0.02, 0.02, 0.004]))
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    model.lowerPositionLimit[:], model.upperPositionLimit[:] = -3.14, 3.14  # [rad]
    model.effortLimit[:], model.velocityLimit[:] = 1000.0, 100.0  # [N m], [rad/s]
    return model


def chain_robot(n: int) -> Robot:
    """The chain of :func:`chain_model` as a robot (no URDF)."""
    return Robot(chain_model(n), f"chain{n}", "ctc.bench.chain.chain_model")


def chain_anchor(loops: MujocoC, repeats: int, quick: bool = False) -> dict[str, Any]:
    """Generated ÷ tight MuJoCo-C (and kernel ÷ tight MuJoCo-C) on the chain's sampled run, CPU time.

    Returns:
        dict with joints, duration_s, rounds, first_use_s (the generated dynamics written and compiled, or loaded),
        generated_cpu_s, kernel_cpu_s, mujoco_c_cpu_s (medians), ratio_generated_vs_mujoco_c,
        ratio_kernel_vs_mujoco_c, check (the end states of both engines against MuJoCo's), generated_note;
        the generated figures None (with the note) when engine "generated" cannot run the chain.
    """
    import mujoco

    from ctc.engines.dynamics_writer import compiled
    from ctc.exceptions import KernelUnavailable
    from ctc.simulation import default_controller, default_trajectory, simulate

    joints, duration = (4, 0.05) if quick else (CHAIN_JOINTS, CHAIN_DURATION)
    robot = chain_robot(joints)
    ctrl, trajectory = default_controller(robot), default_trajectory(robot)
    n = round(duration / DT)
    model = mujoco.MjModel.from_xml_string(mjcf_from_model(robot.model, DT))
    data = mujoco.MjData(model)
    s = trajectory.sample(np.arange(2 * n + 1) * (DT / 2))
    gains = np.full(robot.nv, PAPER_KP), np.full(robot.nv, PAPER_KD)

    def theirs() -> None:
        loops.set_desired(s.q, s.v, s.a, DT)  # the chain's motion (the library holds one at a time)
        loops.run(model, data, s.q[0], s.v[0], *gains, n, continuous=False, tight=True)

    def ours(engine: Any) -> Any:
        return simulate(robot, ctrl, trajectory, duration=duration, dt=DT, control_period=DT, engine=engine)

    timed: dict[str, Any] = {"kernel": lambda: ours("kernel"), "mujoco_c": theirs}
    note, first = None, None
    try:
        start = time.perf_counter()
        compiled(robot.model)
        compiled(ctrl.robot.model)
        first = time.perf_counter() - start
        timed["generated"] = lambda: ours("generated")
    except KernelUnavailable as err:
        note = str(err)
    mujoco.mj_resetCallbacks()
    t = interleaved(timed, repeats)
    theirs()
    end = MujocoC.end(data)

    def check(engine: str) -> dict[str, Any]:
        r = ours(engine)
        dq, dv = float(np.max(np.abs(r.q[-1] - end.q))), float(np.max(np.abs(r.v[-1] - end.v)))
        return {"max_abs_q_diff_rad": dq, "max_abs_v_diff_rad_s": dv, "tolerance": CHAIN_TOL,
                "passed": max(dq, dv) <= CHAIN_TOL}  # fmt: skip

    generated = t.get("generated")
    return {
        "joints": joints,
        "duration_s": duration,
        "control": "sampled (1 ms zero-order hold), paper gains, seeded reach",
        "rounds": repeats,
        "first_use_s": first,
        "generated_cpu_s": None if generated is None else generated.cpu_s,
        "kernel_cpu_s": t["kernel"].cpu_s,
        "mujoco_c_cpu_s": t["mujoco_c"].cpu_s,
        "ratio_generated_vs_mujoco_c": None if generated is None else generated.cpu_s / t["mujoco_c"].cpu_s,
        "ratio_kernel_vs_mujoco_c": t["kernel"].cpu_s / t["mujoco_c"].cpu_s,
        "check": {"kernel": check("kernel"), "generated": None if generated is None else check("generated")},
        "generated_note": note,
    }
