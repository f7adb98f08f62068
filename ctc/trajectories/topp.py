r"""Time-optimal timing with TOPP-RA (Pham & Pham 2018, the ``toppra`` package): q(s) retimed s(t) for a robot.

``timing = "time_optimal"`` finds the fastest s(t) from rest to rest along the path such that at every instant

.. math::
    |q'(s)\,\dot s| \le \dot q_{max}, \qquad
    |q''(s)\,\dot s^2 + q'(s)\,\ddot s| \le \ddot q_{max}, \qquad
    |M(q)\,(q'' \dot s^2 + q' \ddot s) + C(q, q'\dot s)\,q'\dot s + g(q)| \le \tau_{max}

(the torque through the robot's rigid-body dynamics, RNEA on the loaded model; joint friction is not
counted). The path is cut into :data:`GRID_INTERVALS` equal pieces with TOPP-RA's "interpolation"
discretisation; on each piece s̈ is constant (toppra's ``ParametrizeConstAccel``), so q̈_des steps between
pieces (and, bang-bang, by up to twice a limit where the motion switches from speeding up to braking).
TOPP-RA checks the limits at its grid points only: the motion is solved again under limits shrunk by a margin
until a check at :data:`CHECK_POINTS` points inside every piece finds no limit exceeded, so the limits hold
between the grid points too, and at every instant one of them is active to within ~0.5 %.

A run's RK4 step that holds a step of q̈_des integrates it to first order: computed torque on the exact plant
tracks a time-optimal motion to ~1e-3 rad (not to round-off), and the applied torque is the planned one plus
M (K_p e + K_d ė).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import TrajectorySample, as_times
from ctc.trajectories.timing import JointLimits, optional_module

if TYPE_CHECKING:
    from scipy.interpolate import BSpline

    from ctc.robot import Robot

__all__ = ["CHECK_POINTS", "GRID_INTERVALS", "GeometricPath", "RetimedMotion", "check_times", "time_optimal_motion"]

#: Equal pieces of the path TOPP-RA solves on (the run's steps need not fall on them).
GRID_INTERVALS = 1000
#: Points checked inside every piece of the path (besides its ends) against the limits.
CHECK_POINTS = 8
#: The first margin the limits are shrunk by (relative), doubled (and more) until the check passes.
FIRST_MARGIN = 1e-5


# ---------------------------------------------------------------------- the path


class GeometricPath:
    r"""A path q(σ) and its derivatives q'(σ), q''(σ), shape (n,) per σ, from a SciPy spline (toppra's interface).

    The spline's own parameter s is scaled to σ = c (s − s_0) ∈ [0, L], L the path's length in joint space
    (:math:`\int |dq/ds|\,ds`), so that σ̇ is about the joints' speed whatever s is (TOPP-RA's solver keeps
    σ̇² below 10⁴).

    Args:
        spline: a ``scipy.interpolate.BSpline`` (or any piecewise polynomial with ``derivative``) of s, values
            of shape (n,).
        s_range: the spline's interval (s_0, s_1).

    Raises:
        InvalidTrajectory: a path that does not move.
    """

    def __init__(self, spline: BSpline, s_range: tuple[float, float]) -> None:
        self._q = (spline, spline.derivative(1), spline.derivative(2))
        s0, s1 = float(s_range[0]), float(s_range[1])
        dense = np.linspace(s0, s1, 4001)
        speed = np.linalg.norm(np.asarray(self._q[1](dense), dtype=float).reshape(len(dense), -1), axis=1)
        length = float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(dense)))
        if not length > 0:
            raise InvalidTrajectory("time-optimal timing: the path does not move (all its positions are equal)")
        self.s0, self.scale = s0, length / (s1 - s0)  # sigma = scale (s - s0)
        self.s_range = (0.0, length)
        self.n = int(np.asarray(spline(s0)).size)

    def __call__(self, sigma: Any, order: int = 0) -> np.ndarray:
        """The path q (order 0), q' (1) or q'' (2) at σ (a scalar gives shape (n,), an array (N, n))."""
        s = self.s0 + np.asarray(sigma, dtype=float) / self.scale
        value = np.asarray(self._q[order](s), dtype=float) / self.scale**order
        return value.reshape((*np.shape(sigma), self.n))

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return self.n

    @property
    def path_interval(self) -> np.ndarray:
        """(s_0, s_1)."""
        return np.array(self.s_range)

    @property
    def waypoints(self) -> None:
        """None (toppra's interface)."""
        return None

    def eval(self, s: Any) -> np.ndarray:
        """q(s)."""
        return self(s, 0)

    def evald(self, s: Any) -> np.ndarray:
        """q'(s)."""
        return self(s, 1)

    def evaldd(self, s: Any) -> np.ndarray:
        """q''(s)."""
        return self(s, 2)


# ---------------------------------------------------------------------- the retimed motion


