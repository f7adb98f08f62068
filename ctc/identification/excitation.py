r"""Excitation motions: a finite Fourier series optimised for cond(W) of the base regressor.

The motion of joint i is the series of :class:`~ctc.trajectories.fourier.Fourier`,

.. math::

    q_i(t) = o_i + \sum_{l=1}^{H} \left[ A_{l,i} \sin(l \omega_f t) + B_{l,i} \cos(l \omega_f t) \right],
    \qquad \omega_f = 2\pi / T,

with A_1 = −Σ_{l≥2} l A_l and B_1 = −Σ_{l≥2} l² B_l so that it starts (and ends every period) at
rest, q̇ = q̈ = 0. So each joint has 2H − 1 free numbers, and q, q̇, q̈ on a time grid are *linear*
in them: q = G_q X, q̇ = G_v X, q̈ = G_a X.

The optimisation (``scipy.optimize.minimize``, SLSQP) minimises log cond(W_b) of the stacked base
regressor on N = 20·H samples of one period, subject to, at every sample,

- positions within the middle ``margin`` (default 90 %) of each joint's range (±π for
  unlimited joints): linear constraints;
- speeds within ``margin`` of the speed limit (2 rad/s for joints without one): linear;
- the torques the nominal model predicts (RNEA plus the URDF's friction) within ``margin`` of the
  effort limit: nonlinear, one constraint per joint (max over the samples).

It starts from the best few of ``random_trials`` random series of the same harmonics and period
(coefficients ~ N(0, 1)/l, scaled to the largest size the same limits allow); the median cond of
those random ones is the baseline the result is compared with. The optimum is checked on a 1 ms
grid, then run in closed loop with computed torque on a copy of the model
(:func:`ctc.simulation.simulate`) before it is accepted: the run's limit usage is in the summary.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidConfig
from ctc.identification.base_parameters import BaseParameters, base_parameters
from ctc.identification.data import to_configurations
from ctc.regressor import FloatArray, FrictionColumns, Regressor
from ctc.robot import Robot
from ctc.trajectories.fourier import Fourier

#: Samples per period per harmonic of the optimisation grid.
SAMPLES_PER_HARMONIC = 20
#: Speed bound [rad/s] for joints without a speed limit.
DEFAULT_SPEED_BOUND = 2.0
#: Random series that make the baseline (and the starts).
RANDOM_TRIALS = 100
#: Random series the optimiser starts from (the best ones by cond).
STARTS = 1


@dataclass(frozen=True, eq=False)
class FourierBasis:
    """The linear maps from a joint's 2H − 1 free coefficients to q, q̇, q̈ on a time grid.

    Attributes:
        period: T [s].
        harmonics: H ≥ 2.
        t: sample times [s], shape (N,).
        gq: (N, 2H − 1): q_i = gq @ X[:, i] (the last column is the offset).
        gv: (N, 2H − 1): q̇_i = gv @ X[:, i] [rad/s].
        ga: (N, 2H − 1): q̈_i = ga @ X[:, i] [rad/s²].
    """

    period: float
    harmonics: int
    t: FloatArray
    gq: FloatArray
    gv: FloatArray
    ga: FloatArray

    @classmethod
    def on_grid(cls, period: float, harmonics: int, t: FloatArray) -> FourierBasis:
        """The maps on the times t (module docstring: the rest conditions eliminate A_1 and B_1)."""
        w = 2 * math.pi / period * np.arange(1, harmonics + 1)  # (H,)
        s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))  # (N, H)
        k = np.arange(2, harmonics + 1)

        def reduce(sin_part: FloatArray, cos_part: FloatArray, offset: float) -> FloatArray:
            a = sin_part[:, 1:] - k * sin_part[:, :1]  # A_1 = −Σ l A_l
            b = cos_part[:, 1:] - k**2 * cos_part[:, :1]  # B_1 = −Σ l² B_l
            return np.column_stack([a, b, np.full(len(t), offset)])

        return cls(
            period=period,
            harmonics=harmonics,
            t=t,
            gq=reduce(s, c, 1.0),
            gv=reduce(c * w, -s * w, 0.0),
            ga=reduce(-s * w**2, -c * w**2, 0.0),
        )

    @property
    def size(self) -> int:
        """Free coefficients per joint, 2H − 1."""
        return 2 * self.harmonics - 1

    def trajectory(self, x: FloatArray) -> Fourier:
        """The Fourier trajectory of the free coefficients X (2H − 1, n)."""
        h = self.harmonics
        k = np.arange(2, h + 1)[:, None]
        a_rest, b_rest, offset = x[: h - 1], x[h - 1 : 2 * h - 2], x[-1]
        sine = np.vstack([-(k * a_rest).sum(axis=0), a_rest])
        cosine = np.vstack([-(k**2 * b_rest).sum(axis=0), b_rest])
        return Fourier(self.period, sine, cosine, offset)


@dataclass(frozen=True, eq=False)
class Limits:
    """The bounds an excitation keeps on the grid (already scaled by the margin).

    Attributes:
        lower, upper: positions [rad], shape (nv,).
        speed: |q̇| bound [rad/s], shape (nv,).
        effort: |τ| bound [N m], shape (nv,); inf where the URDF gives none.
    """

    lower: FloatArray
    upper: FloatArray
    speed: FloatArray
    effort: FloatArray

    @classmethod
    def of(cls, robot: Robot, margin: float) -> Limits:
        """The robot's limits shrunk to the middle ``margin`` of the ranges (module docstring)."""
        from ctc.trajectories import velocity_coordinate_limits

        lo, hi = velocity_coordinate_limits(robot)
        ranged = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
        lo, hi = np.where(ranged, lo, -math.pi), np.where(ranged, hi, math.pi)
        mid, half = (lo + hi) / 2, margin * (hi - lo) / 2
        speed = robot.velocity_limits()
        speed = margin * np.where(np.isfinite(speed), speed, DEFAULT_SPEED_BOUND)
        return cls(mid - half, mid + half, speed, margin * robot.effort_limits())


