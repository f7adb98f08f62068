"""A straight line of a frame, rest to rest: quintic timing along the path, orientation along the geodesic."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.trajectories.base import finite_scalar, positive
from ctc.trajectories.task.base import (
    CURRENT,
    Pose,
    TaskSample,
    TaskTrajectory,
    geodesic,
    pose_of,
    pose_vector,
    quintic_timing,
    start_value,
    to_list,
)

__all__ = ["TaskLine"]


@dataclass(frozen=True, eq=False, init=False, slots=True)
class TaskLine(TaskTrajectory):
    r"""From ``start`` to ``end`` along the straight line and the rotation geodesic, in ``duration``.

    .. math::
        p_{des} = p_0 + s(t)\,(p_1 - p_0), \qquad R_{des} = \exp\big(s(t)\, \log_3(R_1 R_0^\top)\big) R_0,
        \qquad s = 10u^3 - 15u^4 + 6u^5,\ u = \mathrm{clip}((t - t_{start}) / T, 0, 1)

    at rest at both ends; the pose is held before ``t_start`` and after ``t_start + duration``.

    Args:
        end: the last pose ``[x, y, z, rx, ry, rz]`` ([m], rotation vector [rad]) or ``[x, y, z]`` (the
            start's orientation kept).
        duration: T [s] > 0.
        start: ``"current"`` (the frame's pose in the initial configuration) or a pose.
        t_start: when the motion starts [s].
    """

    kind = "task_line"

    end: np.ndarray
    duration: float = field()
    start: np.ndarray | str = CURRENT
    t_start: float = 0.0
    posture: np.ndarray | None = field(default=None, compare=False)

    def __init__(self, end: ArrayLike, duration: float, start: ArrayLike | str = CURRENT, t_start: float = 0.0) -> None:
        object.__setattr__(self, "end", pose_vector("end", end))
        object.__setattr__(self, "duration", positive("duration", finite_scalar("duration", duration), "s"))
        object.__setattr__(self, "start", start_value("start", start))
        object.__setattr__(self, "t_start", finite_scalar("t_start", t_start))
        object.__setattr__(self, "posture", None)

    @property
    def t_end(self) -> float:
        """Time [s] the motion ends."""
        return self.t_start + self.duration

    def path(self, t: np.ndarray, start: Pose) -> TaskSample:  # noqa: D102 - documented on the base
        s, ds, dds = quintic_timing(t, self.t_start, self.duration)
        p, rot, v, a = geodesic(start, pose_of(self.end, start), s, ds, dds)
        return TaskSample(t, p, rot, v, a)

    def to_dict(self) -> dict[str, Any]:  # noqa: D102 - documented on the base
        return {**self._common_dict(), "end": to_list(self.end), "duration": self.duration, "t_start": self.t_start}
