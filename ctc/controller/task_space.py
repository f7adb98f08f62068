r"""Computed torque in task space: the error of one frame linearised, for any frame of any URDF (issue 23).

The paper's law (eqs. 2, 4) chooses q̈ so that the joint error obeys eq. (5). The same idea for a frame
(the tool): choose q̈ so that the frame's acceleration is the commanded one, then τ = RNEA(q, q̇, q̈).

With the frame's world-aligned pose (p, R), its spatial velocity ν = (ṗ, ω) and Jacobian J, both
``LOCAL_WORLD_ALIGNED`` (so that ν = J q̇ and the frame's classical acceleration is
:math:`(\ddot p, \dot\omega) = J\ddot q + \dot J\dot q`), and S the selection of the task axes
(``axes``: a subset of x, y, z, rx, ry, rz; m rows):

.. math::

    e = S \begin{bmatrix} p_{des} - p \\ \log_3(R_{des} R^\top) \end{bmatrix}, \qquad
    \dot e = S\,(\nu_{des} - \nu), \qquad a^* = S\,\dot\nu_{des} + K_d \dot e + K_p e

    \ddot q^* = J_S^+ \big(a^* - S\dot J\dot q\big) + (I - J_S^+ J_S)\,\ddot q_0, \qquad
    \ddot q_0 = \ddot q_{0,des} + K_{d,0}\,(\dot q_{0,des} - \dot q) + K_{p,0}\,(q_0 \ominus q)

    \tau = \mathrm{RNEA}(q, \dot q, \ddot q^*) \ (+ \hat F)

with :math:`J_S = SJ` (m × nv), :math:`\dot J\dot q` the classical acceleration of the frame at q̈ = 0
(``pin.getFrameClassicalAcceleration`` after ``forwardKinematics(q, q̇, 0)``), and the posture q_0 (the
initial configuration, at rest) held in the null space of the task. The pseudo-inverse is damped only
near a singularity:

.. math::

    J_S^+ = J_S^\top (J_S J_S^\top + \lambda^2 I)^{-1}, \qquad
    \lambda^2 = \begin{cases} 0 & \sigma_{min}(J_S) \ge \epsilon \\
                \epsilon^2 - \sigma_{min}^2 & \sigma_{min}(J_S) < \epsilon \end{cases}

(ε = ``singular_threshold``), so :math:`J_S J_S^+ = I` to round-off away from it and
:math:`\|J_S^+\| \le 1/\epsilon` always (bounded torques at a straight arm).

What holds. With the exact model and no damping, :math:`J_S\ddot q^* = a^* - S\dot J\dot q` exactly, so the
position error obeys :math:`\ddot e + K_d\dot e + K_p e = 0` (eq. 5 in task space), whatever the posture
gains: they change q but not the task error. The orientation's velocity error is ω_des − ω, which is the
derivative of the log error :math:`\log_3(R_{des}R^\top)` only to first order in it (the Jacobian of log₃
is I + O(|e_R|)): an orientation error decays as eq. (5) says when it is small, approximately when not.
"""

from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING, get_args

import numpy as np
import pinocchio as pin

from ctc.controller.base import Controller, StepFn, is_builtin
from ctc.controller.task_kinematics import IK_REACH, inverse_kinematics
from ctc.engines.contract import KernelLaw, TaskLaw
from ctc.exceptions import InvalidConfig, InvalidGain, InvalidTrajectory
from ctc.gains import DiagonalGains, Gains
from ctc.names import FrictionCompensation, TaskKind
from ctc.plant.friction import Friction
from ctc.robot import Robot
from ctc.trajectories.task.base import Pose

if TYPE_CHECKING:
    from ctc.controller.spec import ControllerSpec

__all__ = [
    "DEFAULT_POSTURE_KD",
    "DEFAULT_POSTURE_KP",
    "DEFAULT_SINGULAR_THRESHOLD",
    "TASKS",
    "TASK_AXES",
    "TaskKind",
    "TaskSpace",
    "task_rows",
    "task_space_from_spec",
]

