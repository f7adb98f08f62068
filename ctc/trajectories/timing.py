"""Timing from limits: the ``timing`` of a geometric path (waypoints or data) and its ``*_limit`` keys.

A timed path is not timed by its own times: for a robot (:meth:`~ctc.trajectories.base.Trajectory.for_robot`)
it is retimed from rest to rest under per-joint limits, ``time_optimal`` (TOPP-RA: velocity, acceleration and
torque limits, :mod:`ctc.trajectories.topp`) or ``jerk_limited`` (Ruckig: velocity, acceleration and jerk
limits, waypoints only, :mod:`ctc.trajectories.jerk`). ``"urdf"`` takes a URDF's ``<limit velocity effort>``
(a joint without one is unlimited); a URDF holds no acceleration or jerk limits.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np

from ctc.exceptions import InvalidConfig

if TYPE_CHECKING:
    from ctc.robot import Robot

__all__ = ["LIMIT_KEYS", "TIMINGS", "JointLimits", "Timing", "TimingKind", "optional_module"]

#: The timings of a geometric path.
TimingKind = Literal["time_optimal", "jerk_limited"]
TIMINGS: tuple[TimingKind, ...] = get_args(TimingKind)
#: The limit keys of a timing, in the order a table lists them.
LIMIT_KEYS = ("velocity_limit", "acceleration_limit", "torque_limit", "jerk_limit")

Limit = str | float | tuple[float, ...] | None


def optional_module(name: str, what: str) -> Any:
    """Import an optional package, or refuse by key naming the install extra.

    Raises:
        InvalidConfig: the package is not installed (key ``trajectory.timing``).
    """
    try:
        return importlib.import_module(name)
    except ImportError:
        raise InvalidConfig(
            "trajectory.timing", f"{what} needs the {name} package, which is not installed: pip install 'ctc[motion]'"
        ) from None


def _limit(key: str, value: Any, urdf: bool) -> Limit:
    """A limit as given: "urdf" (where a URDF has it), one positive number, or one per joint; None: none."""
    if value is None:
        return None
    if isinstance(value, str):
        if value == "urdf" and urdf:
            return value
        hint = "" if urdf else " (a URDF holds no such limit)"
        raise InvalidConfig(f"trajectory.{key}", f"expected {'urdf, ' if urdf else ''}one number or one per joint"
                            f"{hint}, got {value!r}")  # fmt: skip
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or not np.all(arr > 0):
        raise InvalidConfig(f"trajectory.{key}", f"expected positive finite limits (one number or one per joint), "
                            f"got {np.asarray(value).tolist()!r}")  # fmt: skip
    return float(arr) if arr.ndim == 0 else tuple(float(x) for x in arr)


@dataclass(frozen=True)
class JointLimits:
    """Limits per joint, each shape (n,), inf where a joint has none.

    Attributes:
        velocity: |q̇| limits [rad/s | m/s].
        acceleration: |q̈| limits [rad/s² | m/s²].
        torque: |τ| limits [N m | N].
        jerk: |dq̈/dt| limits [rad/s³ | m/s³].
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    torque: np.ndarray
    jerk: np.ndarray


@dataclass(frozen=True)
class Timing:
    """How a geometric path is timed, and under which limits (the ``timing`` and ``*_limit`` keys).

    Attributes:
        kind: "time_optimal" (TOPP-RA, :mod:`ctc.trajectories.topp`) or "jerk_limited" (Ruckig, waypoints only).
        velocity_limit: "urdf" (the URDF's ``velocity``), one number or one per joint [rad/s | m/s].
        acceleration_limit: one number or one per joint [rad/s² | m/s²]; None: none (a URDF holds none).
        torque_limit: "urdf" (the URDF's ``effort``; joints without one are unlimited), one number or one per
            joint [N m | N]; None: none. Time-optimal timing only.
        jerk_limit: one number or one per joint [rad/s³ | m/s³]; jerk-limited timing only (required there).

    Defaults: velocity "urdf", and torque "urdf" for the time-optimal timing; a jerk-limited one needs
    acceleration and jerk limits.
    """

    kind: TimingKind
    velocity_limit: Limit = "urdf"
    acceleration_limit: Limit = None
    torque_limit: Limit = None
    jerk_limit: Limit = None

    def __post_init__(self) -> None:
        """Check the kind and every limit (named by its key)."""
        if self.kind not in TIMINGS:
            raise InvalidConfig("trajectory.timing", f"unknown timing {self.kind!r}", valid=TIMINGS)
        for key, urdf in zip(LIMIT_KEYS, (True, False, True, False), strict=True):
            object.__setattr__(self, key, _limit(key, getattr(self, key), urdf))
        if self.kind == "time_optimal" and self.jerk_limit is not None:
            raise InvalidConfig("trajectory.jerk_limit", "a jerk limit is for timing 'jerk_limited' (TOPP-RA "
                                "bounds velocity, acceleration and torque)")  # fmt: skip
        if self.kind == "jerk_limited":
            if self.torque_limit is not None:
                raise InvalidConfig("trajectory.torque_limit", "a torque limit is for timing 'time_optimal' "
                                    "(Ruckig bounds velocity, acceleration and jerk)")  # fmt: skip
            for key in ("acceleration_limit", "jerk_limit"):
                if getattr(self, key) is None:
                    raise InvalidConfig(f"trajectory.{key}", "missing, required for timing 'jerk_limited'")

    @classmethod
    def of(cls, kind: str, **limits: Any) -> Timing:
        """A timing with this kind's defaults for the limits not given (None)."""
        given = {k: v for k, v in limits.items() if v is not None}
        if kind == "time_optimal":
            given.setdefault("torque_limit", "urdf")
        return cls(kind, **given)  # type: ignore[arg-type]  # the kind is checked by the constructor

    def to_dict(self) -> dict[str, Any]:
        """``{"timing": kind, "velocity_limit": ..., ...}``: the keys it adds to a trajectory table."""
        out: dict[str, Any] = {"timing": self.kind}
        for key in LIMIT_KEYS:
            value = getattr(self, key)
            if value is not None:
                out[key] = list(value) if isinstance(value, tuple) else value
        return out

    def limits(self, robot: Robot, n: int) -> JointLimits:
        """The limits per joint for ``robot`` (n = its nv), inf where none.

        Raises:
            InvalidConfig: a list of limits not of length n (named by key).
        """

        def per_joint(key: str, urdf: np.ndarray) -> np.ndarray:
            value = getattr(self, key)
            if value is None:
                return np.full(n, np.inf)
            if value == "urdf":
                return np.asarray(urdf, dtype=float)
            arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)) if np.ndim(value) == 0 else np.asarray(value)
            if arr.shape != (n,):
                raise InvalidConfig(
                    f"trajectory.{key}", f"expected one number or {n} (one per joint), got {len(value)}"
                )
            return np.array(arr, dtype=float)

        return JointLimits(
            per_joint("velocity_limit", robot.velocity_limits()),
            per_joint("acceleration_limit", np.full(n, np.inf)),
            per_joint("torque_limit", robot.effort_limits()),
            per_joint("jerk_limit", np.full(n, np.inf)),
        )
