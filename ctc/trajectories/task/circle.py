"""A circle of a frame's origin about a centre, in the plane of a normal, orientation held."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import finite_scalar, float_array, positive, read_only
from ctc.trajectories.task.base import CURRENT, Pose, TaskSample, TaskTrajectory, quintic_timing, start_value, to_list

__all__ = ["TaskCircle"]


def _vector3(name: str, value: ArrayLike) -> np.ndarray:
    arr = float_array(name, value)
    if arr.shape != (3,):
        raise InvalidTrajectory(f"{name}: expected 3 numbers [x, y, z], got {arr.tolist()!r}")
    return read_only(arr)


@dataclass(frozen=True, eq=False, init=False, slots=True)
class TaskCircle(TaskTrajectory):
    r"""``turns`` times round the circle of ``radius`` about ``center`` in the plane normal to ``normal``.

    .. math::
        p_{des} = c + r(\cos\theta\, u + \sin\theta\, w), \quad \theta = 2\pi\,\mathrm{turns}\, s(t),
        \quad w = \hat n \times u

    with s the quintic timing over ``duration`` (rest to rest) and u the unit direction from the centre to the
    start's position projected onto the plane (any direction of the plane when it projects onto the centre):
    the path starts at the point of the circle nearest the start (an error to correct if the start is off the
    circle). The start's orientation is held.

    Args:
        center: c [m], 3 numbers.
        normal: the plane's normal n (any length > 0), 3 numbers; turns counter-clockwise about it.
        radius: r [m] > 0.
        duration: T [s] > 0.
        turns: how many times round (may be fractional or negative: clockwise).
        start: ``"current"`` or a pose (its position sets u, its orientation is held).
        t_start: when the motion starts [s].
    """

    kind = "task_circle"

    center: np.ndarray
    normal: np.ndarray
    radius: float = field()
    duration: float = field()
    turns: float = 1.0
    start: np.ndarray | str = CURRENT
    t_start: float = 0.0
    posture: np.ndarray | None = field(default=None, compare=False)

    def __init__(
        self,
        center: ArrayLike,
        normal: ArrayLike,
        radius: float,
        duration: float,
        turns: float = 1.0,
        start: ArrayLike | str = CURRENT,
        t_start: float = 0.0,
    ) -> None:
        object.__setattr__(self, "center", _vector3("center", center))
        normal_ = _vector3("normal", normal)
        if not np.linalg.norm(normal_) > 0:
            raise InvalidTrajectory("normal: expected a non-zero vector, got [0, 0, 0]")
        object.__setattr__(self, "normal", normal_)
        object.__setattr__(self, "radius", positive("radius", finite_scalar("radius", radius), "m"))
        object.__setattr__(self, "duration", positive("duration", finite_scalar("duration", duration), "s"))
        object.__setattr__(self, "turns", finite_scalar("turns", turns))
        object.__setattr__(self, "start", start_value("start", start))
        object.__setattr__(self, "t_start", finite_scalar("t_start", t_start))
        object.__setattr__(self, "posture", None)

    @property
    def t_end(self) -> float:
        """Time [s] the motion ends."""
        return self.t_start + self.duration

    def axes(self, start: Pose) -> tuple[np.ndarray, np.ndarray]:
        """The plane's unit vectors (u, w) (module docstring), each shape (3,)."""
        n = self.normal / np.linalg.norm(self.normal)
        d = start.p - self.center
        u = d - (d @ n) * n
        if np.linalg.norm(u) < 1e-12:  # the start projects onto the centre: any direction of the plane
            u = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])
        u = u / np.linalg.norm(u)
        return u, np.cross(n, u)

    def path(self, t: np.ndarray, start: Pose) -> TaskSample:  # noqa: D102 - documented on the base
        s, ds, dds = quintic_timing(t, self.t_start, self.duration)
        k = 2.0 * np.pi * self.turns
        th, dth, ddth = (k * s)[:, None], (k * ds)[:, None], (k * dds)[:, None]
        u, w = self.axes(start)
        radial = np.cos(th) * u + np.sin(th) * w  # (N, 3)
        tangent = -np.sin(th) * u + np.cos(th) * w
        r = self.radius
        p = self.center + r * radial
        v = np.hstack([r * dth * tangent, np.zeros((len(t), 3))])
        a = np.hstack([r * (ddth * tangent - dth**2 * radial), np.zeros((len(t), 3))])
        rot = np.broadcast_to(start.rot, (len(t), 3, 3)).copy()
        return TaskSample(t, p, rot, v, a)

    def to_dict(self) -> dict[str, Any]:  # noqa: D102 - documented on the base
        return {
            **self._common_dict(), "center": to_list(self.center), "normal": to_list(self.normal),
            "radius": self.radius, "duration": self.duration, "turns": self.turns, "t_start": self.t_start,
        }  # fmt: skip