#: The task axes, in the order of a frame's error and spatial velocity: position [m], rotation [rad].
TASK_AXES = ("x", "y", "z", "rx", "ry", "rz")
#: The tasks: the frame's position (3 axes) or its pose (6).
TASKS: tuple[TaskKind, ...] = get_args(TaskKind)
#: The null-space posture's gains when none are given [1/s²], [1/s] (critically damped, ω_n = √10 rad/s).
DEFAULT_POSTURE_KP, DEFAULT_POSTURE_KD = 10.0, 2.0 * np.sqrt(10.0)
#: The smallest singular value of J_S below which the pseudo-inverse is damped.
DEFAULT_SINGULAR_THRESHOLD = 1e-3


def task_rows(task: TaskKind, axes: tuple[str, ...] | None) -> tuple[int, ...]:
    """The rows of the task axes among :data:`TASK_AXES` (default: x, y, z, and rx, ry, rz for a pose).

    Raises:
        InvalidConfig: an unknown task or axis, a rotation axis in a position task, an axis twice.
    """
    if task not in TASKS:
        raise InvalidConfig("controller.task", f"unknown task {task!r}", valid=TASKS)
    if axes is None:
        return (0, 1, 2) if task == "position" else tuple(range(6))
    allowed = TASK_AXES[:3] if task == "position" else TASK_AXES
    rows = []
    for name in axes:
        if name not in allowed:
            raise InvalidConfig("controller.axes", f"unknown axis {name!r} for a {task} task", valid=allowed)
        if TASK_AXES.index(name) in rows:
            raise InvalidConfig("controller.axes", f"axis {name!r} given twice")
        rows.append(TASK_AXES.index(name))
    if not rows:
        raise InvalidConfig("controller.axes", "expected at least one axis", valid=allowed)
    return tuple(sorted(rows))


