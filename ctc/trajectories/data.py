r"""A desired motion from data: samples of q (and optionally q̇, q̈) over time, made one consistent spline.

From positions alone, the degree-5 spline through them (SciPy's ``make_interp_spline``, not-a-knot ends) gives
q, q̇ and q̈ as the analytic derivatives of one spline, so the feed-forward q̈_des is the acceleration of q_des.
Sampled every h seconds from a smooth motion f, it errs by

.. math::
    \max |s^{(j)} - f^{(j)}| \le C_j\, h^{6-j} \max |f^{(6)}|, \quad j = 0, 1, 2

(the order of degree-5 interpolation; :mod:`tests.trajectories.test_data` measures it). With ``smoothing``
σ [rad] the spline is the degree-5 smoothing spline (``make_splrep``) within σ of the samples in the RMS
sense, per joint: :math:`\sum_k (s(t_k) - q_k)^2 \le N \sigma^2`. With velocities the motion is the cubic
Hermite spline of q and q̇ (C¹: q̈ steps at the samples), with velocities and accelerations the quintic
Hermite spline of q, q̇, q̈ (C²: ``BPoly.from_derivatives``).

Outside the samples' span [t_0, t_{N-1}] q_des holds the first or last position with q̇ = q̈ = 0, and says
so once (a :class:`UserWarning`). That is only the motion's own end when it ends at rest: at either end,
|q̇| and |q̈| within :data:`REST_FRACTION` of their peaks over the samples (and 1e-9). A table that ends
while still moving is shorter than the run that asks for times beyond it: that is refused, by file.

The samples come from a table file (:mod:`ctc.trajectories.table`: its columns are matched to the robot's
joints when the run is built, :meth:`DataTrajectory.for_robot`; a run spec saves the file's path and SHA-256)
or from arrays (:func:`trajectory_from_samples`; a run spec saves them inline). A ``timing``
(:mod:`ctc.trajectories.timing`) takes the spline as a geometric path (its parameter the table's t) and
retimes it for the robot's limits.
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.trajectories.base import Trajectory, TrajectorySample, as_times, finite_scalar, float_array, read_only
from ctc.trajectories.spline import interp_spline
from ctc.trajectories.table import JointColumns, MotionTable, joint_columns, read_motion_table
from ctc.trajectories.timing import Timing
from ctc.trajectories.topp import GeometricPath, time_optimal_motion

if TYPE_CHECKING:
    from ctc.robot import Robot

__all__ = ["DEGREE", "REST_FRACTION", "DataTrajectory", "read_trajectory", "trajectory_from_samples"]

#: The degree of the spline through positions.
DEGREE = 5
#: An end is at rest when its |q̇| and |q̈| are at most this fraction of their peaks over the samples.
REST_FRACTION = 1e-3


class _Stacked:
    """Per-joint splines as one of values (n,) (the smoothing splines have knots of their own)."""

    def __init__(self, splines: list[Any]) -> None:
        self.splines = splines

    def __call__(self, x: Any, nu: int = 0) -> np.ndarray:
        return np.stack([s(x, nu) for s in self.splines], axis=-1)

    def derivative(self, nu: int = 1) -> _Stacked:
        return _Stacked([s.derivative(nu) for s in self.splines])


def _fit(t: np.ndarray, q: np.ndarray, v: np.ndarray | None, a: np.ndarray | None, smoothing: float | None) -> Any:
    """The spline of the samples (module docstring), values of shape (n,).

    Raises:
        InvalidTrajectory: SciPy cannot make it (times too close for its equations).
    """
    try:
        return _spline_of(t, q, v, a, smoothing)
    except InvalidTrajectory:
        raise
    except (ValueError, np.linalg.LinAlgError) as err:
        raise InvalidTrajectory(f"t: no spline through these samples ({err}); spread the times apart") from None


def _spline_of(t: np.ndarray, q: np.ndarray, v: np.ndarray | None, a: np.ndarray | None, sigma: float | None) -> Any:
    from scipy import interpolate

    if v is not None and a is not None:
        return interpolate.BPoly.from_derivatives(t, np.stack([q, v, a], axis=1))
    if v is not None:
        return interpolate.CubicHermiteSpline(t, q, v)
    if sigma is not None:
        s = len(t) * sigma**2
        return _Stacked([interpolate.make_splrep(t, q[:, i], k=DEGREE, s=s) for i in range(q.shape[1])])
    return interp_spline(t, q, k=DEGREE)


@dataclass(frozen=True, eq=False, init=False)
class DataTrajectory(Trajectory):
    """A desired motion through samples (module docstring); from a table file, or from arrays.

    Args:
        t: sample times [s], strictly increasing, shape (N,); None for a file.
        q: positions [rad | m], shape (N, n) (a 1-D array: one joint); None for a file.
        v: velocities [rad/s], shape (N, n), or None.
        a: accelerations [rad/s²], shape (N, n), or None (with v only).
        smoothing: σ [rad] of a smoothing spline (positions alone); None: the interpolating spline.
        timing: a timing of the spline as a path (:mod:`ctc.trajectories.timing`), or None.
        file: the table to read (CSV, Parquet, a ctc record); its joints are matched when built for a robot.
        sha256: the hash the file's contents must have (a saved spec's), or None.
        joints: the joints' names, in messages (a table's, once built for a robot); None: their indices.
        units: the joints' velocity units, in messages ("rad/s", "m/s"); None: rad/s.

    Two data trajectories are equal when their tables (``to_dict``) are.
    """

    kind = "data"

    t: np.ndarray | None
    q: np.ndarray | None
    v: np.ndarray | None
    a: np.ndarray | None
    smoothing: float | None
    timing: Timing | None
    file: str | None
    sha256: str | None
    table: MotionTable | None = field(repr=False)
    joints: tuple[str, ...] | None = field(repr=False)
    units: tuple[str, ...] | None = field(repr=False)
    fitted: Any = field(repr=False)
    motion: Any = field(repr=False)
    _warned: list[bool] = field(repr=False)

    def __init__(
        self,
        t: ArrayLike | None = None,
        q: ArrayLike | None = None,
        v: ArrayLike | None = None,
        a: ArrayLike | None = None,
        *,
        smoothing: float | None = None,
        timing: Timing | None = None,
        file: str | None = None,
        sha256: str | None = None,
        joints: tuple[str, ...] | None = None,
        units: tuple[str, ...] | None = None,
    ) -> None:
        if smoothing is not None:
            smoothing = finite_scalar("smoothing", smoothing)
            if smoothing <= 0:
                raise InvalidTrajectory(f"smoothing: expected a positive tolerance [rad], got {smoothing!r}")
            if v is not None:
                raise InvalidTrajectory("smoothing: applies to positions alone, not with velocities")
        values: dict[str, Any] = {"smoothing": smoothing, "timing": timing, "joints": joints, "units": units}
        values["motion"] = None
        values.update(_warned=[False], t=None, q=None, v=None, a=None, fitted=None, table=None)
        if q is None:
            if file is None or t is not None or v is not None or a is not None:
                raise InvalidConfig("trajectory.file", "a data trajectory needs a table file, or the samples t and q")
            table = read_motion_table(file, sha256)
            values.update(file=table.path, sha256=table.sha256, table=table)
        elif t is None:
            raise InvalidConfig("trajectory.t", "missing: the sample times of the positions q")
        else:
            values.update(file=file, sha256=sha256)
        for name, value in values.items():
            object.__setattr__(self, name, value)
        if q is not None:
            assert t is not None
            self._set_samples(t, q, v, a)

    def _set_samples(self, t: ArrayLike, q: ArrayLike, v: ArrayLike | None, a: ArrayLike | None) -> None:
        ts = float_array("t", t)
        if ts.ndim != 1:
            raise InvalidTrajectory(f"t: expected a 1-D array of times [s], got shape {ts.shape}")
        steps = np.diff(ts)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0))
            raise InvalidTrajectory(f"t: times must increase strictly, but t[{k + 1}] = {ts[k + 1]:.9g} s follows "
                                    f"t[{k}] = {ts[k]:.9g} s")  # fmt: skip
        arrays: dict[str, np.ndarray | None] = {}
        for name, value in (("q", q), ("v", v), ("a", a)):
            if value is None:
                arrays[name] = None
                continue
            arr = float_array(name, value)
            arr = arr[:, None] if arr.ndim == 1 else arr
            if arr.ndim != 2 or arr.shape[0] != ts.shape[0] or arr.shape[1] == 0:
                raise InvalidTrajectory(
                    f"{name}: expected shape ({ts.shape[0]}, n) (one row per time), got {arr.shape}"
                )
            arrays[name] = read_only(arr)
        qa, va, aa = arrays["q"], arrays["v"], arrays["a"]
        assert qa is not None
        for name, other in (("v", va), ("a", aa)):
            if other is not None and other.shape != qa.shape:
                raise InvalidTrajectory(f"{name}: expected shape {qa.shape} (as q), got {other.shape}")
        if aa is not None and va is None:
            raise InvalidTrajectory("a: accelerations need the velocities v too (or give positions alone)")
        least = 2 if va is not None else DEGREE + 1
        if ts.shape[0] < least:
            spline = "Hermite" if va is not None else "degree-5"
            raise InvalidTrajectory(f"t: expected at least {least} samples for the {spline} spline, got {ts.shape[0]}")
        for name, value in (("t", read_only(ts)), ("q", qa), ("v", va), ("a", aa)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "fitted", _fit(ts, qa, va, aa, self.smoothing))

    # ------------------------------------------------------------------ for a robot

    def for_robot(self, robot: Robot) -> DataTrajectory:
        """The motion for ``robot``: a table's columns matched to its joints, then timed if a timing is given.

        Raises:
            InvalidData: a column that names no joint, a missing joint, bad units or values (file and column named).
            InvalidTrajectory: limits the path cannot keep (TOPP-RA's failure).
        """
        built = self
        if self.q is None:
            assert self.table is not None
            cols: JointColumns = joint_columns(self.table, robot)
            built = DataTrajectory(cols.t, cols.q, cols.v, cols.a, smoothing=self.smoothing, timing=self.timing,
                                   file=self.file, sha256=self.sha256, joints=tuple(robot.dof_names),
                                   units=tuple(robot.dof_units("velocity")))  # fmt: skip
        if built.timing is None or built.motion is not None:
            return built
        if built.timing.kind != "time_optimal":
            raise InvalidConfig("trajectory.timing", f"timing {built.timing.kind!r} is for waypoints (Ruckig plans "
                                "between rest points); a data path takes 'time_optimal'")  # fmt: skip
        assert built.t is not None
        path = GeometricPath(built.fitted, (float(built.t[0]), float(built.t[-1])))
        motion = time_optimal_motion(path, robot, built.timing.limits(robot, built.n), built.where)
        timed = copy.copy(built)
        object.__setattr__(timed, "motion", motion)
        return timed

    @property
    def where(self) -> str:
        """What the samples are, in messages: the file, or "trajectory_from_samples"."""
        return self.file or "trajectory_from_samples"

    def _samples(self) -> tuple[np.ndarray, np.ndarray]:
        if self.t is None or self.q is None:
            raise InvalidTrajectory(f"{self.where}: the table's columns are matched to a robot's joints: use "
                                    "trajectory.for_robot(robot) (ctc.run, ctc simulate and sweeps do)")  # fmt: skip
        return self.t, self.q

    def _timed(self) -> Any:
        if self.motion is None:
            raise InvalidTrajectory(f"{self.where}: timing 'time_optimal' is for a robot: use "
                                    "trajectory.for_robot(robot) (ctc.run, ctc simulate and sweeps do)")  # fmt: skip
        return self.motion

    # ------------------------------------------------------------------ the trajectory

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._samples()[1].shape[1]

    @property
    def t_start(self) -> float:
        """The first sample's time [s] (0 for a timed motion)."""
        return 0.0 if self.timing is not None else float(self._samples()[0][0])

    @property
    def t_end(self) -> float:
        """The last sample's time [s] (a timed motion: its duration)."""
        return float(self._timed().duration) if self.timing is not None else float(self._samples()[0][-1])

    @property
    def duration(self) -> float:
        """The samples' span [s]."""
        return self.t_end - self.t_start

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Desired q [rad], v [rad/s], a [rad/s²] at the times t [s]; shapes (N, n) (module docstring outside).

        Raises:
            InvalidTrajectory: times beyond an end at which the samples still move (a table shorter than the run).
        """
        if self.timing is not None:
            timed: TrajectorySample = self._timed().sample(t)
            return timed
        ts = as_times(t)
        times, _ = self._samples()
        before, after = ts < times[0], ts > times[-1]
        if before.any() or after.any():
            self._check_hold(ts, before, after)
        inside = np.clip(ts, times[0], times[-1])
        q, v, a = (np.asarray(self.fitted(inside, nu), dtype=float).reshape(len(ts), -1) for nu in range(3))
        held = before | after
        v[held], a[held] = 0.0, 0.0
        return TrajectorySample(t=ts, q=q, v=v, a=a)

    def _check_hold(self, ts: np.ndarray, before: np.ndarray, after: np.ndarray) -> None:
        """Refuse holding an end that moves; say once that the motion holds its ends."""
        times, _ = self._samples()
        for mask, end, word in ((before, times[0], "starts"), (after, times[-1], "ends")):
            if not mask.any():
                continue
            moving = self._moving_at(end)
            if moving is not None:
                joint, state = moving
                asked = ts[mask].min() if word == "starts" else ts[mask].max()
                raise InvalidTrajectory(
                    f"{self.where}: a table shorter than the run: it {word} at t = {end:.6g} s while joint {joint} "
                    f"still moves ({state}), and the motion is asked for at t = {asked:.6g} s; run within "
                    f"[{times[0]:.6g}, {times[-1]:.6g}] s (--duration), or give samples at rest there"
                )
        if not self._warned[0]:
            self._warned[0] = True
            warnings.warn(
                f"{self.where}: the samples span [{times[0]:.6g}, {times[-1]:.6g}] s; outside them q_des holds the "
                "first or last position at rest (v = a = 0)",
                UserWarning,
                stacklevel=4,
            )

    def _moving_at(self, end: float) -> tuple[str, str] | None:
        """(joint, "|v| = ... rad/s" or "|a| = ... rad/s^2") of the first joint not at rest at ``end``, or None."""
        times, _ = self._samples()
        for nu, name in ((1, "v"), (2, "a")):
            peak = np.max(np.abs(self.fitted(times, nu)), axis=0)
            value = np.abs(np.asarray(self.fitted(end, nu), dtype=float)).ravel()
            over = np.flatnonzero(value > REST_FRACTION * peak + 1e-9)
            if over.size:
                i = int(over[0])
                joint = repr(self.joints[i]) if self.joints is not None else str(i)
                unit = self.units[i] if self.units is not None else "rad/s"
                unit += "^2" if nu == 2 else ""
                return joint, f"|{name}| = {value[i]:.3g} {unit}"
        return None

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "data", "file", "sha256"}`` for a table file, else the samples ``t``, ``q`` (``v``, ``a``).

        With ``smoothing`` and the timing's keys when given.
        """
        out: dict[str, Any] = {"kind": self.kind}
        if self.file is not None:
            out.update(file=self.file, sha256=self.sha256)
        else:
            assert self.t is not None and self.q is not None
            out.update(t=self.t.tolist(), q=self.q.tolist())
            out.update({k: getattr(self, k).tolist() for k in ("v", "a") if getattr(self, k) is not None})
        if self.smoothing is not None:
            out["smoothing"] = self.smoothing
        if self.timing is not None:
            out.update(self.timing.to_dict())
        return out

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None


def trajectory_from_samples(
    t: ArrayLike,
    q: ArrayLike,
    v: ArrayLike | None = None,
    a: ArrayLike | None = None,
    *,
    smoothing: float | None = None,
    timing: Timing | None = None,
) -> DataTrajectory:
    """A desired motion through samples given as arrays (module docstring), in the robot's joint order.

    Args:
        t: times [s], strictly increasing, shape (N,).
        q: positions [rad | m], shape (N, nv) (continuous joints: their angles, unwrapped).
        v: velocities [rad/s], shape (N, nv), or None.
        a: accelerations [rad/s²], shape (N, nv), or None (with v only).
        smoothing: σ [rad] of a smoothing spline (positions alone), or None.
        timing: a timing for a robot's limits (then ``trajectory.for_robot(robot)``), or None.

    Raises:
        InvalidTrajectory: times not strictly increasing or not finite, shapes that do not match, too few samples.
    """
    return DataTrajectory(t, q, v, a, smoothing=smoothing, timing=timing)


def read_trajectory(
    path: str, robot: Robot, *, sha256: str | None = None, smoothing: float | None = None, timing: Timing | None = None
) -> DataTrajectory:
    """The desired motion of a table file (:mod:`ctc.trajectories.table`) for ``robot``.

    Raises:
        InvalidData: the file cannot be read or its columns do not fit the robot (file, column or row named).
    """
    return DataTrajectory(file=path, sha256=sha256, smoothing=smoothing, timing=timing).for_robot(robot)