@dataclass(frozen=True, eq=False)
class Excitation:
    """An optimised excitation motion and what it was checked against.

    Attributes:
        robot: the robot.
        trajectory: the Fourier series (one period is ``trajectory.period``).
        base: the base parameters whose regressor it conditions.
        cond: cond(W_b) on the optimisation grid.
        random_conds: cond(W_b) of the random series of the same harmonics and period, shape (trials,).
        predicted: predicted limit usage on a 1 ms grid (fractions: 1 = at the limit).
        closed_loop: the verification run (a SimulationResult), or None if not verified.
        closed_loop_limits: its ``limit_usage`` (ctc.simulation), or {}.
        optimiser: the optimiser's message.
    """

    robot: Robot
    trajectory: Fourier
    base: BaseParameters
    cond: float
    random_conds: FloatArray
    predicted: dict[str, Any]
    closed_loop: Any = None
    closed_loop_limits: dict[str, Any] = field(default_factory=dict)
    optimiser: str = ""

    @property
    def random_median_cond(self) -> float:
        """The median cond(W_b) of the random series."""
        return float(np.median(self.random_conds))

    @property
    def improvement(self) -> float:
        """Median random cond / optimised cond (≥ 10 is the target)."""
        return self.random_median_cond / self.cond

    def to_dict(self) -> dict[str, Any]:
        """The summary of excitation.json."""
        return {
            "robot": self.robot.name,
            "harmonics": self.trajectory.harmonics,
            "period_s": self.trajectory.period,
            "bandwidth_hz": self.trajectory.bandwidth_hz,
            "base_parameters": self.base.size,
            "cond": self.cond,
            "random_median_cond": self.random_median_cond,
            "random_trials": len(self.random_conds),
            "improvement": self.improvement,
            "predicted_limits": self.predicted,
            "closed_loop_limits": self.closed_loop_limits,
            "optimiser": self.optimiser,
            "trajectory": self.trajectory.to_dict(),
        }


