r"""The error loop of sampled computed torque, exactly: a linear discrete-time system per joint, or coupled.

With computed torque on the exact model, every joint is a double integrator driven by the commanded
acceleration (eqs. 2-3); the simulator (:mod:`ctc.engines.python_loop`) samples it every control period
T, holds the command (zero-order hold), delays it d periods and passes it through the actuator's
first-order lag T_a (:mod:`ctc.plant.plant`). Linearised at a configuration q* at rest, with
x = q − q* = −e (regulation), the command of instant p is τ_p = M(q_p) y_p + G(q_p) + O(e²) at the
measured state, so that, with K_g = M(q*)⁻¹ ∂G/∂q(q*) [1/s²] (the gravity stiffness):

.. math::

    \ddot x = a - K_g\, x(t), \qquad \dot a = (w - a) / T_a \quad (a = w \text{ without a lag}),
    \qquad w(t) = c_{p-d} \text{ on } [pT, (p+1)T)

    c_p = M^{-1}(\tau_p - G(q^*)) = -(K_p\, x_p + K_d\, \hat v_p) + K_g\, x_p

(G(q_p) is cancelled where it was measured, d periods before it acts; without sampling and delay
the K_g terms cancel and ë + K_d ė + K_p e = 0, eq. 5). The velocity the controller measures
(:mod:`ctc.plant.sensor`) is :math:`\hat v_p = \dot x(pT)` ("exact"), or the backward difference
low-passed at f_c ("difference"), :math:`\hat v_p = (1-\alpha)\,\hat v_{p-1} + \alpha\,(x_p - x_{p-1})/T`,
α = 1 − exp(−2π f_c T). Between instants the plant is integrated exactly (the matrix exponential of the
held input: ZOH), so with the state

.. math::

    \xi_p = (x_p,\ \dot x_p,\ [a_p],\ [x_{p-1},\ \hat v_{p-1}],\ [c_{p-1}, \dots, c_{p-d}])

(the lag's a_p with T_a > 0, the estimator's two with "difference", the delay line's d; each a vector
of the n joints) the loop is ξ_{p+1} = A_cl ξ_p exactly. The simulator's start is
:func:`initial_state`: the estimator on the true velocity, the delay line full of the first command,
the actuator settled on it.

:class:`JointLoop` is one joint (K_g a number κ: its diagonal entry, exact when K_g is diagonal or
the gains are the same on every joint, then per eigenvalue of K_g); :class:`CoupledLoop` is all
joints with the whole K_g. Left out (:mod:`ctc.analysis.report` says it per run): terms of second
order in e (Coriolis, M(q_p) against M(q(t))), friction the controller does not cancel, disturbances,
saturation, sensor noise and quantisation, model error (M̂ ≠ M), and a desired motion far from q*.
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from ctc.exceptions import InvalidConfig, InvalidGain
from ctc.names import VELOCITY_ESTIMATES, VelocityEstimate

if TYPE_CHECKING:
    import pinocchio as pin

    from ctc.plant.sensor import Sensor

__all__ = ["MAX_STATES", "STABILITY_TOL", "CoupledLoop", "JointLoop", "Sampling", "gravity_stiffness", "loop_warnings"]

FloatArray = NDArray[np.float64]

#: A loop is stable when its spectral radius is below 1 − this (a pole on the unit circle is not).
STABILITY_TOL = 1e-12
#: The most states a closed loop may have (its eigenvalues take O(N³)): n (m + 2 + d) ≤ MAX_STATES.
MAX_STATES = 4000


class _LoopFacts:
    """What a sampling and a joint's loop both say of their lag and velocity estimate (their fields give them)."""

    actuator_time_constant: float
    velocity: VelocityEstimate

    @property
    def lagged(self) -> bool:
        """True with an actuator lag (T_a > 0)."""
        return self.actuator_time_constant > 0

    @property
    def estimated(self) -> bool:
        """True when the velocity is the low-passed difference."""
        return self.velocity == "difference"

    @property
    def plant_states(self) -> int:
        """m, the plant's states per joint: 2, or 3 with the lag."""
        return 3 if self.lagged else 2


