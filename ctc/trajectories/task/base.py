r"""The base of the task-space trajectories: poses, the task sample, the quintic timing, geodesic segments.

A task-space trajectory is a desired motion of one frame of the robot (the controller's ``frame``): its
position :math:`p_{des}(t)` [m], orientation :math:`R_{des}(t)`, linear and angular velocity
:math:`(\dot p_{des}, \omega_{des})` [m/s, rad/s] and acceleration :math:`(\ddot p_{des}, \dot\omega_{des})`
[m/s², rad/s²], all in the world frame (Pinocchio's ``LOCAL_WORLD_ALIGNED`` convention).

A pose in a config is ``[x, y, z, rx, ry, rz]``: the position [m] and the rotation vector [rad] of
:math:`R = \exp(\widehat{r})` (world frame); three numbers ``[x, y, z]`` keep the orientation of the pose
before it. ``start = "current"`` (the default) starts the path at the frame's pose in the robot's initial
configuration, which is known only when a run is assembled: :meth:`TaskTrajectory.task_sample` takes it.

To the joint-space machinery a task trajectory is a :class:`~ctc.trajectories.base.Trajectory` whose joint
motion is the posture held by the null-space task: the robot's reference configuration, at rest
(:meth:`TaskTrajectory.sample`), replaced by the run's initial configuration when the run is assembled.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import Trajectory, TrajectorySample, as_times, float_array

if TYPE_CHECKING:
    from ctc.robot import Robot

__all__ = [
    "CURRENT",
    "Pose",
    "TaskSample",
    "TaskTrajectory",
    "geodesic",
    "pose_of",
    "pose_vector",
    "quintic_timing",
    "start_value",
]

#: The start of a path at the frame's pose in the initial configuration.
CURRENT = "current"
#: The poses along a path checked for reach before a run (evenly spaced in time, the start first).
REACH_SAMPLES = 9


class Pose(NamedTuple):
    """A frame's pose in the world: position p [m], shape (3,), and rotation R, shape (3, 3)."""

    p: np.ndarray
    rot: np.ndarray

    def vector(self) -> list[float]:
        """The pose as ``[x, y, z, rx, ry, rz]`` (position [m], rotation vector [rad])."""
        return [*map(float, self.p), *map(float, pin.log3(self.rot))]


def pose_vector(name: str, value: ArrayLike) -> np.ndarray:
    """A pose as a read-only float array of 3 (position) or 6 (position, rotation vector) numbers.

    Raises:
        InvalidTrajectory: not numbers, not finite, or of another length.
    """
    arr = float_array(name, value)
    if arr.ndim != 1 or arr.shape[0] not in (3, 6):
        raise InvalidTrajectory(
            f"{name}: expected a pose [x, y, z] [m] or [x, y, z, rx, ry, rz] (rotation vector [rad]), got "
            f"{arr.tolist()!r}"
        )
    arr.setflags(write=False)
    return arr


def start_value(name: str, value: ArrayLike | str) -> np.ndarray | str:
    """A path's start: ``"current"`` or a pose (:func:`pose_vector`)."""
    if isinstance(value, str):
        if value != CURRENT:
            raise InvalidTrajectory(f"{name}: expected {CURRENT!r} or a pose [x, y, z, rx, ry, rz], got {value!r}")
        return CURRENT
    return pose_vector(name, value)


def pose_of(vector: np.ndarray, before: Pose) -> Pose:
    """The pose of a vector of 3 or 6 numbers; three keep ``before``'s orientation."""
    p = np.array(vector[:3], dtype=float)
    rot = pin.exp3(np.array(vector[3:6], dtype=float)) if vector.shape[0] == 6 else before.rot.copy()
    return Pose(p, rot)


def to_list(value: np.ndarray | str) -> list[float] | str:
    """A start or pose as TOML writes it."""
    return value if isinstance(value, str) else [float(x) for x in value]