class _Problem:
    """Objective and constraints of the optimisation on one grid."""

    def __init__(self, robot: Robot, regressor: Regressor, base: BaseParameters, basis: FourierBasis, limits: Limits):
        self.robot, self.regressor, self.base, self.basis, self.limits = robot, regressor, base, basis, limits
        self.nv = robot.nv
        self._data = robot.model.createData()
        viscous, coulomb = np.array(robot.model.damping), np.array(robot.model.friction)
        self._friction = (viscous, coulomb)

    def states(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Q (N, nq), q̇, q̈ (N, nv) of the flat coefficients x."""
        coef = x.reshape(self.basis.size, self.nv)
        b = self.basis
        return to_configurations(self.robot, b.gq @ coef), b.gv @ coef, b.ga @ coef

    def cond(self, x: FloatArray) -> float:
        """The condition number of W_b for the series x."""
        w = self.base.reduce(self.regressor.stacked(*self.states(x)))
        eig = np.linalg.eigvalsh(w.T @ w)  # σ² of W, ascending: cheaper than an SVD of the tall W
        return float(np.sqrt(eig[-1] / eig[0])) if eig[0] > 0 else float("inf")

    def objective(self, x: FloatArray) -> float:
        """Log cond(W_b) (capped: a singular regressor is a large finite value)."""
        return float(np.log(min(self.cond(x), 1e16)))

    def torques(self, x: FloatArray) -> FloatArray:
        """Predicted torques (N, nv) [N m]: nominal RNEA plus the URDF's friction."""
        q, v, a = self.states(x)
        model, data = self.robot.model, self._data
        tau = np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(len(q))]).reshape(len(q), self.nv)
        viscous, coulomb = self._friction
        return tau + viscous * v + coulomb * np.tanh(v / 1e-3)

    def linear_constraints(self) -> tuple[FloatArray, FloatArray]:
        """(L, b) with L x ≤ b for positions and speeds on the grid."""
        eye = np.eye(self.nv)
        lq, lv = np.kron(self.basis.gq, eye), np.kron(self.basis.gv, eye)  # (N·nv, size·nv)
        n = len(self.basis.t)
        lim = self.limits
        lhs = np.vstack([lq, -lq, lv, -lv])
        rhs = np.concatenate(
            [np.tile(lim.upper, n), -np.tile(lim.lower, n), np.tile(lim.speed, n), np.tile(lim.speed, n)]
        )
        return lhs, rhs

    def effort_margin(self, x: FloatArray) -> FloatArray:
        """Bound − max |τ| per joint with an effort limit (≥ 0 when feasible)."""
        finite = np.isfinite(self.limits.effort)
        if not np.any(finite):
            return np.zeros(0)
        return self.limits.effort[finite] - np.max(np.abs(self.torques(x)), axis=0)[finite]

    def feasible(self, x: FloatArray, lhs: FloatArray, rhs: FloatArray, tol: float = 1e-9) -> bool:
        """All constraints hold at x."""
        return bool(np.all(lhs @ x <= rhs + tol) and np.all(self.effort_margin(x) >= -tol))

    def shrink_to_limits(self, x: FloatArray, lhs: FloatArray, rhs: FloatArray) -> FloatArray | None:
        """The largest s ≤ 1 with the motion's amplitudes scaled by s (offsets kept) feasible, applied; None if none."""
        offsets = np.zeros_like(x).reshape(self.basis.size, self.nv)
        offsets[-1] = x.reshape(self.basis.size, self.nv)[-1]
        base, moving = offsets.ravel(), x - offsets.ravel()
        if not self.feasible(base, lhs, rhs):
            return None
        grow = lhs @ moving
        room = rhs - lhs @ base
        with np.errstate(divide="ignore", invalid="ignore"):
            top = min(float(np.min(np.where(grow > 0, room / grow, np.inf), initial=np.inf)), 1.0)
        if self.feasible(base + top * moving, lhs, rhs):
            return base + top * moving
        lo, hi = 0.0, top  # the effort constraint is not linear: bisection on the size
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.feasible(base + mid * moving, lhs, rhs) else (lo, mid)
        return base + lo * moving if lo > 0 else None


def _random_series(problem: _Problem, rng: np.random.Generator, lhs: FloatArray, rhs: FloatArray) -> FloatArray | None:
    """A random series of the basis: coefficients ~ N(0, 1)/l, offsets near the middle, scaled to fit the limits."""
    h, nv = problem.basis.harmonics, problem.nv
    k = np.arange(2, h + 1)[:, None]
    lim = problem.limits
    mid, half = (lim.lower + lim.upper) / 2, (lim.upper - lim.lower) / 2
    coef = np.vstack(
        [
            rng.standard_normal((h - 1, nv)) / k,
            rng.standard_normal((h - 1, nv)) / k,
            mid + 0.25 * half * rng.uniform(-1, 1, nv),
        ]
    )
    big = coef.copy()
    big[:-1] *= 100.0  # too large: shrinking finds the largest feasible size
    return problem.shrink_to_limits(big.ravel(), lhs, rhs)