@dataclass(frozen=True)
class Sampling(_LoopFacts):
    """What every joint's loop shares: the period, the delay, the actuator lag and the velocity estimate.

    Attributes:
        period: the control period T [s] > 0.
        delay_periods: d, whole periods ≥ 0 between a command's instant and its application.
        actuator_time_constant: T_a [s] ≥ 0 (0: no lag).
        velocity: "exact" or "difference" (the sensor's velocity estimate).
        filter_gain: α of the estimate's low-pass, 0 < α ≤ 1 (1: no filter; used with "difference").

    Raises:
        InvalidConfig: a value out of range (the key of the run spec named).
    """

    period: float
    delay_periods: int = 0
    actuator_time_constant: float = 0.0
    velocity: VelocityEstimate = "exact"
    filter_gain: float = 1.0

    def __post_init__(self) -> None:
        """Check every field once."""
        t = self.period
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t <= 0:
            raise InvalidConfig("simulation.control_period", f"expected a period > 0 [s], got {t!r}")
        d = self.delay_periods
        if isinstance(d, bool) or not isinstance(d, int | np.integer) or d < 0:
            raise InvalidConfig("controller.delay_periods", f"expected a whole number >= 0, got {d!r}")
        tau = self.actuator_time_constant
        if isinstance(tau, bool) or not isinstance(tau, int | float) or not math.isfinite(tau) or tau < 0:
            raise InvalidConfig("plant.actuator_time_constant", f"expected a time >= 0 [s], got {tau!r}")
        if self.velocity not in VELOCITY_ESTIMATES:
            raise InvalidConfig("sensor.velocity", f"unknown velocity estimate {self.velocity!r}", VELOCITY_ESTIMATES)
        a = self.filter_gain
        if isinstance(a, bool) or not isinstance(a, int | float) or not 0 < a <= 1:
            raise InvalidConfig("sensor.velocity_filter_hz", f"expected a filter gain 0 < alpha <= 1, got {a!r}")
        object.__setattr__(self, "period", float(t))
        object.__setattr__(self, "delay_periods", int(d))
        object.__setattr__(self, "actuator_time_constant", float(tau))
        object.__setattr__(self, "filter_gain", float(a))

    @classmethod
    def of(
        cls, period: float, delay_periods: int = 0, actuator_time_constant: float = 0.0, sensor: Sensor | None = None
    ) -> Sampling:
        """The sampling of a run's settings: the sensor's velocity estimate and its α at this period (None: exact)."""
        velocity: VelocityEstimate = "exact" if sensor is None else sensor.velocity
        alpha = 1.0 if sensor is None else sensor.filter_gain(period)
        return cls(period, delay_periods, actuator_time_constant, velocity, alpha)

    def states(self, n: int) -> int:
        """The closed loop's number of states for n joints: n (m + [2] + d)."""
        return n * (self.plant_states + (2 if self.estimated else 0) + self.delay_periods)


def _check_gain(name: str, value: object, positive: bool) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise InvalidGain(name, value, "expected a finite number")
    if value < 0 or (positive and value == 0):
        raise InvalidGain(name, value, f"expected a number {'> 0' if positive else '>= 0'}")
    return float(value)


# ---------------------------------------------------------------------------------------------------------------
# The matrices, for n joints