def quintic_timing(t: np.ndarray, t0: float, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""The minimum-jerk path parameter s(t) ∈ [0, 1] and its derivatives [1/s, 1/s²], each shape (N,).

    .. math::
        s = 10u^3 - 15u^4 + 6u^5, \quad u = \mathrm{clip}((t - t_0) / T, 0, 1)
    """
    u = np.clip((t - t0) / duration, 0.0, 1.0)
    s = u**3 * (10 + u * (-15 + 6 * u))
    ds = 30 * u**2 * (1 + u * (-2 + u)) / duration
    dds = 60 * u * (1 + u * (-3 + 2 * u)) / duration**2
    return s, ds, dds


def geodesic(
    a: Pose, b: Pose, s: np.ndarray, ds: np.ndarray, dds: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""The straight line and the rotation geodesic from pose a to b at path parameters s (N,).

    .. math::
        p = p_a + s\,(p_b - p_a), \qquad R = \exp(s\,w)\,R_a, \quad w = \log_3(R_b R_a^\top)

        \dot p = \dot s\,(p_b - p_a), \quad \omega = \dot s\, w, \qquad
        \ddot p = \ddot s\,(p_b - p_a), \quad \dot\omega = \ddot s\, w

    (ω in the world frame: exp(s w) rotates about the fixed world axis w).

    Returns:
        p [m] (N, 3), R (N, 3, 3), velocity [m/s, rad/s] (N, 6), acceleration [m/s², rad/s²] (N, 6).
    """
    dp = b.p - a.p  # (3,)
    w = pin.log3(b.rot @ a.rot.T)  # (3,)
    p = a.p + s[:, None] * dp
    rot = np.array([pin.exp3(si * w) @ a.rot for si in s]).reshape(len(s), 3, 3)
    v = np.hstack([ds[:, None] * dp, ds[:, None] * w])
    acc = np.hstack([dds[:, None] * dp, dds[:, None] * w])
    return p, rot, v, acc


@dataclass(frozen=True, eq=False)
class TaskSample:
    """A frame's desired motion at N times (world frame).

    Attributes:
        t: times [s], shape (N,).
        p: positions p_des [m], shape (N, 3).
        rot: orientations R_des, shape (N, 3, 3).
        v: velocities (ṗ_des [m/s], ω_des [rad/s]), shape (N, 6).
        a: accelerations (p̈_des [m/s²], ω̇_des [rad/s²]), shape (N, 6).
    """

    t: np.ndarray
    p: np.ndarray
    rot: np.ndarray
    v: np.ndarray
    a: np.ndarray

    def vectors(self) -> np.ndarray:
        """The poses as rows ``[x, y, z, rx, ry, rz]`` (rotation vectors [rad]), shape (N, 6)."""
        r = np.array([pin.log3(m) for m in self.rot]).reshape(len(self.t), 3)
        return np.hstack([self.p, r])


class TaskTrajectory(Trajectory):
    """A desired motion of a frame (see the module docstring); the joint motion is the posture at rest.

    Subclasses are frozen dataclasses with ``start`` (``"current"`` or a pose) and implement :meth:`path`;
    ``posture`` (velocity coordinates [rad], set by :meth:`for_robot`) is not a parameter.
    """

    start: np.ndarray | str
    posture: np.ndarray | None

    @abc.abstractmethod
    def path(self, t: np.ndarray, start: Pose) -> TaskSample:
        """The frame's desired motion at the times t [s] (N,), from the pose ``start``."""

    def start_pose(self, current: Pose) -> Pose:
        """The path's first pose: ``current`` (start "current") or the pose given."""
        return current if isinstance(self.start, str) else pose_of(self.start, current)

    def task_sample(self, t: ArrayLike, current: Pose) -> TaskSample:
        """The frame's desired motion at the times t [s], ``current`` the frame's pose in the initial configuration."""
        return self.path(as_times(t), self.start_pose(current))

    def waypoints(self, current: Pose) -> list[Pose]:
        """The poses the path must reach (:data:`REACH_SAMPLES` along it, the start first), checked before a run."""
        sample = self.task_sample(np.linspace(0.0, self.t_end or 0.0, REACH_SAMPLES), current)
        return [Pose(p, r) for p, r in zip(sample.p, sample.rot, strict=True)]

    @property
    def n(self) -> int:
        """Number of joints of the posture (0 before :meth:`for_robot`)."""
        return 0 if self.posture is None else self.posture.shape[0]

    def for_robot(self, robot: Robot) -> TaskTrajectory:
        """Itself with the robot's reference configuration as the posture (velocity coordinates)."""
        from ctc.trajectories.reach import velocity_coordinates

        posture = np.asarray(velocity_coordinates(robot, robot.q_ref), dtype=float)
        posture.setflags(write=False)
        out = self.copy()
        object.__setattr__(out, "posture", posture)
        return out

    def copy(self) -> TaskTrajectory:
        """A shallow copy (the parameters are read-only arrays)."""
        out = object.__new__(type(self))
        for name in self.__dataclass_fields__:
            object.__setattr__(out, name, getattr(self, name))
        return out

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """The joint motion: the posture at rest (nv columns), at the times t [s]."""
        ts = as_times(t)
        if self.posture is None:
            raise InvalidTrajectory(f"a {self.kind} trajectory samples joints once built for a robot (for_robot)")
        q = np.broadcast_to(self.posture, (len(ts), self.n)).copy()
        zero = np.zeros_like(q)
        return TrajectorySample(ts, q, zero, zero.copy())

    def _common_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "start": to_list(self.start)}
