"""The benchmark's plain reference: the paper run's closed loop as a user would write it, on bare Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.controller.base import PAPER_KD, PAPER_KP
from ctc.robot import Robot
from ctc.trajectories import Trajectory

__all__ = ["reference_loop"]


def reference_loop(
    robot: Robot, trajectory: Trajectory, duration: float, dt: float, continuous: bool, keep: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """The closed loop as a user would write it: paper gains, RK4 with bare pin.aba / pin.rnea calls.

    Revolute joints only (q + dt v, q_des − q). With ``keep``, q, v and τ of every step are kept in
    arrays of N + 1 rows (what a user keeps to plot or save). Returns the final (q, v).
    """
    model, data = robot.model, robot.model.createData()
    n = round(duration / dt)
    s = trajectory.sample(np.arange(2 * n + 1) * (dt / 2))
    q_des, v_des, a_des = s.q, s.v, s.a
    kp, kd = PAPER_KP * np.eye(robot.nv), PAPER_KD * np.eye(robot.nv)
    aba, rnea = pin.aba, pin.rnea
    q, v = q_des[0].copy(), v_des[0].copy()
    kept = [np.empty((n + 1, robot.nv)) for _ in range(3)] if keep else None
    h = dt / 2
    for k in range(n):
        j = 2 * k
        tau = rnea(model, data, q, v, a_des[j] + kd @ (v_des[j] - v) + kp @ (q_des[j] - q))
        if kept is not None:
            kept[0][k], kept[1][k], kept[2][k] = q, v, tau
        a1 = aba(model, data, q, v, tau)
        q2, v2 = q + h * v, v + h * a1
        if continuous:
            tau = rnea(model, data, q2, v2, a_des[j + 1] + kd @ (v_des[j + 1] - v2) + kp @ (q_des[j + 1] - q2))
        a2 = aba(model, data, q2, v2, tau)
        q3, v3 = q + h * v2, v + h * a2
        if continuous:
            tau = rnea(model, data, q3, v3, a_des[j + 1] + kd @ (v_des[j + 1] - v3) + kp @ (q_des[j + 1] - q3))
        a3 = aba(model, data, q3, v3, tau)
        q4, v4 = q + dt * v3, v + dt * a3
        if continuous:
            tau = rnea(model, data, q4, v4, a_des[j + 2] + kd @ (v_des[j + 2] - v4) + kp @ (q_des[j + 2] - q4))
        a4 = aba(model, data, q4, v4, tau)
        q = q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    if kept is not None:
        kept[0][n], kept[1][n], kept[2][n] = q, v, tau
    return q, v
