"""Inverse kinematics of a frame, and a frame's motion turned into joints by it (issue 23).

The frame's error is the task-space law's (:mod:`ctc.controller.task_space`): position p_des − p [m] and
orientation log₃(R_des Rᵀ) [rad], world frame; Gauss–Newton on it with the world-aligned Jacobian.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.task.base import Pose

if TYPE_CHECKING:
    from ctc.engines.contract import TaskGrid
    from ctc.robot import Robot
    from ctc.trajectories.base import Trajectory

__all__ = ["IK_REACH", "frame_error", "inverse_kinematics", "joint_motion"]

#: Inverse kinematics: iterations, tolerance on the error's norm, and the residual beyond which a pose is out of reach.
IK_ITERATIONS, IK_TOLERANCE, IK_REACH = 200, 1e-12, 1e-6
#: The largest joint step of one Gauss–Newton iteration [rad | m].
IK_STEP = 0.5


def frame_error(oMf: pin.SE3, pose: Pose) -> np.ndarray:
    """The frame's error (p_des − p [m], log₃(R_des Rᵀ) [rad]), shape (6,)."""
    return np.concatenate([pose.p - oMf.translation, pin.log3(pose.rot @ oMf.rotation.T)])


def inverse_kinematics(
    model: pin.Model, fid: int, pose: Pose, q_init: np.ndarray, rows: tuple[int, ...], seeds: int = 8
) -> tuple[np.ndarray, float]:
    """A configuration that puts frame ``fid`` at ``pose`` on the task axes ``rows``, and the residual |e|.

    Gauss–Newton on the task error of :func:`frame_error` (world-aligned Jacobian, pseudo-inverse, ``pin.integrate``)
    from ``q_init``, then from seeded random configurations within the joint limits until one reaches the pose;
    the joint limits are not enforced. Returns the best configuration found (nq,) and its residual [m | rad].
    """
    data = model.createData()
    sel = list(rows)
    rng = np.random.default_rng(0)
    lower = np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -np.pi)
    upper = np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, np.pi)
    best, best_res = q_init, np.inf
    for attempt in range(seeds + 1):
        q = q_init.copy() if attempt == 0 else pin.randomConfiguration(model, lower, upper)
        if attempt:
            rng.random()  # the seeded stream (pin.randomConfiguration draws from its own)
        for _ in range(IK_ITERATIONS):
            pin.forwardKinematics(model, data, q)
            oMf = pin.updateFramePlacement(model, data, fid)
            e = frame_error(oMf, pose)[sel]
            if np.linalg.norm(e) < IK_TOLERANCE:
                break
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[sel]
            step = np.linalg.lstsq(jac, e, rcond=None)[0]
            norm = float(np.max(np.abs(step)))
            q = pin.integrate(model, q, step if norm <= IK_STEP else step * (IK_STEP / norm))  # no wild jumps
        pin.forwardKinematics(model, data, q)
        res = float(np.linalg.norm(frame_error(pin.updateFramePlacement(model, data, fid), pose)[sel]))
        if res < best_res:
            best, best_res = q, res
        if best_res < IK_REACH:
            break
    return best, best_res


def joint_motion(
    robot: Robot,
    fid: int,
    rows: tuple[int, ...],
    grid_t: np.ndarray,
    task: TaskGrid,
    q0: np.ndarray,
    every: int,
) -> Trajectory:
    """A frame's motion turned into joints by inverse kinematics at the samples (a joint-space counterpart).

    At every ``every``-th row of the task grid (and its last), :func:`inverse_kinematics` from the previous
    solution (q0 first) on the task axes ``rows``; each angle is taken at the turn nearest the previous sample;
    a degree-5 spline through the solutions (velocity coordinates).

    Args:
        robot: the robot (its model).
        fid: the frame's id in the model.
        rows: the task axes among (x, y, z, rx, ry, rz).
        grid_t: the grid's times [s], shape (n,).
        task: the frame's desired motion on the grid.
        q0: the initial configuration, shape (nq,).
        every: the rows between samples (≥ 1).

    Raises:
        InvalidTrajectory: a sample out of reach (its time named).
    """
    from ctc.trajectories import trajectory_from_samples
    from ctc.trajectories.reach import velocity_coordinates

    turns = np.array([not robot.is_prismatic(i) for i in range(robot.nv)])  # angles, equal modulo 2π
    samples = sorted({*range(0, len(grid_t), every), len(grid_t) - 1})
    q, out = q0, [velocity_coordinates(robot, q0)]
    for i in samples:
        pose = Pose(task.p[i], task.rot[i].reshape(3, 3))
        q, res = inverse_kinematics(robot.model, fid, pose, q, rows, seeds=0)
        if res > IK_REACH:
            name = robot.model.frames[fid].name
            raise InvalidTrajectory(f"the path of frame {name!r} is out of reach at t = {grid_t[i]:.4g} s")
        x, prev = velocity_coordinates(robot, q), out[-1]
        x[turns] = prev[turns] + np.angle(np.exp(1j * (x[turns] - prev[turns])))  # the turn nearest the last sample
        out.append(x)
    return trajectory_from_samples(grid_t[samples], np.array(out[1:]))
