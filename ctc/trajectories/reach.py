"""The default motion for an arbitrary robot: a seeded random reach inside the joint limits (issue 4)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import finite_scalar, positive
from ctc.trajectories.quintic import QUINTIC_PEAK_SPEED_FACTOR, Quintic

if TYPE_CHECKING:
    from ctc.robot import Robot

#: random_reach keeps the quintic's peak speed at or below this fraction of each joint's speed limit.
SPEED_LIMIT_FRACTION = 0.9


def velocity_coordinates(robot: Robot, q: ArrayLike) -> np.ndarray:
    """The trajectory coordinates x of a configuration q, shape (nv,), with ``pin.integrate(model, neutral, x) = q``.

    For revolute and prismatic joints x is q itself (their neutral value is 0); for a
    continuous joint (nq = 2: cos θ, sin θ) it is the angle θ = atan2(sin θ, cos θ) in [−π, π].

    Args:
        robot: the robot.
        q: a configuration [rad or m], shape (nq,).
    """
    config = np.asarray(q, dtype=float)
    if config.shape != (robot.nq,):
        raise InvalidTrajectory(f"q: expected shape ({robot.nq},) (nq), got {config.shape}")
    return np.asarray(pin.difference(robot.model, pin.neutral(robot.model), config), dtype=float)


def velocity_coordinate_limits(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper limits of the trajectory coordinates, shapes (nv,), (nv,); ±inf where unlimited.

    Joints with nq = nv take ``robot.position_limits()`` (minus the neutral value, 0 for
    revolute and prismatic joints); continuous joints are unlimited.
    """
    lower_q, upper_q = robot.position_limits()
    neutral = pin.neutral(robot.model)
    lower, upper = np.full(robot.nv, -np.inf), np.full(robot.nv, np.inf)
    for jid in range(1, robot.model.njoints):
        j = robot.model.joints[jid]
        if j.nq == j.nv:
            iq, iv = slice(j.idx_q, j.idx_q + j.nq), slice(j.idx_v, j.idx_v + j.nv)
            lower[iv], upper[iv] = lower_q[iq] - neutral[iq], upper_q[iq] - neutral[iq]
    return lower, upper


def _check_start(robot: Robot, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
    outside = np.flatnonzero((x0 < lower) | (x0 > upper))
    if outside.size:
        i = int(outside[0])
        raise InvalidTrajectory(
            f"robot.q_ref: joint {robot.dof_names[i]!r} starts at {x0[i]:.6g}, outside its position limits "
            f"[{lower[i]:.6g}, {upper[i]:.6g}]; give the robot a reference configuration inside the limits"
        )


def random_reach(robot: Robot, duration: float = 2.0, seed: int = 0, margin: float = 0.1) -> Quintic:
    """A minimum-jerk reach from the robot's reference configuration to a random point inside its limits.

    The start is ``robot.q_ref`` in trajectory coordinates (:func:`velocity_coordinates`). The goal
    is drawn uniformly (generator ``numpy.random.default_rng(seed)``), per joint, in the position
    limits shrunk by ``margin`` of their range at each side, ``[lo + m (hi − lo), hi − m (hi − lo)]``;
    for a joint without limits (continuous, or none in the URDF), in [x0 − π, x0 + π] around its
    start. The quintic moves on the straight segment from start to goal, so it stays inside the
    limits when the start does.

    The duration is lengthened when needed so that each joint's peak speed 15/8 · |Δq| / T stays
    at or below 90 % of its speed limit (``robot.velocity_limits()``, inf meaning none):
    T = max(duration, max_i 15/8 · |Δq_i| / (0.9 · v_limit_i)).

    Args:
        robot: the robot.
        duration: the wanted motion time [s], > 0 (a lower bound).
        seed: seed of the random goal.
        margin: fraction of each joint's range kept free at both ends, in [0, 0.5).

    Returns:
        the :class:`Quintic` (n = robot.nv), starting at t = 0.

    Raises:
        InvalidTrajectory: bad duration or margin, or ``robot.q_ref`` outside the position limits.
    """
    duration = float(positive("duration", finite_scalar("duration", duration), "s"))
    margin = finite_scalar("margin", margin)
    if not 0.0 <= margin < 0.5:
        raise InvalidTrajectory(f"margin: expected a fraction of the joint range in [0, 0.5), got {margin}")
    x0 = velocity_coordinates(robot, robot.q_ref)
    lower, upper = velocity_coordinate_limits(robot)
    _check_start(robot, x0, lower, upper)
    limited = np.isfinite(lower) & np.isfinite(upper)
    span = np.where(limited, upper - lower, 0.0)
    lo = np.where(limited, lower + margin * span, x0 - np.pi)
    hi = np.where(limited, upper - margin * span, x0 + np.pi)
    goal = np.random.default_rng(seed).uniform(lo, hi)
    v_allowed = SPEED_LIMIT_FRACTION * robot.velocity_limits()  # (nv,), inf where no limit
    needed = QUINTIC_PEAK_SPEED_FACTOR * np.abs(goal - x0) / v_allowed
    return Quintic(q_start=x0, q_end=goal, duration=max(duration, float(np.max(needed))))
