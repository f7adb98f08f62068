"""Poses at given times: straight lines and rotation geodesics between them, each rest to rest."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import float_array, read_only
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

__all__ = ["TaskWaypoints"]


@dataclass(frozen=True, eq=False, init=False, slots=True)
class TaskWaypoints(TaskTrajectory):
    r"""From ``start`` at t = 0 through ``poses[k]`` at ``times[k]``: one :class:`~.line.TaskLine` per segment.

    Segment k goes from pose k−1 (the start for k = 0) at :math:`t_{k-1}` (0 for k = 0) to pose k at
    :math:`t_k` along the straight line and the rotation geodesic, with the quintic timing: the frame stops
    at every pose. The last pose is held from the last time on.

    Args:
        poses: K poses, each ``[x, y, z, rx, ry, rz]`` or ``[x, y, z]`` (the orientation of the pose before).
        times: K increasing times [s] > 0.
        start: ``"current"`` or a pose.
    """

    kind = "task_waypoints"

    poses: tuple[np.ndarray, ...]
    times: np.ndarray
    start: np.ndarray | str = CURRENT
    posture: np.ndarray | None = field(default=None, compare=False)

    def __init__(self, poses: ArrayLike, times: ArrayLike, start: ArrayLike | str = CURRENT) -> None:
        if not isinstance(poses, list | tuple) or not poses:
            raise InvalidTrajectory(f"poses: expected a list of poses, got {poses!r}")
        rows = tuple(pose_vector(f"poses[{k}]", p) for k, p in enumerate(poses))
        ts = float_array("times", times)
        if ts.shape != (len(rows),):
            raise InvalidTrajectory(f"times: expected {len(rows)} times (one per pose), got {ts.tolist()!r}")
        if not (ts[0] > 0 and np.all(np.diff(ts) > 0)):
            raise InvalidTrajectory(f"times: expected increasing times > 0 [s] (the start is at 0), got {ts.tolist()}")
        object.__setattr__(self, "poses", rows)
        object.__setattr__(self, "times", read_only(ts))
        object.__setattr__(self, "start", start_value("start", start))
        object.__setattr__(self, "posture", None)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, TaskWaypoints)
        same_poses = len(self.poses) == len(other.poses) and all(
            np.array_equal(a, b) for a, b in zip(self.poses, other.poses, strict=True)
        )
        return same_poses and np.array_equal(self.times, other.times) and to_list(self.start) == to_list(other.start)

    __hash__ = None  # type: ignore[assignment]

    @property
    def duration(self) -> float:
        """The last time [s]."""
        return float(self.times[-1])

    @property
    def t_end(self) -> float:
        """Time [s] the last pose is reached."""
        return float(self.times[-1])

    def knots(self, start: Pose) -> list[Pose]:
        """The start and the K poses."""
        out = [start]
        for row in self.poses:
            out.append(pose_of(row, out[-1]))
        return out

    def path(self, t: np.ndarray, start: Pose) -> TaskSample:  # noqa: D102 - documented on the base
        knots = self.knots(start)
        bounds = np.concatenate([[0.0], self.times])
        seg = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(self.poses) - 1)
        n = len(t)
        p, rot, v, a = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 6)), np.empty((n, 6))
        for k in np.unique(seg):
            rows = seg == k
            s, ds, dds = quintic_timing(t[rows], bounds[k], bounds[k + 1] - bounds[k])
            p[rows], rot[rows], v[rows], a[rows] = geodesic(knots[k], knots[k + 1], s, ds, dds)
        return TaskSample(t, p, rot, v, a)

    def waypoints(self, current: Pose) -> list[Pose]:
        """The start and every pose."""
        return self.knots(self.start_pose(current))

    def to_dict(self) -> dict[str, Any]:  # noqa: D102 - documented on the base
        return {**self._common_dict(), "poses": [to_list(p) for p in self.poses], "times": to_list(self.times)}
