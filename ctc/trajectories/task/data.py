"""A table of times and poses: C² splines of the positions and of the rotations, at rest past the table."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidData, InvalidTrajectory
from ctc.trajectories.base import as_times, float_array, read_only
from ctc.trajectories.task.base import Pose, TaskSample, TaskTrajectory, to_list

__all__ = ["POSE_COLUMNS", "TaskData", "read_pose_table"]

#: The columns of a pose table: time [s], position [m], rotation vector [rad].
POSE_COLUMNS = ("t", "x", "y", "z", "rx", "ry", "rz")


def read_pose_table(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(t [s] (K,), poses (K, 6)) of a CSV file with a header naming the columns ``t, x, y, z, rx, ry, rz``.

    Raises:
        InvalidData: the file cannot be read, a column is missing, or a value is not a finite number.
    """
    p = Path(path)
    try:
        table = np.genfromtxt(p, delimiter=",", names=True, dtype=float, encoding="utf-8")
    except (OSError, ValueError) as err:
        raise InvalidData(f"{p}: cannot read a pose table ({err})", path=str(p)) from None
    names = table.dtype.names or ()
    for column in POSE_COLUMNS:
        if column not in names:
            raise InvalidData(f"{p}: no column {column!r} (expected {', '.join(POSE_COLUMNS)})", path=str(p),
                              column=column)  # fmt: skip
    rows = np.atleast_1d(table)
    values = np.column_stack([rows[c] for c in POSE_COLUMNS])
    if not np.all(np.isfinite(values)):
        bad = int(np.argwhere(~np.isfinite(values))[0, 0])
        raise InvalidData(f"{p}: row {bad}: a value is not a finite number", path=str(p))
    return values[:, 0], values[:, 1:]


@dataclass(frozen=True, eq=False, init=False, slots=True)
class TaskData(TaskTrajectory):
    r"""Poses sampled at times: a cubic spline of the positions, a C² rotation spline of the orientations.

    Positions by SciPy's ``CubicSpline`` (clamped: at rest at both ends), orientations by
    ``scipy.spatial.transform.RotationSpline`` (C², through every sample; its angular rate at the first and
    last samples is the spline's, not zero: ω steps to 0 where the pose is held unless the table's orientation
    starts and ends at rest, e.g. with the first and last rows repeated a little apart); the first pose is held
    before the first time and the last after the last time. The path starts at the table's first pose, whatever the
    robot's: an initial error that the controller corrects (``start`` is the table's first row).

    Args:
        t: K ≥ 2 increasing times [s] (inline samples), or None with ``file``.
        poses: K poses ``[x, y, z, rx, ry, rz]`` (inline samples), or None with ``file``.
        file: a CSV table with the columns ``t, x, y, z, rx, ry, rz``.
    """

    kind = "task_data"

    t: np.ndarray
    poses: np.ndarray
    file: str | None = None
    start: np.ndarray | str = field(default="current", compare=False)
    posture: np.ndarray | None = field(default=None, compare=False)

    def __init__(self, t: ArrayLike | None = None, poses: ArrayLike | None = None, file: str | None = None) -> None:
        if (file is None) == (poses is None):
            raise InvalidTrajectory("give a pose table file, or the samples t and poses (not both)")
        if file is not None:
            t, poses = read_pose_table(file)
        ts, rows = as_times(t if t is not None else []), float_array("poses", [] if poses is None else poses)
        if rows.ndim != 2 or rows.shape != (len(ts), 6) or len(ts) < 2:
            raise InvalidTrajectory(
                f"poses: expected K >= 2 rows [x, y, z, rx, ry, rz], one per time, got shape {rows.shape} for "
                f"{len(ts)} times"
            )
        if not np.all(np.diff(ts) > 0):
            raise InvalidTrajectory(f"t: expected increasing times [s], got {ts.tolist()}")
        object.__setattr__(self, "t", read_only(ts))
        object.__setattr__(self, "poses", read_only(rows))
        object.__setattr__(self, "file", file)
        object.__setattr__(self, "start", read_only(rows[0].copy()))
        object.__setattr__(self, "posture", None)

    @property
    def duration(self) -> float:
        """The table's span [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def t_end(self) -> float:
        """The last time [s]."""
        return float(self.t[-1])

    def path(self, t: np.ndarray, start: Pose) -> TaskSample:  # noqa: D102 - documented on the base
        from scipy.interpolate import CubicSpline
        from scipy.spatial.transform import Rotation, RotationSpline

        tc = np.clip(t, self.t[0], self.t[-1])
        inside = ((t >= self.t[0]) & (t <= self.t[-1]))[:, None]
        spline = CubicSpline(self.t.copy(), self.poses[:, :3].copy(), bc_type="clamped")
        rotations = RotationSpline(self.t.copy(), Rotation.from_rotvec(self.poses[:, 3:].copy()))
        p = spline(tc)
        rot = rotations(tc).as_matrix().reshape(len(t), 3, 3)
        # SciPy's rates are in the body frame: ω = R ω_b, ω̇ = R ω̇_b (world frame; ω_b × ω_b = 0)
        omega = np.einsum("nij,nj->ni", rot, rotations(tc, 1))
        domega = np.einsum("nij,nj->ni", rot, rotations(tc, 2))
        v = np.hstack([spline(tc, 1), omega]) * inside
        a = np.hstack([spline(tc, 2), domega]) * inside
        return TaskSample(t, p, rot, v, a)

    def waypoints(self, current: Pose) -> list[Pose]:
        """Every pose of the table."""
        import pinocchio as pin

        return [Pose(row[:3].copy(), pin.exp3(row[3:])) for row in self.poses]

    def to_dict(self) -> dict[str, Any]:  # noqa: D102 - documented on the base
        if self.file is not None:
            return {"kind": self.kind, "file": self.file}
        return {"kind": self.kind, "t": to_list(self.t), "poses": [to_list(p) for p in self.poses]}
