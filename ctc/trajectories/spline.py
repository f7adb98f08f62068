r"""Splines through via points that keep moving: C² (the default of ``kind = "waypoints"``) or minimum-jerk.

Both pass through every waypoint at its time and start and end at rest (q̇ = q̈ = 0), with free interior
velocities and accelerations (the spline chooses them), so q̈_des is continuous through the knots:

- ``interpolation = "spline"``: the cubic C² spline with v = a = 0 at both ends (knots at the waypoint
  times, two more in the middle of the first and the last interval for the two extra end conditions:
  Biagiotti & Melchiorri, *Trajectory Planning for Automatic Machines and Robots*, §4.4.4);
- ``interpolation = "minimum_jerk"``: the quintic C⁴ spline with v = a = 0 at both ends, which of all
  motions through the waypoints at rest at both ends has the least :math:`\int \dddot q^2\,dt`
  (Flash & Hogan 1985, via points); between two waypoints alone it is the minimum-jerk quintic
  :math:`10u^3 - 15u^4 + 6u^5`;
- ``interpolation = "quintic_pieces"`` is :class:`~ctc.trajectories.waypoints.Waypoints` (zero acceleration
  at every knot: what ``kind = "waypoints"`` meant before, and still means for a table with ``velocities``).

With a ``timing`` (:mod:`ctc.trajectories.timing`) the waypoints are a geometric path instead, timed for a
robot's limits: times are not needed (given, they are the path's parameter; else the chord length in joint
space is); ``time_optimal`` follows the natural cubic spline through the positions, ``jerk_limited`` the
straight segments between them (:mod:`ctc.trajectories.jerk`). Splines are SciPy's
(``scipy.interpolate.make_interp_spline``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.trajectories.base import Trajectory, TrajectorySample, as_times, float_array, joint_matrix, read_only
from ctc.trajectories.timing import Timing
from ctc.trajectories.topp import GeometricPath, time_optimal_motion

if TYPE_CHECKING:
    from ctc.robot import Robot

__all__ = ["INTERPOLATIONS", "Interpolation", "WaypointSpline", "interp_spline"]

#: How ``kind = "waypoints"`` goes through its waypoints; the first is the default.
Interpolation = Literal["spline", "minimum_jerk", "quintic_pieces"]
INTERPOLATIONS: tuple[Interpolation, ...] = get_args(Interpolation)


def interp_spline(x: np.ndarray, y: np.ndarray, **kwargs: Any) -> Any:
    """``scipy.interpolate.make_interp_spline(x, y, **kwargs)`` (SciPy imported when a spline is made).

    Raises:
        InvalidConfig: SciPy is not installed.
        InvalidTrajectory: SciPy cannot make the spline (times too close for its equations).
    """
    try:
        from scipy.interpolate import make_interp_spline
    except ImportError:
        raise InvalidConfig("trajectory", "splines need SciPy, which is not installed: pip install scipy") from None
    try:
        return make_interp_spline(x, y, **kwargs)
    except (ValueError, np.linalg.LinAlgError) as err:  # times too close for the spline's equations
        raise InvalidTrajectory(f"times: no spline through these points ({err}); spread the times apart") from None


def _at_rest(n: int) -> tuple[list[tuple[int, np.ndarray]], list[tuple[int, np.ndarray]]]:
    """End conditions q̇ = q̈ = 0 at both ends (``make_interp_spline``'s ``bc_type``)."""
    zero = np.zeros(n)
    return [(1, zero), (2, zero)], [(1, zero), (2, zero)]


def _fit(times: np.ndarray, positions: np.ndarray, interpolation: str) -> Any:
    """The spline of ``interpolation`` through the waypoints, at rest at both ends."""
    n = positions.shape[1]
    if interpolation == "minimum_jerk":
        return interp_spline(times, positions, k=5, bc_type=_at_rest(n))
    h_first, h_last = times[1] - times[0], times[-1] - times[-2]
    if len(times) == 2:
        extra = [times[0] + h_first / 3, times[0] + 2 * h_first / 3]
    else:
        extra = [times[0] + h_first / 2, times[-1] - h_last / 2]
    knots = np.concatenate([[times[0]] * 4, [extra[0]], times[1:-1], [extra[1]], [times[-1]] * 4])
    return interp_spline(times, positions, k=3, t=knots, bc_type=_at_rest(n))


def _path_parameter(positions: np.ndarray) -> np.ndarray:
    """The chord length in joint space at each waypoint [rad], shape (K,).

    Raises:
        InvalidTrajectory: a waypoint equal to the one before (the path would not move between them).
    """
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    if np.any(steps == 0):
        k = int(np.argmin(steps > 0)) + 1
        raise InvalidTrajectory(f"positions[{k}]: equal to positions[{k - 1}]; a timed path must move between them")
    return np.concatenate([[0.0], np.cumsum(steps)])


@dataclass(frozen=True, eq=False, init=False)
class WaypointSpline(Trajectory):
    """A spline through K waypoints, at rest at both ends (module docstring); or, with a timing, a timed path.

    Args:
        times: waypoint times [s], strictly increasing, shape (K,), K ≥ 2; None with a timing (the path's
            parameter is then the chord length).
        positions: waypoint positions [rad], shape (K, n).
        interpolation: "spline" (cubic C²) or "minimum_jerk" (quintic); with a timing, "spline".
        timing: how the path is timed for a robot (None: by the times); see :meth:`for_robot`.

    Outside [times[0], times[-1]] (a timed motion: [0, its duration]) q_des holds the first / last position.
    """

    kind = "waypoints"

    times: np.ndarray | None
    positions: np.ndarray
    interpolation: str
    timing: Timing | None
    fitted: Any = field(compare=False, repr=False)  # the spline of the times, or of the path parameter
    motion: Any = field(compare=False, repr=False)  # the timed motion, once built for a robot

    def __init__(
        self,
        times: ArrayLike | None,
        positions: ArrayLike,
        interpolation: str = "spline",
        timing: Timing | None = None,
    ) -> None:
        if interpolation not in ("spline", "minimum_jerk"):
            raise InvalidConfig("trajectory.interpolation", f"unknown interpolation {interpolation!r}",
                                valid=INTERPOLATIONS)  # fmt: skip
        if timing is not None and interpolation != "spline":
            raise InvalidConfig("trajectory.interpolation", f"{interpolation!r} is a timing of its own: leave it "
                                f"out with timing = {timing.kind!r}")  # fmt: skip
        if times is None and timing is None:
            raise InvalidConfig("trajectory.times", "missing, required for waypoints without a timing")
        if times is not None:
            times = _increasing(float_array("times", times))
            positions = joint_matrix("positions", positions, times.shape[0])
        else:
            raw = float_array("positions", positions)
            positions = joint_matrix("positions", raw, raw.shape[0] if raw.ndim == 2 and raw.shape[0] >= 2 else 2)
        object.__setattr__(self, "times", None if times is None else read_only(times))
        object.__setattr__(self, "positions", positions)
        object.__setattr__(self, "interpolation", interpolation)
        object.__setattr__(self, "timing", timing)
        if timing is None:
            assert times is not None
            fitted = _fit(times, positions, interpolation)
        else:
            s = times if times is not None else _path_parameter(positions)
            fitted = interp_spline(s, positions, k=3, bc_type="natural") if timing.kind == "time_optimal" else None
        object.__setattr__(self, "fitted", fitted)
        object.__setattr__(self, "motion", None)

    # ------------------------------------------------------------------ timing

    def for_robot(self, robot: Robot) -> WaypointSpline:
        """Itself (times given), or the timed motion for ``robot``'s limits and dynamics (a timing given).

        Raises:
            InvalidTrajectory: limits the path cannot keep (TOPP-RA's failure, the joint named when it can be).
            InvalidConfig: limits of the wrong length, a timing's package not installed.
        """
        if self.timing is None:
            return self
        limits = self.timing.limits(robot, self.n)
        if self.timing.kind == "time_optimal":
            s = self.times if self.times is not None else _path_parameter(self.positions)
            path = GeometricPath(self.fitted, (float(s[0]), float(s[-1])))
            motion: Any = time_optimal_motion(path, robot, limits, "the waypoint path")
        else:
            from ctc.trajectories.jerk import jerk_limited_motion

            motion = jerk_limited_motion(self.positions, limits, robot.dof_names)
        built = copy.copy(self)
        object.__setattr__(built, "motion", motion)
        return built

    def _timed(self) -> Any:
        if self.motion is None:
            assert self.timing is not None
            raise InvalidTrajectory(
                f"waypoints with timing {self.timing.kind!r} are timed for a robot: use trajectory.for_robot(robot) "
                "(ctc.run, ctc simulate and sweeps do)"
            )
        return self.motion

    # ------------------------------------------------------------------ the trajectory

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.positions.shape[1]

    @property
    def t_start(self) -> float:
        """Time of the first waypoint [s] (0 for a timed motion)."""
        return 0.0 if self.times is None or self.timing is not None else float(self.times[0])

    @property
    def t_end(self) -> float:
        """Time of the last waypoint [s] (a timed motion: its duration)."""
        if self.times is None or self.timing is not None:
            return float(self._timed().duration)
        return float(self.times[-1])

    @property
    def duration(self) -> float:
        """Time from the first to the last waypoint [s]."""
        return self.t_end - self.t_start

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Desired q [rad], v [rad/s], a [rad/s²] at the times t [s]; shapes (N, n)."""
        if self.times is None or self.timing is not None:
            motion: TrajectorySample = self._timed().sample(t)
            return motion
        ts = as_times(t)
        inside = np.clip(ts, self.times[0], self.times[-1])
        spline = self.fitted
        q, v, a = spline(inside), spline(inside, 1), spline(inside, 2)
        outside = (ts < self.times[0]) | (ts > self.times[-1])
        v[outside], a[outside] = 0.0, 0.0
        return TrajectorySample(t=ts, q=q, v=v, a=a)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "waypoints", "interpolation", "times", "positions"}``, or the timing and its limits."""
        out: dict[str, Any] = {"kind": self.kind}
        if self.timing is None:
            out["interpolation"] = self.interpolation
        if self.times is not None:
            out["times"] = self.times.tolist()
        out["positions"] = self.positions.tolist()
        if self.timing is not None:
            out.update(self.timing.to_dict())
        return out


def _increasing(times: np.ndarray) -> np.ndarray:
    if times.ndim != 1 or times.shape[0] < 2:
        raise InvalidTrajectory(f"times: expected at least 2 waypoint times [s] in a 1-D list, got shape {times.shape}")
    steps = np.diff(times)
    if not np.all(steps > 0):
        k = int(np.argmin(steps > 0))
        raise InvalidTrajectory(f"times: expected strictly increasing times, got times[{k}] = {times[k]} then "
                                f"times[{k + 1}] = {times[k + 1]}")  # fmt: skip
    return times