def excitation(
    robot: Robot,
    *,
    harmonics: int = 5,
    period: float = 10.0,
    friction: Sequence[str] = (),
    margin: float = 0.9,
    random_trials: int = RANDOM_TRIALS,
    starts: int = STARTS,
    maxiter: int = 200,
    verify: bool = True,
    kp: float = 40.0,
    kd: float = 12.6,
    dt: float = 1e-3,
    seed: int = 0,
) -> Excitation:
    """An excitation motion optimised for cond(W_b) within the robot's limits (module docstring).

    Args:
        robot: the robot (its nominal model predicts the torques).
        harmonics: H ≥ 2.
        period: T [s]; the bandwidth is H/T [Hz].
        friction: friction columns of the base regressor to condition too ("viscous", "coulomb", "offset").
        margin: the fraction of each limit the motion may use, in (0, 1].
        random_trials: random series for the baseline (and the starts).
        starts: how many of the best random series the optimiser starts from.
        maxiter: SLSQP iterations per start.
        verify: run the result in closed loop (computed torque, gains kp, kd) before returning.
        kp: K_p [1/s²] of the verification run.
        kd: K_d [1/s] of the verification run.
        dt: step of the verification run [s] (one period is simulated).
        seed: seed of the random series.

    Raises:
        InvalidConfig: harmonics < 2, a period that is not positive, a margin outside (0, 1], a grid
            and constraints beyond the memory budget (:func:`excitation_bytes`), or limits that leave no
            feasible motion.
    """
    _check(harmonics, period, margin, random_trials, starts)
    _check_memory(harmonics, robot.nv)
    regressor = Regressor(robot, FrictionColumns(tuple(friction)))
    base = base_parameters(regressor, seed=seed)
    basis = FourierBasis.on_grid(
        period, harmonics, np.arange(SAMPLES_PER_HARMONIC * harmonics) * period / (SAMPLES_PER_HARMONIC * harmonics)
    )
    problem = _Problem(robot, regressor, base, basis, Limits.of(robot, margin))
    lhs, rhs = problem.linear_constraints()
    rng = np.random.default_rng(seed)
    candidates = [x for x in (_random_series(problem, rng, lhs, rhs) for _ in range(random_trials)) if x is not None]
    if not candidates:
        raise InvalidConfig("limits", f"no random motion of robot {robot.name!r} fits its limits (margin {margin})")
    conds = np.array([problem.cond(x) for x in candidates])
    best, message = _optimise(problem, [candidates[i] for i in np.argsort(conds)[:starts]], lhs, rhs, maxiter)
    trajectory = basis.trajectory(best.reshape(basis.size, robot.nv))
    result = Excitation(
        robot=robot,
        trajectory=trajectory,
        base=base,
        cond=problem.cond(best),
        random_conds=conds,
        predicted=predicted_usage(robot, trajectory),
        optimiser=message,
    )
    return verify_closed_loop(result, kp=kp, kd=kd, dt=dt) if verify else result


def _check(harmonics: int, period: float, margin: float, trials: int, starts: int) -> None:
    if isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 2:
        raise InvalidConfig("harmonics", f"expected a whole number >= 2 (rest at t = 0 uses one), got {harmonics!r}")
    if not (isinstance(period, int | float) and math.isfinite(period) and period > 0):
        raise InvalidConfig("period", f"expected a positive number of seconds, got {period!r}")
    if not (isinstance(margin, int | float) and 0 < margin <= 1):
        raise InvalidConfig("margin", f"expected a fraction in (0, 1], got {margin!r}")
    if trials < 1 or starts < 1:
        raise InvalidConfig(
            "random_trials", f"expected at least one random trial and one start, got {trials}, {starts}"
        )


def excitation_bytes(harmonics: int, nv: int) -> float:
    """The estimated memory of the optimisation [bytes]: ~ 160 H² (11 + 32 nv²) for N = 20 H samples.

    The basis holds ~11 N H numbers while it is built (sines, cosines, their derivatives, the three maps);
    the linear constraints stack [G_q ⊗ I; −G_q ⊗ I; G_v ⊗ I; −G_v ⊗ I], (4 N nv, (2H − 1) nv), and SLSQP
    holds their Jacobian and its own copies: ~16 N (2H − 1) nv² numbers.
    """
    n = SAMPLES_PER_HARMONIC * float(harmonics)
    return 8.0 * n * (11.0 * harmonics + 16.0 * (2.0 * harmonics - 1.0) * nv * nv)