def frame_id(robot: Robot, frame: str | None) -> int:
    """The id of ``frame`` in the robot's model (None: the robot's tool frame).

    Raises:
        InvalidConfig: an unknown frame (a few of the model's frames named).
    """
    name = frame if frame is not None else robot.tool_frame
    if name is None:
        raise InvalidConfig("controller.frame", f"robot {robot.name!r} has no tool frame: name one")
    model = robot.model
    if not model.existFrame(name):
        names = [f.name for f in model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
        raise InvalidConfig("controller.frame", f"robot {robot.name!r} has no frame {name!r}", valid=names[-12:])
    return model.getFrameId(name)


def _task_gains(gains: Gains | DiagonalGains, m: int) -> Gains:
    if isinstance(gains, DiagonalGains):
        return gains.to_gains(m) if gains.kp.size in (1, m) else gains.to_gains()
    return gains


class TaskSpace(Controller, builtin=True):
    r"""Computed torque on the error of a frame (see the module docstring for the law and what holds).

    Args:
        robot: the controller's robot model.
        gains: K_p [1/s²], K_d [1/s] of the m task axes, each (m, m) (one value of eq. (6) per axis: every axis).
        frame: the frame (a link or any frame of the model; None: the robot's tool frame).
        task: "position" (3 axes) or "pose" (6).
        axes: the task axes, a subset of x, y, z (and rx, ry, rz for a pose); None: all of the task's. A planar
            arm takes the two axes of its plane (the paper's arm, in the x-z plane: ``("x", "z")``).
        posture_gains: K_p,0 [1/s²], K_d,0 [1/s] of the null-space posture, (nv, nv) (default 10 and 2√10).
        singular_threshold: ε, the smallest singular value of J_S below which the pseudo-inverse is damped (> 0).
        friction_compensation: as for :class:`~ctc.controller.base.Controller`.
        friction: as for :class:`~ctc.controller.base.Controller`.
        copy_model: as for :class:`~ctc.controller.base.Controller`.

    Raises:
        InvalidConfig: an unknown frame, task or axis; more task axes than joints; a threshold that is not > 0.
        InvalidGain: gains for another number of axes or joints.
    """

    kind = "task_space"
    model_terms: tuple[str, ...] = ("M", "C", "G")

    def __init__(
        self,
        robot: Robot,
        gains: Gains | DiagonalGains,
        *,
        frame: str | None = None,
        task: TaskKind = "position",
        axes: tuple[str, ...] | None = None,
        posture_gains: Gains | DiagonalGains | None = None,
        singular_threshold: float = DEFAULT_SINGULAR_THRESHOLD,
        friction_compensation: FrictionCompensation | None = None,
        friction: Friction | None = None,
        copy_model: bool = True,
    ) -> None:
        rows = task_rows(task, axes)
        m = len(rows)
        if m > robot.nv:
            raise InvalidConfig(
                "controller.task",
                f"a {task} task on axes {', '.join(TASK_AXES[r] for r in rows)} has {m} axes, robot {robot.name!r} "
                f"has {robot.nv} joints: it cannot do it (give fewer axes)",
            )
        if posture_gains is None:
            posture_gains = Gains.from_values(DEFAULT_POSTURE_KP, DEFAULT_POSTURE_KD, robot.nv)
        super().__init__(
            robot, posture_gains, friction_compensation=friction_compensation, friction=friction, copy_model=copy_model
        )
        task_gains = _task_gains(gains, m)
        if task_gains.kp.shape != (m, m):
            raise InvalidGain(
                "kp", task_gains.kp.tolist(), f"gains are for {task_gains.kp.shape[0]} axes, the task has {m}"
            )
        threshold = float(singular_threshold)
        if not (np.isfinite(threshold) and threshold > 0):
            raise InvalidConfig("controller.singular_threshold", f"expected a number > 0, got {singular_threshold!r}")
        self.posture_gains = self.gains
        self.gains = task_gains
        self.frame = self.robot.model.frames[frame_id(self.robot, frame)].name
        self.frame_id = frame_id(self.robot, frame)
        self.task: TaskKind = task
        self.rows = rows
        self.singular_threshold = threshold
        self._sel = list(rows)
        self._task_kp, self._task_kd = task_gains.kp, task_gains.kd
        self._eye = np.eye(m)
        self._zero = np.zeros(robot.nv)

    @property
    def axis_names(self) -> list[str]:
        """The names of the task axes, e.g. ["x", "y", "z"]."""
        return [TASK_AXES[r] for r in self.rows]

    def frame_pose(self, q: np.ndarray) -> Pose:
        """The frame's pose in the world at configuration q (nq,)."""
        data = self._kinematics
        pin.forwardKinematics(self._model, data, q)
        oMf = pin.updateFramePlacement(self._model, data, self.frame_id)
        return Pose(oMf.translation.copy(), oMf.rotation.copy())

    @cached_property
    def _kinematics(self) -> pin.Data:
        """A ``pin.Data`` for the kinematics asked between runs (apart from the law's)."""
        return self.robot.data()

    def smallest_singular_value(self, q: np.ndarray) -> float:
        """σ_min of J_S at configuration q (nq,)."""
        data = self._kinematics
        jac = pin.computeFrameJacobian(self._model, data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED)[self._sel]
        return float(np.linalg.svd(jac, compute_uv=False)[-1])

    def check_reach(self, poses: list[Pose], q0: np.ndarray) -> None:
        """Refuse a path whose poses (start first) the frame cannot reach on the task axes.

        Raises:
            InvalidTrajectory: the first pose out of reach, with the residual of inverse kinematics.
        """
        for k, pose in enumerate(poses):
            _, res = inverse_kinematics(self._model, self.frame_id, pose, q0, self.rows)
            if res > IK_REACH:
                where = "the start" if k == 0 else f"pose {k}"
                raise InvalidTrajectory(
                    f"{where} {Pose(pose.p, pose.rot).vector()} of frame {self.frame!r} is out of reach of robot "
                    f"{self.robot.name!r} on axes {', '.join(self.axis_names)} (the nearest pose found is "
                    f"{res:.3g} away)"
                )

    def task_law(self) -> TaskLaw:
        """The task part of the compiled law: frame, axes, gains and threshold."""
        return TaskLaw(self.frame_id, self.rows, self._task_kp, self._task_kd, self.singular_threshold)

    def kernel_law(self) -> KernelLaw | None:  # noqa: D102 - documented on the base
        if not is_builtin(self):
            return None
        return KernelLaw(
            "task_space", self._model, self._kp, self._kd, self._kernel_m0(),
            self.friction_compensation if self._compensates else "none", self.friction, task=self.task_law(),
        )  # fmt: skip

    def _make_step(self) -> StepFn:
        return self._torque_of_array_likes  # the one-call step has no frame target: torque says so

    def torque(  # noqa: D102 - documented on the base
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        raise InvalidTrajectory(
            "a task_space controller follows a task trajectory (task_line, task_circle, task_waypoints, task_data): "
            "the engines call task_torque"
        )

    def task_torque(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_des: np.ndarray,
        v_des: np.ndarray,
        a_des: np.ndarray,
        x_des: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    ) -> np.ndarray:
        """Joint torques τ [N m] (nv,) of the law (module docstring).

        Args:
            q: the measured configuration, shape (nq,).
            v: the measured velocity [rad/s], shape (nv,).
            q_des: the posture q_0, shape (nq,).
            v_des: the posture's velocity [rad/s], shape (nv,) (at rest: zeros).
            a_des: the posture's acceleration [rad/s²], shape (nv,).
            x_des: the frame's desired (p [m] (3,), R (3, 3), ν [m/s, rad/s] (6,), ν̇ [m/s², rad/s²] (6,)).
        """
        model, data, sel = self._model, self._data, self._sel
        p_des, rot_des, nu_des, dnu_des = x_des
        pin.computeJointJacobians(model, data, q)
        pin.forwardKinematics(model, data, q, v, self._zero)
        oMf = pin.updateFramePlacement(model, data, self.frame_id)
        jac = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)[sel]  # (m, nv)
        nu = pin.getFrameVelocity(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED).vector  # (6,)
        bias = pin.getFrameClassicalAcceleration(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED).vector  # (6,)
        e = np.concatenate([p_des - oMf.translation, pin.log3(rot_des @ oMf.rotation.T)])[sel]  # (m,)
        e_dot = (nu_des - nu)[sel]
        a_star = dnu_des[sel] + self._task_kd @ e_dot + self._task_kp @ e  # (m,)
        qdd0 = a_des + self._kd @ (v_des - v) + self._kp @ pin.difference(model, q, q_des)  # (nv,)
        jjt = jac @ jac.T  # (m, m)
        lam = self.damping(jjt)
        rhs = a_star - bias[sel] - jac @ qdd0
        qdd = jac.T @ np.linalg.solve(jjt + lam * self._eye, rhs) + qdd0  # J⁺(a* − J̇q̇) + (I − J⁺J) q̈0
        tau = pin.rnea(model, data, q, v, qdd)
        return self._with_compensation(tau, v, v_des)

    def damping(self, jjt: np.ndarray) -> float:
        """λ² of the damped pseudo-inverse from J_S J_Sᵀ (m, m): 0 unless σ_min < ε, then ε² − σ_min²."""
        sigma2 = max(float(np.linalg.eigvalsh(jjt)[0]), 0.0)
        eps2 = self.singular_threshold * self.singular_threshold
        return eps2 - sigma2 if sigma2 < eps2 else 0.0

    def describe(self) -> dict[str, object]:
        """Plain facts for summaries: the base's, with the frame, task, axes, posture gains and threshold."""
        return {
            **super().describe(),
            "frame": self.frame,
            "task": self.task,
            "axes": self.axis_names,
            "posture_kp": self.posture_gains.kp.tolist(),
            "posture_kd": self.posture_gains.kd.tolist(),
            "singular_threshold": self.singular_threshold,
        }


def task_space_from_spec(
    spec: ControllerSpec, robot: Robot, *, friction: Friction | None = None, copy_model: bool = True
) -> TaskSpace:
    """The task-space controller of a ``[controller]`` table of kind "task_space" (gains per task axis).

    Raises:
        InvalidConfig: an unknown frame, task or axis, too many axes, bad posture gains (the key named).
        InvalidGain: task gains of the wrong shape or out of range.
    """
    task: TaskKind = spec.task or "position"
    rows = task_rows(task, spec.axes)
    gains = spec.gains(len(rows))
    posture = {}
    for key, value, default in (
        ("posture_kp", spec.posture_kp, DEFAULT_POSTURE_KP),
        ("posture_kd", spec.posture_kd, DEFAULT_POSTURE_KD),
    ):
        posture[key] = default if value is None else (list(value) if isinstance(value, tuple) else value)
    try:
        posture_gains = Gains.from_values(posture["posture_kp"], posture["posture_kd"], robot.nv)
    except InvalidGain as err:
        raise InvalidConfig(f"controller.posture_{err.name}", str(err)) from None
    threshold = DEFAULT_SINGULAR_THRESHOLD if spec.singular_threshold is None else spec.singular_threshold
    return TaskSpace(
        robot, gains, frame=spec.frame, task=task, axes=spec.axes, posture_gains=posture_gains,
        singular_threshold=threshold, friction_compensation=spec.friction_compensation, friction=friction,
        copy_model=copy_model,
    )  # fmt: skip
