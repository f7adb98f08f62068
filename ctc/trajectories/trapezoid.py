"""Trapezoidal velocity profile per joint, synchronised so that all joints start and end together."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import (
    Trajectory,
    TrajectorySample,
    as_times,
    finite_scalar,
    infer_n,
    joint_vector,
    positive,
)

#: The longest motion time [s] a trapezoid is timed over (T² and the distances stay far inside double range).
MAX_DURATION = 1e100


def time_optimal_durations(distance: np.ndarray, v_max: np.ndarray, a_max: np.ndarray) -> np.ndarray:
    """Shortest rest-to-rest time [s] of each joint alone under |v| ≤ v_max, |a| ≤ a_max.

    Trapezoidal ``D/v + v/a`` when the cruise speed is reached (``D ≥ v²/a``), else
    triangular ``2 sqrt(D/a)``.

    Args:
        distance: |q_end − q_start| [rad], shape (n,).
        v_max: speed limits [rad/s], shape (n,).
        a_max: acceleration limits [rad/s²], shape (n,).
    """
    trapezoidal = distance >= v_max**2 / a_max
    return np.where(trapezoidal, distance / v_max + v_max / a_max, 2.0 * np.sqrt(distance / a_max))


@dataclass(frozen=True, eq=False, init=False)
class Trapezoid(Trajectory):
    r"""Rest-to-rest motion with a trapezoidal (or triangular) velocity profile per joint.

    **Synchronisation.** Each joint alone could finish in its time-optimal time T_i (see
    :func:`time_optimal_durations`). The motion time is the slowest one, ``T = max_i T_i``;
    that joint moves time-optimally. Every other joint keeps its own acceleration a_max_i and
    lowers its cruise speed to the value that makes it arrive exactly at T:

    .. math::
        D_i = v_i (T - v_i / a_i) \;\Rightarrow\;
        v_i = \frac{2 D_i}{T + \sqrt{T^2 - 4 D_i / a_i}} \le v_{max,i}

    (the smaller root; real since T ≥ T_i ≥ 2 sqrt(D_i/a_i)). Joint i accelerates at a_max_i
    for v_i/a_i seconds, cruises at v_i, and brakes symmetrically. A profile is triangular
    when its cruise phase has zero length. All joints start at ``t_start`` and stop at
    ``t_start + duration``; joints with q_start = q_end stay still. The path is not a straight
    line in joint space unless all joints have proportional limits.

    Args:
        q_start: start positions [rad], shape (n,) (a scalar is broadcast).
        q_end: end positions [rad], shape (n,).
        v_max: speed limits [rad/s], > 0, scalar or shape (n,).
        a_max: acceleration limits [rad/s²], > 0, scalar or shape (n,).
        t_start: time the motion starts [s].
    """

    kind = "trapezoid"

    q_start: np.ndarray
    q_end: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    t_start: float = 0.0
    # The synchronised profile, derived from the parameters.
    _T: float = field(init=False, repr=False, compare=False)
    _cruise: np.ndarray = field(init=False, repr=False, compare=False)
    _t_acc: np.ndarray = field(init=False, repr=False, compare=False)

    def __init__(
        self, q_start: ArrayLike, q_end: ArrayLike, v_max: ArrayLike, a_max: ArrayLike, t_start: float = 0.0
    ) -> None:
        n = infer_n(q_start=q_start, q_end=q_end, v_max=v_max, a_max=a_max)
        object.__setattr__(self, "q_start", joint_vector("q_start", q_start, n))
        object.__setattr__(self, "q_end", joint_vector("q_end", q_end, n))
        object.__setattr__(self, "v_max", positive("v_max", joint_vector("v_max", v_max, n), "rad/s"))
        object.__setattr__(self, "a_max", positive("a_max", joint_vector("a_max", a_max, n), "rad/s²"))
        object.__setattr__(self, "t_start", finite_scalar("t_start", t_start))
        with np.errstate(over="ignore", invalid="ignore"):
            dist = np.abs(self.q_end - self.q_start)  # (n,)
            t_opt = time_optimal_durations(dist, self.v_max, self.a_max)  # (n,)
        T = float(np.max(t_opt))
        if not (np.all(np.isfinite(dist)) and T <= MAX_DURATION):
            raise InvalidTrajectory(
                f"trapezoid: q_start {self.q_start.tolist()}, q_end {self.q_end.tolist()}, "
                f"v_max {self.v_max.tolist()}, a_max {self.a_max.tolist()} give a motion time of {T:.3g} s: "
                f"more than {MAX_DURATION:.0e} s"
            )
        # The slowest joint(s) keep their own optimal profile; computing it from the root below
        # would lose half the digits (the square root of a rounding error) in the triangular case.
        own = np.minimum(self.v_max, np.sqrt(self.a_max * dist))
        if T > 0:
            slowed = 2 * dist / (T + np.sqrt(np.maximum(T**2 - 4 * dist / self.a_max, 0.0)))
            cruise = np.where(t_opt == T, own, slowed)
        else:
            cruise = np.zeros(n)
        object.__setattr__(self, "_T", T)
        object.__setattr__(self, "_cruise", cruise)
        object.__setattr__(self, "_t_acc", cruise / self.a_max)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q_start.shape[0]

    @property
    def duration(self) -> float:
        """Synchronised motion time T [s] (0 when q_start = q_end)."""
        return self._T

    @property
    def t_end(self) -> float:
        """Time [s] the motion ends."""
        return self.t_start + self.duration

    @property
    def acceleration_time(self) -> np.ndarray:
        """Length of each joint's acceleration (and braking) phase [s], shape (n,)."""
        return self._t_acc.copy()

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Desired q [rad], v [rad/s], a [rad/s²] at the times t [s]; shapes (N, n)."""
        ts = as_times(t)
        T, vc, ta = self._T, self._cruise, self._t_acc
        sign = np.sign(self.q_end - self.q_start)  # (n,)
        acc = sign * self.a_max  # (n,)
        elapsed = (ts - self.t_start)[:, None]  # time since the start, (N, 1)
        r = T - elapsed  # time to go, (N, 1)
        accel = elapsed < ta  # (N, n)
        brake = r <= ta
        q = np.where(
            accel,
            self.q_start + 0.5 * acc * elapsed**2,
            np.where(brake, self.q_end - 0.5 * acc * r**2, self.q_start + sign * vc * (elapsed - 0.5 * ta)),
        )
        v = np.where(accel, acc * elapsed, np.where(brake, acc * r, sign * vc))
        a = np.where(accel, acc, np.where(brake, -acc, 0.0))
        before, after = elapsed[:, 0] < 0, r[:, 0] <= 0
        q[before], v[before], a[before] = self.q_start, 0.0, 0.0
        q[after], v[after], a[after] = self.q_end, 0.0, 0.0
        return TrajectorySample(t=ts, q=q, v=v, a=a)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "trapezoid", "q_start", "q_end", "v_max", "a_max", "t_start"}``."""
        return {
            "kind": self.kind,
            "q_start": self.q_start.tolist(),
            "q_end": self.q_end.tolist(),
            "v_max": self.v_max.tolist(),
            "a_max": self.a_max.tolist(),
            "t_start": self.t_start,
        }
