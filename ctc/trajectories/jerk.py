"""Jerk-limited timing of waypoints with Ruckig (Berscheid & Kröger 2021, the ``ruckig`` package).

``timing = "jerk_limited"``: from waypoint to waypoint, the time-optimal motion from rest to rest under per-joint
limits of |q̇|, |q̈| and |dq̈/dt|, phase-synchronised (every joint starts and stops together and the motion
stays on the straight segment between the two waypoints in joint space). It stops at every waypoint: Ruckig's
free version plans between states, not through intermediate waypoints. q, q̇, q̈ are continuous; the jerk is
piecewise constant.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.trajectories.base import TrajectorySample, as_times
from ctc.trajectories.timing import JointLimits, optional_module

__all__ = ["JerkLimitedMotion", "jerk_limited_motion"]


@dataclass(frozen=True, eq=False)
class JerkLimitedMotion:
    """Rest-to-rest Ruckig motions between K waypoints, one after the other from t = 0.

    Attributes:
        positions: the waypoints [rad], shape (K, n).
        velocity: |q̇| limits [rad/s], shape (n,).
        acceleration: |q̈| limits [rad/s²], shape (n,).
        jerk: jerk limits [rad/s³], shape (n,).
        starts: the time each segment starts [s], shape (K,) (the last: the motion's end).
    """

    positions: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    starts: np.ndarray = field(init=False)
    _segments: list[Any] = field(init=False, default_factory=list, repr=False)

    def __post_init__(self) -> None:
        """Plan every segment (Ruckig) and their start times."""
        segments = self._plan()
        durations = [float(s.duration) for s in segments]
        object.__setattr__(self, "starts", np.concatenate([[0.0], np.cumsum(durations)]))

    def _plan(self) -> list[Any]:
        """Ruckig's trajectories of the segments (planned again after unpickling: they do not pickle)."""
        if self._segments:
            return self._segments
        ruckig = optional_module("ruckig", "timing 'jerk_limited'")
        n = self.positions.shape[1]
        planner = ruckig.Ruckig(n)
        for k in range(len(self.positions) - 1):
            inp = ruckig.InputParameter(n)
            inp.current_position, inp.target_position = self.positions[k].tolist(), self.positions[k + 1].tolist()
            inp.current_velocity = inp.current_acceleration = inp.target_velocity = inp.target_acceleration = [0.0] * n
            inp.max_velocity, inp.max_acceleration = self.velocity.tolist(), self.acceleration.tolist()
            inp.max_jerk = self.jerk.tolist()
            inp.synchronization = ruckig.Synchronization.Phase
            trajectory = ruckig.Trajectory(n)
            result = planner.calculate(inp, trajectory)
            if result not in (ruckig.Result.Working, ruckig.Result.Finished):
                raise InvalidTrajectory(f"jerk-limited timing: Ruckig finds no motion from waypoint {k} to {k + 1} "
                                        f"within the limits ({result})")  # fmt: skip
            self._segments.append(trajectory)
        return self._segments

    def __getstate__(self) -> dict[str, Any]:
        """The state without Ruckig's objects (planned again when used)."""
        return {**self.__dict__, "_segments": []}

    @property
    def duration(self) -> float:
        """How long the motion lasts [s]."""
        return float(self.starts[-1])

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Desired q [rad], v [rad/s], a [rad/s²] at the times t [s]; shapes (N, n); held at rest outside."""
        ts = as_times(t)
        segments = self._plan()
        n = self.positions.shape[1]
        q, v, a = np.empty((len(ts), n)), np.zeros((len(ts), n)), np.zeros((len(ts), n))
        k = np.clip(np.searchsorted(self.starts, ts, side="right") - 1, 0, len(segments) - 1)
        for row, (tk, seg) in enumerate(zip(ts, k, strict=True)):
            if tk <= 0.0:
                q[row] = self.positions[0]
            elif tk >= self.starts[-1]:
                q[row] = self.positions[-1]
            else:
                p, dp, ddp = segments[seg].at_time(float(tk - self.starts[seg]))
                q[row], v[row], a[row] = p, dp, ddp
        return TrajectorySample(t=ts, q=q, v=v, a=a)


def jerk_limited_motion(positions: np.ndarray, limits: JointLimits, names: Sequence[str]) -> JerkLimitedMotion:
    """The jerk-limited motion through the waypoints (module docstring).

    Raises:
        InvalidConfig: a joint without a finite velocity, acceleration or jerk limit (named).
        InvalidTrajectory: Ruckig's failure.
    """
    for key, values in (("velocity_limit", limits.velocity), ("acceleration_limit", limits.acceleration),
                        ("jerk_limit", limits.jerk)):  # fmt: skip
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            joint = names[int(bad[0])] if len(names) == len(values) else str(int(bad[0]))
            raise InvalidConfig(f"trajectory.{key}", f"joint {joint!r} has none (the URDF gives none): Ruckig "
                                "needs a finite limit on every joint")  # fmt: skip
    return JerkLimitedMotion(np.asarray(positions, dtype=float), limits.velocity, limits.acceleration, limits.jerk)
