"""Rest-to-rest minimum-jerk quintic between two joint positions."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.trajectories.base import (
    Trajectory,
    TrajectorySample,
    as_times,
    finite_scalar,
    infer_n,
    joint_vector,
    positive,
)

#: Peak of ds/du for the minimum-jerk blend s(u) = 10u³ − 15u⁴ + 6u⁵ (reached at u = 1/2).
QUINTIC_PEAK_SPEED_FACTOR = 15.0 / 8.0


@dataclass(frozen=True, eq=False, init=False, slots=True)
class Quintic(Trajectory):
    r"""Minimum-jerk motion from ``q_start`` to ``q_end``, at rest (zero v and a) at both ends.

    .. math::
        q_{des}(t) = q_{start} + (q_{end} - q_{start})\, s(u), \quad
        s(u) = 10u^3 - 15u^4 + 6u^5, \quad u = \mathrm{clip}((t - t_{start}) / T, 0, 1)

    so q_des is constant before ``t_start`` and after ``t_start + duration``. The peak speed
    per joint is 15/8 · |Δq| / T, at mid-time.

    Args:
        q_start: start positions [rad], shape (n,) (a scalar is broadcast).
        q_end: end positions [rad], shape (n,) (a scalar is broadcast).
        duration: motion time T [s], > 0.
        t_start: time the motion starts [s].
    """

    kind = "quintic"

    q_start: np.ndarray
    q_end: np.ndarray
    # field(): no default (a bare annotation would take the base's abstract property as one).
    duration: float = field()
    t_start: float = 0.0

    def __init__(self, q_start: ArrayLike, q_end: ArrayLike, duration: float, t_start: float = 0.0) -> None:
        n = infer_n(q_start=q_start, q_end=q_end)
        object.__setattr__(self, "q_start", joint_vector("q_start", q_start, n))
        object.__setattr__(self, "q_end", joint_vector("q_end", q_end, n))
        object.__setattr__(self, "duration", positive("duration", finite_scalar("duration", duration), "s"))
        object.__setattr__(self, "t_start", finite_scalar("t_start", t_start))

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q_start.shape[0]

    @property
    def t_end(self) -> float:
        """Time [s] the motion ends (q_des = q_end from then on)."""
        return self.t_start + self.duration

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Desired q [rad], v [rad/s], a [rad/s²] at the times t [s]; shapes (N, n)."""
        ts = as_times(t)
        u = np.clip((ts - self.t_start) / self.duration, 0.0, 1.0)
        start, end = int(np.searchsorted(u, 0.0, "right")), int(np.searchsorted(u, 1.0, "left"))
        if len(u) < 2 or not np.all(u[1:] >= u[:-1]) or (start, end) == (0, len(u)):
            return TrajectorySample(ts, *self._at(u))  # unsorted times (or no rest): the formula on every row
        # Before the start and after the end the motion rests: those rows are the formula's at u = 0 and u = 1
        # (the same numbers, bit for bit, evaluated once), the formula on the moving rows alone.
        out = [np.empty((len(u), self.n)) for _ in range(3)]
        for rows, values in ((slice(0, start), self._at(np.zeros(1))), (slice(end, None), self._at(np.ones(1)))):
            for x, row in zip(out, values, strict=True):
                x[rows] = row
        for x, moving in zip(out, self._at(u[start:end]), strict=True):
            x[start:end] = moving
        return TrajectorySample(ts, *out)

    def _at(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, v, a at the phases u = (t − t_start) / duration in [0, 1], shapes (N, n) from (N,)."""
        T, u = self.duration, u[:, None]
        s = u**3 * (10 + u * (-15 + 6 * u))
        ds = 30 * u**2 * (1 + u * (-2 + u))  # = 30u²(1 − u)²
        dds = 60 * u * (1 + u * (-3 + 2 * u))  # = 60u(1 − u)(1 − 2u)
        dq = self.q_end - self.q_start  # (n,)
        q = self.q_start + dq * s
        q[u[:, 0] >= 1.0] = self.q_end  # exact end value
        return q, dq * ds / T, dq * dds / T**2

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "quintic", "q_start", "q_end", "duration", "t_start"}``."""
        return {
            "kind": self.kind,
            "q_start": self.q_start.tolist(),
            "q_end": self.q_end.tolist(),
            "duration": self.duration,
            "t_start": self.t_start,
        }