def _check_memory(harmonics: int, nv: int) -> None:
    """Refuse harmonics whose optimisation would not fit in the memory budget (before anything is built)."""
    from ctc.budget import memory_budget

    need, budget = excitation_bytes(harmonics, nv), memory_budget()
    if need <= budget:
        return
    per_h2 = excitation_bytes(2, nv) / 4  # the estimate grows as H²
    fit = max(2, int(math.sqrt(budget / per_h2)))
    while fit > 2 and excitation_bytes(fit, nv) > budget:
        fit -= 1
    raise InvalidConfig(
        "harmonics",
        f"{harmonics} harmonics for {nv} joints need about {need / 2**30:.3g} GiB for the optimisation's grid of "
        f"{SAMPLES_PER_HARMONIC * harmonics} samples and its constraints, more than the memory budget of "
        f"{budget / 2**30:.3g} GiB: take at most {fit} harmonics",
    )


def _optimise(
    problem: _Problem, starts: list[FloatArray], lhs: FloatArray, rhs: FloatArray, maxiter: int
) -> tuple[FloatArray, str]:
    """SLSQP from each start; the feasible result of lowest cond (the best start if none improves)."""
    from scipy.optimize import minimize

    constraints = [
        {"type": "ineq", "fun": lambda x: rhs - lhs @ x, "jac": lambda x: -lhs},
        {"type": "ineq", "fun": problem.effort_margin},
    ]
    best, best_value, message = starts[0], problem.objective(starts[0]), "best random start"
    for x0 in starts:
        with np.errstate(all="ignore"):
            sol = minimize(
                problem.objective,
                x0,
                method="SLSQP",
                constraints=constraints,
                options={"maxiter": maxiter, "ftol": 1e-9},
            )
        x = problem.shrink_to_limits(sol.x, lhs, rhs) if not problem.feasible(sol.x, lhs, rhs) else sol.x
        if x is not None and problem.objective(x) < best_value:
            best, best_value, message = x, problem.objective(x), f"SLSQP: {sol.message} ({sol.nit} iterations)"
    return best, message


def predicted_usage(robot: Robot, trajectory: Fourier, dt: float = 1e-3) -> dict[str, Any]:
    """Fractions of the limits a series uses on a fine grid, per joint (None where there is no limit)."""
    from ctc.trajectories import velocity_coordinate_limits

    t = np.arange(0.0, trajectory.period, dt)
    s = trajectory.sample(t)
    q = to_configurations(robot, s.q)
    data = robot.model.createData()
    tau = np.array([pin.rnea(robot.model, data, q[k], s.v[k], s.a[k]) for k in range(len(t))]).reshape(len(t), robot.nv)
    lo, hi = velocity_coordinate_limits(robot)

    def frac(x: FloatArray, lim: FloatArray) -> list[float | None]:
        return [float(a / b) if np.isfinite(b) and b > 0 else None for a, b in zip(x, lim, strict=True)]

    mid, half = (lo + hi) / 2, (hi - lo) / 2
    return {
        "position_range_fraction": frac(np.max(np.abs(s.q - np.where(np.isfinite(mid), mid, 0.0)), axis=0), half),
        "max_speed_fraction": frac(np.max(np.abs(s.v), axis=0), robot.velocity_limits()),
        "max_effort_fraction": frac(np.max(np.abs(tau), axis=0), robot.effort_limits()),
    }


def verify_closed_loop(exc: Excitation, *, kp: float = 40.0, kd: float = 12.6, dt: float = 1e-3) -> Excitation:
    """Run one period in closed loop (computed torque on a model copy) and record its limit usage.

    Raises:
        InvalidTrajectory: the motion leaves the position or speed limits (ctc.simulation's check).
        SimulationDiverged: the run diverged.
    """
    import dataclasses

    from ctc.controller import ComputedTorque
    from ctc.gains import Gains
    from ctc.simulation import limit_usage, simulate

    robot = exc.robot
    controller = ComputedTorque(robot, Gains.from_values(kp, kd, robot.nv))
    steps = max(1, round(exc.trajectory.period / dt))
    result = simulate(robot, controller, exc.trajectory, duration=steps * dt, dt=dt)
    return dataclasses.replace(exc, closed_loop=result, closed_loop_limits=limit_usage(robot, result))