def continuous_plant(s: Sampling, stiffness: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(A_c, B_c) of the plant of n joints from the held input w (n,): states (x, ẋ[, a]), joint-major blocks.

    Shapes (n m, n m) and (n m, n); ``stiffness`` is K_g, shape (n, n).
    """
    n, m = stiffness.shape[0], s.plant_states
    a = np.zeros((n * m, n * m))
    b = np.zeros((n * m, n))
    for j in range(n):
        a[j * m, j * m + 1] = 1.0  # ẋ_j
        if s.lagged:
            a[j * m + 1, j * m + 2] = 1.0  # ẍ_j = a_j − ...
            a[j * m + 2, j * m + 2] = -1.0 / s.actuator_time_constant
            b[j * m + 2, j] = 1.0 / s.actuator_time_constant
        else:
            b[j * m + 1, j] = 1.0  # ẍ_j = w_j − ...
        for k in range(n):
            a[j * m + 1, k * m] -= stiffness[j, k]  # − K_g x
    return a, b


@functools.lru_cache(maxsize=2048)
def _held_cached(s: Sampling, stiffness: tuple[tuple[float, ...], ...], h: float) -> tuple[FloatArray, FloatArray]:
    a, b = continuous_plant(s, np.array(stiffness, dtype=float))
    size, inputs = b.shape
    aug = np.zeros((size + inputs, size + inputs))
    aug[:size, :size], aug[:size, size:] = a * h, b * h
    e = expm(aug)
    phi, gamma = e[:size, :size].copy(), e[:size, size:].copy()
    phi.setflags(write=False)
    gamma.setflags(write=False)
    return phi, gamma


def held_plant(s: Sampling, stiffness: FloatArray, h: float) -> tuple[FloatArray, FloatArray]:
    """(Φ(h), Γ(h)): s(t + h) = Φ s(t) + Γ w for inputs w held over h [s] (exact, ZOH); (n m, n m), (n m, n)."""
    with np.errstate(all="ignore"):
        return _held_cached(s, tuple(map(tuple, np.asarray(stiffness, dtype=float))), float(h))


def _rows(s: Sampling, kp: FloatArray, kd: FloatArray, stiffness: FloatArray) -> dict[str, FloatArray]:
    """Row matrices over ξ_p (each (n, N)): x_p, v̂_p, the command c_p and the applied w_p."""
    n, m, d = len(kp), s.plant_states, s.delay_periods
    size = s.states(n)
    x = np.zeros((n, size))
    vhat = np.zeros((n, size))
    est = n * m  # the estimator's block: x_{p−1} (n), v̂_{p−1} (n)
    for j in range(n):
        x[j, j * m] = 1.0
        if s.estimated:
            a, t = s.filter_gain, s.period
            vhat[j, est + n + j] = 1.0 - a
            vhat[j, j * m] += a / t
            vhat[j, est + j] -= a / t
        else:
            vhat[j, j * m + 1] = 1.0
    c = -(kp[:, None] * x + kd[:, None] * vhat) + stiffness @ x
    line = n * m + (2 * n if s.estimated else 0)  # the delay line: c_{p−1} (n), ..., c_{p−d} (n)
    w = c if d == 0 else np.eye(size)[line + (d - 1) * n : line + d * n]
    return {"x": x, "vhat": vhat, "c": c, "w": w}


def closed_loop_matrix(s: Sampling, kp: FloatArray, kd: FloatArray, stiffness: FloatArray) -> FloatArray:
    """A_cl of ξ_{p+1} = A_cl ξ_p (the module docstring), shape (N, N), N = :meth:`Sampling.states`."""
    n, m, d = len(kp), s.plant_states, s.delay_periods
    size = s.states(n)
    if size > MAX_STATES:
        raise InvalidConfig(
            "controller.delay_periods",
            f"{d} periods of delay make a loop of {size} states for {n} joints; at most {MAX_STATES} are analysed",
        )
    phi, gamma = held_plant(s, stiffness, s.period)
    r = _rows(s, kp, kd, stiffness)
    a = np.zeros((size, size))
    with np.errstate(all="ignore"):
        a[: n * m, : n * m] = phi
        a[: n * m] += gamma @ r["w"]  # plant: s_{p+1} = Φ s_p + Γ w_p
        k = n * m
        if s.estimated:
            a[k : k + n] = r["x"]  # x_{(p+1)−1} = x_p
            a[k + n : k + 2 * n] = r["vhat"]  # v̂_{(p+1)−1} = v̂_p
            k += 2 * n
        if d:
            a[k : k + n] = r["c"]  # c_{(p+1)−1} = c_p
            for j in range(1, d):
                a[k + j * n : k + (j + 1) * n, k + (j - 1) * n : k + j * n] = np.eye(n)  # the line shifts
    return a


def initial_state(
    s: Sampling, kp: FloatArray, kd: FloatArray, stiffness: FloatArray, e0: FloatArray, e_dot0: FloatArray
) -> FloatArray:
    """ξ_0 as the simulator starts from errors e(0) [rad], ė(0) [rad/s] (each (n,)), shape (N,)."""
    n, m = len(kp), s.plant_states
    x0, v0 = -np.asarray(e0, float), -np.asarray(e_dot0, float)
    c0 = -(kp * x0 + kd * v0) + stiffness @ x0  # v̂_0 = the true velocity
    out = np.zeros(s.states(n))
    for j in range(n):
        out[j * m : j * m + 2] = x0[j], v0[j]
        if s.lagged:
            out[j * m + 2] = c0[j]  # the actuator settled on the first command
    k = n * m
    if s.estimated:
        out[k : k + n] = x0 - s.period * v0  # so that the first update gives v̂_0 = v_0
        out[k + n : k + 2 * n] = v0
        k += 2 * n
    for _ in range(s.delay_periods):
        out[k : k + n] = c0  # the delay line full of the first command
        k += n
    return out


def error_response(
    s: Sampling,
    kp: FloatArray,
    kd: FloatArray,
    stiffness: FloatArray,
    e0: FloatArray,
    e_dot0: FloatArray,
    periods: int,
    substeps: int = 1,
) -> tuple[FloatArray, FloatArray]:
    """The errors e(t) of n joints from (e(0), ė(0)) (each (n,)), ``substeps`` samples per period, exact.

    Returns:
        (t [s], e [rad]), shapes (periods·substeps + 1,) and (periods·substeps + 1, n).
    """
    n, m = len(kp), s.plant_states
    a = closed_loop_matrix(s, kp, kd, stiffness)
    w_rows = _rows(s, kp, kd, stiffness)["w"]  # (n, N)
    xi = np.empty((periods + 1, s.states(n)))
    xi[0] = initial_state(s, kp, kd, stiffness, e0, e_dot0)
    with np.errstate(all="ignore"):
        for p in range(periods):
            xi[p + 1] = a @ xi[p]
        plant = xi[:, : n * m]
        if substeps == 1:
            return np.arange(periods + 1, dtype=float) * s.period, np.asarray(-plant[:, ::m], dtype=float)
        w = xi[:-1] @ w_rows.T  # (periods, n)
        out = np.empty((periods, substeps, n))
        for j in range(substeps):
            phi, gamma = held_plant(s, stiffness, s.period * j / substeps)
            out[:, j] = (plant[:-1] @ phi.T + w @ gamma.T)[:, ::m]
    t = s.period * np.arange(periods * substeps + 1) / substeps
    return t, -np.concatenate([out.reshape(periods * substeps, n), plant[-1:, ::m]])


def _radius(a: FloatArray) -> float:
    with np.errstate(all="ignore"):
        if not np.all(np.isfinite(a)):
            return math.inf
        return float(np.max(np.abs(np.linalg.eigvals(a))))


# ---------------------------------------------------------------------------------------------------------------
# One joint


@dataclass(frozen=True)
class JointLoop(_LoopFacts):
    """One joint's sampled, delayed, lagged, estimated error loop (see the module docstring).

    Attributes:
        kp: K_p [1/s²] > 0.
        kd: K_d [1/s] ≥ 0.
        period: the control period T [s] > 0.
        delay_periods: d ≥ 0.
        actuator_time_constant: T_a [s] ≥ 0 (0: no lag).
        velocity: "exact" or "difference".
        filter_gain: α of the estimate's low-pass, 0 < α ≤ 1.
        stiffness: κ [1/s²], the joint's gravity stiffness (M⁻¹ ∂G/∂q at q*; 0: none).

    Raises:
        InvalidGain: a gain that is not a finite number of the right sign.
        InvalidConfig: a period, delay, time constant or filter gain out of range (the key named).
    """

    kp: float
    kd: float
    period: float
    delay_periods: int = 0
    actuator_time_constant: float = 0.0
    velocity: VelocityEstimate = "exact"
    filter_gain: float = 1.0
    stiffness: float = 0.0

    def __post_init__(self) -> None:
        """Check every field once (the sampling's by :class:`Sampling`)."""
        object.__setattr__(self, "kp", _check_gain("kp", self.kp, True))
        object.__setattr__(self, "kd", _check_gain("kd", self.kd, False))
        k = self.stiffness
        if isinstance(k, bool | np.bool_) or not isinstance(k, numbers.Real) or not math.isfinite(k):
            raise InvalidGain("stiffness", k, "expected a finite number [1/s²]")
        object.__setattr__(self, "stiffness", float(k))
        s = self.sampling
        for name in ("period", "delay_periods", "actuator_time_constant", "filter_gain"):
            object.__setattr__(self, name, getattr(s, name))

    @classmethod
    def of(
        cls,
        kp: float,
        kd: float,
        period: float,
        delay_periods: int = 0,
        actuator_time_constant: float = 0.0,
        sensor: Sensor | None = None,
        stiffness: float = 0.0,
    ) -> JointLoop:
        """The loop of a run's settings: the sensor's velocity estimate and its α at this period (None: exact)."""
        s = Sampling.of(period, delay_periods, actuator_time_constant, sensor)
        return cls(kp, kd, s.period, s.delay_periods, s.actuator_time_constant, s.velocity, s.filter_gain, stiffness)

    @property
    def sampling(self) -> Sampling:
        """The period, delay, lag and estimate."""
        return Sampling(self.period, self.delay_periods, self.actuator_time_constant, self.velocity, self.filter_gain)

    def with_gains(self, kp: float, kd: float) -> JointLoop:
        """The same loop with other gains."""
        s = self.sampling
        return JointLoop(
            kp, kd, s.period, s.delay_periods, s.actuator_time_constant, s.velocity, s.filter_gain, self.stiffness
        )

    @property
    def size(self) -> int:
        """The closed loop's number of states: m, + 2 with the estimator, + d."""
        return self.sampling.states(1)

    def _k(self) -> FloatArray:
        return np.array([[self.stiffness]])

    def continuous_plant(self) -> tuple[FloatArray, FloatArray]:
        """(A_c, B_c) of the plant from the held input w: states (x, ẋ) or (x, ẋ, a); shapes (m, m), (m,)."""
        a, b = continuous_plant(self.sampling, self._k())
        return a, b[:, 0]

    def held_plant(self, h: float) -> tuple[FloatArray, FloatArray]:
        """(Φ(h), Γ(h)): s(t + h) = Φ s(t) + Γ w for an input w held over h [s] (exact, ZOH); (m, m), (m,)."""
        phi, gamma = held_plant(self.sampling, self._k(), h)
        return phi, gamma[:, 0]

    def closed_loop(self) -> FloatArray:
        """A_cl of ξ_{p+1} = A_cl ξ_p, shape (n, n) (the state of the module docstring)."""
        return closed_loop_matrix(self.sampling, np.array([self.kp]), np.array([self.kd]), self._k())

    def poles(self) -> NDArray[np.complex128]:
        """The closed-loop poles (eigenvalues of A_cl), shape (n,), by decreasing modulus (inf on overflow)."""
        a = self.closed_loop()
        if not np.all(np.isfinite(a)):
            return np.full(self.size, np.inf + 0j)
        lam = np.asarray(np.linalg.eigvals(a), dtype=complex)
        return lam[np.argsort(-np.abs(lam), kind="stable")]

    def spectral_radius(self) -> float:
        """ρ = max |pole|: the error shrinks (ρ < 1) or grows (ρ > 1) by about ρ per period (inf: overflow)."""
        return _radius(self.closed_loop())

    @property
    def stable(self) -> bool:
        """True when ρ < 1 − :data:`STABILITY_TOL`."""
        return self.spectral_radius() < 1.0 - STABILITY_TOL

    def initial_state(self, e0: float = 1.0, e_dot0: float = 0.0) -> FloatArray:
        """ξ_0 as the simulator starts from an error e(0) [rad], ė(0) [rad/s] (the module docstring), (n,)."""
        kp, kd = np.array([self.kp]), np.array([self.kd])
        return initial_state(self.sampling, kp, kd, self._k(), np.array([e0]), np.array([e_dot0]))

    def error_response(
        self, periods: int, substeps: int = 1, e0: float = 1.0, e_dot0: float = 0.0
    ) -> tuple[FloatArray, FloatArray]:
        """The error e(t) from (e(0), ė(0)) over ``periods`` periods, ``substeps`` samples per period (exact).

        Returns:
            (t [s], e [rad]), shapes (periods·substeps + 1,).
        """
        kp, kd = np.array([self.kp]), np.array([self.kd])
        t, e = error_response(self.sampling, kp, kd, self._k(), np.array([e0]), np.array([e_dot0]), periods, substeps)
        return t, e[:, 0]


# ---------------------------------------------------------------------------------------------------------------
# All joints, coupled by gravity


@dataclass(frozen=True, eq=False)
class CoupledLoop:
    """All joints' loops with the whole gravity stiffness K_g (see the module docstring).

    Attributes:
        kp: K_p per joint [1/s²], shape (n,).
        kd: K_d per joint [1/s], shape (n,).
        stiffness: K_g = M(q*)⁻¹ ∂G/∂q(q*) [1/s²], shape (n, n).
        sampling: the period, delay, lag and estimate.
    """

    kp: FloatArray
    kd: FloatArray
    stiffness: FloatArray
    sampling: Sampling

    def __post_init__(self) -> None:
        """Check the gains and the stiffness's shape."""
        kp = np.array([_check_gain("kp", x, True) for x in np.atleast_1d(self.kp)])
        kd = np.array([_check_gain("kd", x, False) for x in np.atleast_1d(self.kd)])
        k = np.asarray(self.stiffness, dtype=float)
        if kp.shape != kd.shape or k.shape != (len(kp), len(kp)) or not np.all(np.isfinite(k)):
            raise InvalidGain("stiffness", k, f"expected a finite ({len(kp)}, {len(kp)}) matrix [1/s²]")
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "kd", kd)
        object.__setattr__(self, "stiffness", k)

    def closed_loop(self) -> FloatArray:
        """A_cl of all joints, shape (N, N)."""
        return closed_loop_matrix(self.sampling, self.kp, self.kd, self.stiffness)

    def spectral_radius(self) -> float:
        """ρ of the coupled loop."""
        return _radius(self.closed_loop())

    @property
    def stable(self) -> bool:
        """True when ρ < 1 − :data:`STABILITY_TOL`."""
        return self.spectral_radius() < 1.0 - STABILITY_TOL

    def joints(self) -> list[JointLoop]:
        """Each joint's loop alone, with its diagonal entry of K_g."""
        s = self.sampling
        return [
            JointLoop(float(p), float(d), s.period, s.delay_periods, s.actuator_time_constant, s.velocity,
                      s.filter_gain, float(k))
            for p, d, k in zip(self.kp, self.kd, np.diag(self.stiffness), strict=True)
        ]  # fmt: skip

    def with_gains(self, kp: FloatArray, kd: FloatArray) -> CoupledLoop:
        """The same loops with other gains (each (n,))."""
        return CoupledLoop(np.asarray(kp, float), np.asarray(kd, float), self.stiffness, self.sampling)

    def error_response(
        self, periods: int, e0: FloatArray, e_dot0: FloatArray | None = None, substeps: int = 1
    ) -> tuple[FloatArray, FloatArray]:
        """The errors from (e(0), ė(0)) (each (n,)): (t [s], e [rad]), shapes (N,), (N, n), N = periods·substeps + 1."""
        e_dot = np.zeros(len(self.kp)) if e_dot0 is None else np.asarray(e_dot0, float)
        return error_response(
            self.sampling, self.kp, self.kd, self.stiffness, np.asarray(e0, float), e_dot, periods, substeps
        )


def gravity_stiffness(model: pin.Model, q: FloatArray) -> FloatArray:
    """K_g = M(q)⁻¹ ∂G/∂q(q) [1/s²] of a Pinocchio model at q (nq,): shape (nv, nv); 0 without gravity."""
    import pinocchio as pin

    from ctc.joints import has_mimic_joints

    data = model.createData()
    if has_mimic_joints(model):  # its derivative algorithms do not take mimic joints: central differences of RNEA
        zero, h = np.zeros(model.nv), 1e-6
        cols = []
        for i in range(model.nv):
            step = np.zeros(model.nv)
            step[i] = h
            up = pin.rnea(model, data, pin.integrate(model, q, step), zero, zero)
            down = pin.rnea(model, data, pin.integrate(model, q, -step), zero, zero)
            cols.append((up - down) / (2 * h))
        dg = np.array(cols).T  # (nv, nv)
    else:
        dg = pin.computeGeneralizedGravityDerivatives(model, data, q)  # (nv, nv)
    m = pin.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    return np.linalg.solve(m, np.asarray(dg, dtype=float))


def loop_warnings(
    loops: Sequence[JointLoop], names: Sequence[str], coupled: CoupledLoop | None = None, what: str = "joint"
) -> list[str]:
    """Why the sampled loops would be unstable, one line per unstable joint (none: every loop is stable).

    The pre-run warning of ``ctc simulate`` and sweeps: the exact model of the module docstring, with
    the delay, the actuator lag and the velocity estimate; ``coupled`` adds one line when the joints are
    stable alone but not coupled by gravity. ``what`` names a loop in the lines ("task axis" for a task-space law).
    """
    out = []
    for name, loop in zip(names, loops, strict=True):
        rho = loop.spectral_radius()
        if rho < 1.0 - STABILITY_TOL:
            continue
        out.append(
            f"{what} {name!r}: K_p = {loop.kp:.4g}, K_d = {loop.kd:.4g} with a control period of {loop.period:g} s"
            f"{_extras(loop)} make the sampled loop unstable (spectral radius {rho:.4g} > 1); lower the gains or "
            "the period, or see `ctc analyze` for the stability region"
        )
    if not out and coupled is not None and not coupled.stable:
        out.append(
            f"the joints' sampled loops, coupled by gravity at the start, are unstable (spectral radius "
            f"{coupled.spectral_radius():.4g} > 1) with a control period of {coupled.sampling.period:g} s; see "
            "`ctc analyze`"
        )
    return out


def _extras(loop: JointLoop) -> str:
    extras = [f"a delay of {loop.delay_periods} periods"] if loop.delay_periods else []
    if loop.lagged:
        extras.append(f"an actuator lag of {loop.actuator_time_constant:g} s")
    if loop.estimated:
        extras.append(f"the differenced velocity (filter gain {loop.filter_gain:.4g})")
    return "".join(f", {x}" for x in extras)