@dataclass(frozen=True, eq=False)
class RetimedMotion:
    r"""q_des(t) = q(s(t)) with s̈ constant on each piece [s_i, s_{i+1}] of the path, from rest to rest.

    .. math::
        t_{i+1} - t_i = \frac{2 (s_{i+1} - s_i)}{\dot s_i + \dot s_{i+1}}, \quad
        \ddot s = \frac{\dot s_{i+1}^2 - \dot s_i^2}{2 (s_{i+1} - s_i)}, \quad
        \dot q = q' \dot s, \quad \ddot q = q'' \dot s^2 + q' \ddot s

    Before t = 0 and after its duration it holds the path's ends (at rest).

    Attributes:
        path: the geometric path.
        s: grid points s_i, shape (M+1,).
        sd: path speeds ṡ_i at them, shape (M+1,).
        t: times t_i [s], shape (M+1,), t_0 = 0.
        u: path accelerations s̈ on each piece, shape (M,).
        margin: the relative margin the limits were shrunk by.
    """

    path: GeometricPath
    s: np.ndarray
    sd: np.ndarray
    t: np.ndarray
    u: np.ndarray
    margin: float

    @classmethod
    def of(cls, path: GeometricPath, s: np.ndarray, sd: np.ndarray, margin: float) -> RetimedMotion:
        """The motion of path speeds sd at the grid points s (toppra's ``ParametrizeConstAccel``)."""
        ds = np.diff(s)
        dt = 2 * ds / (sd[:-1] + sd[1:])
        if not np.all(np.isfinite(dt)):
            k = int(np.argmin(np.isfinite(dt)))
            raise InvalidTrajectory(f"time-optimal timing: the motion stops inside the path (at s = {s[k]:.6g})")
        t = np.concatenate([[0.0], np.cumsum(dt)])
        return cls(path, s, sd, t, (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * ds), margin)

    @property
    def duration(self) -> float:
        """How long the motion lasts [s]."""
        return float(self.t[-1])

    def path_state(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s, ṡ, s̈ at the times t [s] (held at the ends outside [0, duration]), each shape (N,)."""
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.u) - 1)
        tau = np.clip(t - self.t[i], 0.0, self.t[i + 1] - self.t[i])
        s = np.clip(self.s[i] + self.sd[i] * tau + 0.5 * self.u[i] * tau**2, self.s[0], self.s[-1])
        sd, sdd = self.sd[i] + self.u[i] * tau, self.u[i].copy()
        outside = (t < 0) | (t > self.t[-1])
        sd[outside], sdd[outside] = 0.0, 0.0
        return s, sd, sdd

    def sample(self, t: Any) -> TrajectorySample:
        """Desired q [rad], v [rad/s], a [rad/s²] at the times t [s]; shapes (N, n)."""
        ts = as_times(t)
        s, sd, sdd = self.path_state(ts)
        d1 = self.path(s, 1)
        return TrajectorySample(
            t=ts, q=self.path(s), v=d1 * sd[:, None], a=self.path(s, 2) * sd[:, None] ** 2 + d1 * sdd[:, None]
        )


# ---------------------------------------------------------------------- TOPP-RA


def _inverse_dynamics(robot: Robot) -> Any:
    """τ(x, v, a) = RNEA at the configuration of trajectory coordinates x (continuous joints: cos, sin)."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    neutral = pin.neutral(model)
    continuous = robot.has_continuous_joints

    def inv_dyn(x: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        q = pin.integrate(model, neutral, x) if continuous else x
        return np.array(pin.rnea(model, data, q, v, a), dtype=float)

    return inv_dyn


def _ratios(motion: RetimedMotion, limits: JointLimits, inv_dyn: Any, t: np.ndarray) -> np.ndarray:
    """The largest over joints of |v|/v_max, |a|/a_max, |τ|/τ_max at the times t, shape (N, 3)."""
    s = motion.sample(t)
    tau = np.array([inv_dyn(q, v, a) for q, v, a in zip(s.q, s.v, s.a, strict=True)])
    with np.errstate(divide="ignore", invalid="ignore"):
        parts = [
            np.abs(x) / lim for x, lim in ((s.v, limits.velocity), (s.a, limits.acceleration), (tau, limits.torque))
        ]
    return np.column_stack([np.nan_to_num(p, nan=0.0).max(axis=1) for p in parts])


def check_times(motion: RetimedMotion) -> np.ndarray:
    """The grid times and :data:`CHECK_POINTS` times inside every piece of the motion, shape (M·(P+1)+1,)."""
    fractions = np.arange(CHECK_POINTS + 1) / (CHECK_POINTS + 1)
    inner = motion.t[:-1, None] + np.diff(motion.t)[:, None] * fractions
    return np.concatenate([inner.ravel(), motion.t[-1:]])


def time_optimal_motion(path: GeometricPath, robot: Robot, limits: JointLimits, where: str) -> RetimedMotion:
    """The time-optimal motion along ``path`` under ``limits`` for ``robot`` (module docstring).

    Args:
        path: the geometric path, n = robot.nv joints.
        robot: whose dynamics give the torques.
        limits: the limits per joint (inf: none).
        where: what the path is, named in errors ("trajectory", the table's file).

    Raises:
        InvalidTrajectory: no limit at all, limits the path cannot keep (TOPP-RA finds it uncontrollable), or
            torque limits below what holds the arm still at the path's start or end (the joint named).
    """
    finite = [np.isfinite(x).any() for x in (limits.velocity, limits.acceleration, limits.torque)]
    if not any(finite):
        raise InvalidTrajectory(f"{where}: time-optimal timing without any finite velocity, acceleration or torque "
                                "limit would take no time: give one")  # fmt: skip
    inv_dyn = _inverse_dynamics(robot)
    _check_ends(path, limits, inv_dyn, list(robot.dof_names), where)
    margin = FIRST_MARGIN
    for _ in range(12):
        motion = _solve(path, limits, inv_dyn, margin, where)
        worst = float(_ratios(motion, limits, inv_dyn, check_times(motion)).max())
        if worst <= 1.0:
            return motion
        margin = 2 * margin + 2 * (worst - 1.0)
    raise InvalidTrajectory(f"{where}: time-optimal timing: no motion within the limits between TOPP-RA's grid "
                            f"points (worst {worst:.6g} of a limit at a margin of {margin:.3g})")  # fmt: skip


def _check_ends(path: GeometricPath, limits: JointLimits, inv_dyn: Any, names: list[str], where: str) -> None:
    """Refuse a path whose start or end (where the motion holds still) needs more torque than the limits.

    In between, TOPP-RA decides: the motion need not hold still there.
    """
    zero = np.zeros(path.n)
    for word, sigma in (("start", path.s_range[0]), ("end", path.s_range[1])):
        q = path(sigma)
        tau = inv_dyn(q, zero, zero)
        over = np.flatnonzero(np.abs(tau) > limits.torque)
        if over.size:
            i = int(over[0])
            raise InvalidTrajectory(
                f"{where}: infeasible limits: holding still at the path's {word} q = {np.round(q, 6).tolist()} takes "
                f"|τ| = {abs(tau[i]):.6g} on joint {names[i]!r}, above its torque limit {limits.torque[i]:.6g}"
            )


def _solve(path: GeometricPath, limits: JointLimits, inv_dyn: Any, margin: float, where: str) -> RetimedMotion:
    """One TOPP-RA solution under the limits shrunk by ``margin``; limits inf are left out."""
    optional_module("toppra", "timing 'time_optimal'")
    from toppra import algorithm, constraint

    shrink = 1.0 - margin
    big = 1e12  # stands for no limit on a joint whose neighbours have one
    interpolation = constraint.DiscretizationType.Interpolation
    constraints: list[Any] = []
    if np.isfinite(limits.velocity).any():
        constraints.append(constraint.JointVelocityConstraint(np.where(np.isfinite(limits.velocity),
                                                                       limits.velocity * shrink, big)))  # fmt: skip
    if np.isfinite(limits.acceleration).any():
        acc = np.where(np.isfinite(limits.acceleration), limits.acceleration * shrink, big)
        constraints.append(constraint.JointAccelerationConstraint(acc, discretization_scheme=interpolation))
    if np.isfinite(limits.torque).any():
        tau = np.where(np.isfinite(limits.torque), limits.torque * shrink, big)
        constraints.append(constraint.JointTorqueConstraint(inv_dyn, np.column_stack([-tau, tau]), np.zeros(path.n),
                                                            discretization_scheme=interpolation))  # fmt: skip
    grid = np.linspace(*path.s_range, GRID_INTERVALS + 1)
    solver = algorithm.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper="seidel",
                              parametrizer="ParametrizeConstAccel")  # fmt: skip
    solver.compute_parameterization(0.0, 0.0)
    data = solver.problem_data
    if data.return_code != algorithm.ParameterizationReturnCode.Ok or data.sd_vec is None:
        given = ", ".join(
            f"{name} [{', '.join(f'{v:g}' if np.isfinite(v) else 'none' for v in x)}]"
            for name, x in (("velocity", limits.velocity), ("acceleration", limits.acceleration),
                            ("torque", limits.torque))
            if np.isfinite(x).any()
        )  # fmt: skip
        raise InvalidTrajectory(f"{where}: infeasible limits: TOPP-RA finds no motion along the path within them "
                                f"({given}): {data.return_code.value}")  # fmt: skip
    sd = np.maximum(np.asarray(data.sd_vec, dtype=float), 0.0)
    return RetimedMotion.of(path, grid, sd, margin)
