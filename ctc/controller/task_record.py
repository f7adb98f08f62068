"""A task-space run's record: the frame's desired and actual pose and its error, its figures, the damping's times."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ctc.controller.task_kinematics import frame_error
from ctc.controller.task_space import TaskSpace
from ctc.trajectories.task.base import Pose

if TYPE_CHECKING:
    from ctc.engines.contract import LoopInput
    from ctc.record.result import SimulationResult

__all__ = ["damped_rows", "fill_task_columns", "task_record"]


def damped_rows(controller: TaskSpace, q: np.ndarray) -> np.ndarray:
    """σ_min of J_S at each configuration of q (rows, nq), shape (rows,)."""
    return np.array([controller.smallest_singular_value(row) for row in q])


def task_record(result: SimulationResult, controller: object, inp: LoopInput) -> None:
    """Fill a task-space run's info: frame, task, axes, the max and RMS task error, where the damping acted.

    The damping is found on the recorded rows: σ_min(J_S(q_k)) < ε (the law damps then at the row's first stage).
    """
    if not isinstance(controller, TaskSpace):
        return
    rows = len(result.t)
    recorded = inp.grid.at_steps(inp.record_every)
    grid = inp.grid.task
    assert grid is not None
    p_des, rot_des = grid.p[recorded][:rows], grid.rot[recorded][:rows]
    fill_task_columns(controller, result, p_des, rot_des)
    assert result.ex is not None
    full = result.ex
    errors = full[:, list(controller.rows)]
    sigma = damped_rows(controller, result.q)
    warnings: tuple[str, ...] = ()
    low = np.flatnonzero(sigma < controller.singular_threshold)
    if low.size:
        k = int(low[0])
        worst = int(np.argmin(sigma))
        warnings = (
            f"frame {controller.frame!r}: the task Jacobian's smallest singular value fell below singular_threshold = "
            f"{controller.singular_threshold:g} at t = {result.t[k]:.4g} s ({sigma[k]:.3g}; least {sigma[worst]:.3g} "
            f"at t = {result.t[worst]:.4g} s, {low.size} of {rows} rows): the pseudo-inverse was damped there, so the "
            "task error does not follow eq. (5)",
        )
    with np.errstate(invalid="ignore"):
        rms = np.sqrt(np.mean(errors**2, axis=0)) if rows else np.full(len(controller.rows), np.nan)
    task = {
        "frame": controller.frame,
        "task": controller.task,
        "axes": controller.axis_names,
        "max_abs_task_error": np.max(np.abs(errors), axis=0).tolist() if rows else None,
        "rms_task_error": rms.tolist(),
        "min_singular_value": float(sigma.min()) if rows else None,
    }
    result.info = result.info.replace(task=task, task_warnings=warnings)


def _rotation_vectors(rot: np.ndarray) -> np.ndarray:
    """log₃ of row-major rotations (rows, 9): rotation vectors [rad], shape (rows, 3)."""
    return np.array([pin.log3(r.reshape(3, 3)) for r in rot]).reshape(len(rot), 3)


def fill_task_columns(controller: TaskSpace, result: SimulationResult, p_des: np.ndarray, rot_des: np.ndarray) -> None:
    """Set a record's x_des, x and ex (rows, 6) from the frame's desired p [m] (rows, 3) and R (rows, 9) at its rows."""
    rows = len(result.t)
    poses = [controller.frame_pose(q) for q in result.q]
    result.x_des = np.hstack([p_des, _rotation_vectors(rot_des)])
    result.x = np.array([x.vector() for x in poses]).reshape(rows, 6)
    result.ex = np.array(
        [
            frame_error(pin.SE3(x.rot, x.p), Pose(p, r.reshape(3, 3)))
            for x, p, r in zip(poses, p_des, rot_des, strict=True)
        ]
    ).reshape(rows, 6)
