"""Piecewise quintic motion through time-stamped waypoints, at rest in acceleration at every one.

``interpolation = "quintic_pieces"`` of ``kind = "waypoints"`` (the default is the C² spline of
:mod:`ctc.trajectories.spline`); a table with ``velocities`` and no ``interpolation`` (as ctc saved waypoints
before) means these pieces too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import (
    Trajectory,
    TrajectorySample,
    as_times,
    float_array,
    joint_matrix,
    quintic_hermite,
    read_only,
)


def default_velocities(times: np.ndarray, positions: np.ndarray) -> np.ndarray:
    r"""Waypoint velocities [rad/s], shape (K, n): zero at both ends, the mean of the two neighbouring slopes inside.

    .. math::
        v_k = \tfrac12 \left( \frac{p_k - p_{k-1}}{t_k - t_{k-1}} + \frac{p_{k+1} - p_k}{t_{k+1} - t_k} \right)
    """
    slopes = np.diff(positions, axis=0) / np.diff(times)[:, None]  # (K-1, n)
    v = np.zeros_like(positions)
    v[1:-1] = 0.5 * (slopes[:-1] + slopes[1:])
    return v


@dataclass(frozen=True, eq=False, init=False)
class Waypoints(Trajectory):
    """A piecewise quintic through K time-stamped waypoints.

    Between waypoints k and k+1 the motion is the quintic with position p_k, velocity v_k and
    acceleration 0 at t_k, and p_{k+1}, v_{k+1}, 0 at t_{k+1}. So q_des passes through every
    waypoint at its time, and q, v and a are continuous (C2): the acceleration is zero at
    every waypoint. Before ``times[0]`` and after ``times[-1]`` q_des holds the first / last
    position; for this to be continuous, the first and last velocities must be zero.

    Args:
        times: waypoint times [s], strictly increasing, shape (K,), K ≥ 2.
        positions: waypoint positions [rad], shape (K, n).
        velocities: waypoint velocities [rad/s], shape (K, n), zero in the first and last row.
            Default (``None``): :func:`default_velocities` (zero at the ends, the mean of the
            neighbouring slopes inside); the chosen values are stored in this attribute.
    """

    kind = "waypoints"

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray

    def __init__(self, times: ArrayLike, positions: ArrayLike, velocities: ArrayLike | None = None) -> None:
        times = float_array("times", times)
        if times.ndim != 1 or times.shape[0] < 2:
            raise InvalidTrajectory(
                f"times: expected at least 2 waypoint times [s] in a 1-D list, got shape {times.shape}"
            )
        steps = np.diff(times)
        if not np.all(steps > 0):
            k = int(np.argmin(steps > 0))
            raise InvalidTrajectory(
                f"times: expected strictly increasing times, got times[{k}] = {times[k]} then "
                f"times[{k + 1}] = {times[k + 1]}"
            )
        K = times.shape[0]
        positions = joint_matrix("positions", positions, K)
        if velocities is None:
            velocities = read_only(default_velocities(times, positions))
        else:
            velocities = joint_matrix("velocities", velocities, K, positions.shape[1])
            for row in (0, K - 1):
                if np.any(velocities[row] != 0):
                    raise InvalidTrajectory(
                        f"velocities[{row}]: expected zeros (the motion holds still outside its times), "
                        f"got {velocities[row].tolist()}"
                    )
        object.__setattr__(self, "times", read_only(times))
        object.__setattr__(self, "positions", positions)
        object.__setattr__(self, "velocities", velocities)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.positions.shape[1]

    @property
    def t_start(self) -> float:
        """Time of the first waypoint [s]."""
        return float(self.times[0])

    @property
    def t_end(self) -> float:
        """Time of the last waypoint [s]."""
        return float(self.times[-1])

    @property
    def duration(self) -> float:
        """Time from the first to the last waypoint [s]."""
        return self.t_end - self.t_start

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Desired q [rad], v [rad/s], a [rad/s²] at the times t [s]; shapes (N, n)."""
        ts = as_times(t)
        tk, p, v = self.times, self.positions, self.velocities
        k = np.clip(np.searchsorted(tk, ts, side="right") - 1, 0, tk.shape[0] - 2)  # segment index, (N,)
        h = (tk[k + 1] - tk[k])[:, None]  # (N, 1)
        u = np.clip((ts[:, None] - tk[k][:, None]) / h, 0.0, 1.0)  # (N, 1)
        zero = np.zeros((ts.shape[0], self.n))
        q, qd, qdd = quintic_hermite(u, h, p[k], v[k], zero, p[k + 1], v[k + 1], zero)
        before, after = ts < tk[0], ts >= tk[-1]
        q[before], qd[before], qdd[before] = p[0], 0.0, 0.0
        q[after], qd[after], qdd[after] = p[-1], 0.0, 0.0
        return TrajectorySample(t=ts, q=q, v=qd, a=qdd)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "waypoints", "interpolation": "quintic_pieces", "times", "positions", "velocities"}``."""
        return {
            "kind": self.kind,
            "interpolation": "quintic_pieces",
            "times": self.times.tolist(),
            "positions": self.positions.tolist(),
            "velocities": self.velocities.tolist(),
        }
