r"""The contract of the closed-loop engines: one input type, one output type, and the tables of names.

Both engines (:mod:`ctc.engines.python_loop`, :mod:`ctc.engines.kernel`) take a :class:`LoopInput`
and return a :class:`LoopOutput`: the record of rows :math:`k = 0..N` at :math:`t_k = k\,dt`,

.. math::

    q_k,\quad v_k,\quad \tau_k,\quad e_k = q_{des}(t_k) \ominus q_k,\quad \dot e_k = v_{des}(t_k) - v_k

(:math:`\tau_k` the first RK4 stage's torque, or the torque held during step :math:`k`), cut at
the first unhealthy row, which is kept apart in :class:`Divergence` with what broke where.

The enumerations it speaks of (engine names, controller kinds, statuses ...) are the package's
vocabulary, written once in :mod:`ctc.names`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidGain, InvalidSimulation
from ctc.joints import entry_names, has_mimic_joints
from ctc.names import (
    CONTROLLER_KINDS,
    ENGINES,
    FRICTION_COMPENSATIONS,
    RECORD_EXTRAS,
    ControllerKind,
    ControlMode,
    DivergenceCause,
    EngineName,
    ForwardDynamics,
    FrictionCompensation,
    FrictionStep,
    RecordExtra,
    RunStatus,
    VelocityEstimate,
)
from ctc.plant.friction import Friction

if TYPE_CHECKING:
    from ctc.engines.dynamics_writer.library import GeneratedDynamics

#: The largest nv for which the kernel takes CRBA + Cholesky over ABA (measured on chains of 2 to 30
#: revolute joints with ``ctc bench``'s "forward_dynamics" part, 2026-12-15, 2 free cores: CRBA + Cholesky
#: over ABA 0.76-0.84 for nv 2-8, 0.88 at 12, 0.94 at 15, 1.00 at 20, 1.10 at 30).
CRBA_MAX_NV = 15


def engine_name(value: object) -> EngineName:
    """The engine called ``value``, checked against :data:`~ctc.names.ENGINES`.

    Raises:
        InvalidSimulation: another value, the choices named.
    """
    for name in ENGINES:
        if name == value:
            return name
    raise InvalidSimulation(f"engine: expected one of {', '.join(ENGINES)}, got {value!r}")


#: Called as progress(k, N) now and then while a run goes on (k steps of N done).
ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True, eq=False)
class TaskGrid:
    """A frame's desired motion on the rows of a :class:`DesiredGrid` (world frame, ``LOCAL_WORLD_ALIGNED``).

    Attributes:
        p: positions p_des [m], shape (rows, 3).
        rot: orientations R_des, row-major, shape (rows, 9).
        v: velocities (ṗ_des [m/s], ω_des [rad/s]), shape (rows, 6).
        a: accelerations (p̈_des [m/s²], ω̇_des [rad/s²]), shape (rows, 6).
    """

    p: np.ndarray
    rot: np.ndarray
    v: np.ndarray
    a: np.ndarray

    def rows(self, j: slice) -> TaskGrid:
        """The rows j (views)."""
        return TaskGrid(self.p[j], self.rot[j], self.v[j], self.a[j])


@dataclass(frozen=True, eq=False)
class TaskLaw:
    """The task part of a task-space law (see :mod:`ctc.controller.task_space`): frame, axes, gains, threshold.

    Attributes:
        frame: the frame's id in the controller's model.
        rows: the task axes among (x, y, z, rx, ry, rz), increasing (m of them).
        kp: K_p of the task [1/s²], shape (m, m).
        kd: K_d of the task [1/s], shape (m, m).
        threshold: ε, the smallest singular value of J_S below which the pseudo-inverse is damped (> 0).
    """

    frame: int
    rows: tuple[int, ...]
    kp: np.ndarray
    kd: np.ndarray
    threshold: float


@dataclass(frozen=True)
class DesiredGrid:
    """The desired motion on the half-step grid t_j = j·dt/2, j = 0..2N (RK4's stage times), or on the steps.

    Sampled control reads the desired motion at the steps t_k = k·dt only: its grid may hold those
    alone (``half_steps`` False, N+1 rows), half the samples to compute and store.

    Attributes:
        t: times [s], shape (2N+1,) (or (N+1,)).
        q: desired configurations, shape (2N+1, nq) (or (N+1, nq)).
        v: desired velocities [rad/s], shape (2N+1, nv) (or (N+1, nv)).
        a: desired accelerations [rad/s²], shape (2N+1, nv) (or (N+1, nv)).
        warnings: the joint limits the motion leaves (when allowed).
        half_steps: True for the half-step grid, False for the steps alone.
        task: a task-space law's desired frame motion on the same rows (None for a joint-space law, whose
            q, v, a then are the posture it holds in the task's null space).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    warnings: tuple[str, ...] = ()
    half_steps: bool = True
    task: TaskGrid | None = None

    @property
    def per_step(self) -> int:
        """Rows per step: 2 on the half-step grid, 1 on the steps."""
        return 2 if self.half_steps else 1

    def steps(self) -> int:
        """The number of steps N the grid covers."""
        return (len(self.t) - 1) // self.per_step

    def window(self, k0: int, steps: int) -> DesiredGrid:
        """The samples of steps k0..k0+steps (on the half-step grid j = 2·k0..2·(k0+steps)); views, no copy."""
        s = self.per_step
        j = slice(s * k0, s * (k0 + steps) + 1)
        task = None if self.task is None else self.task.rows(j)
        return DesiredGrid(self.t[j], self.q[j], self.v[j], self.a[j], self.warnings, self.half_steps, task)

    def at_steps(self, every: int = 1) -> slice:
        """The rows of steps k = 0, every, 2·every, ... (a slice: indexing with it gives views)."""
        return slice(0, None, self.per_step * every)


@dataclass(frozen=True, eq=False)
class Adaptation:
    r"""The adaptation part of an adaptive law (Slotine & Li 1987): its gains and the initial estimates.

    With :math:`e = q_{des} \ominus q`, :math:`\dot e = \dot q_{des} - \dot q` (measured q, q̇):

    .. math::

        s = \dot e + \Lambda e, \qquad \dot q_r = \dot q_{des} + \Lambda e, \qquad
        \ddot q_r = \ddot q_{des} + \Lambda \dot e

        \tau = Y(q, \dot q, \dot q_r, \ddot q_r)\,\hat\Phi + \operatorname{diag}(a_m)\,\ddot q_r + K_D s
               \ (+ \hat F), \qquad
        \dot{\hat\Phi} = \Gamma\, Y(q, \dot q, \dot q_r, \ddot q_r)^\top s

    (Y the Slotine–Li regressor of the controller model's inertial parameters, :math:`a_m` its armature).
    Φ̂ is a state of the loop: both engines integrate it with (q, q̇) by RK4 under continuous control, and
    update it by forward Euler over the control period under sampled control (see
    :mod:`ctc.engines.python_loop`).

    Attributes:
        lambda_: Λ [1/s], shape (nv, nv).
        damping: K_D [N m s/rad], shape (nv, nv).
        gamma: Γ, the adaptation gain [(unit of Φ_i)(unit of Φ_j)/(N m rad)], shape (p, p).
        phi0: Φ̂(0), the initial estimates (Pinocchio's order, ten per body), shape (p,).
        project: keep Φ̂ physically consistent: at every control instant, each body's pseudo-inertia is
            projected onto the positive semi-definite matrices (negative eigenvalues set to zero).

    Raises:
        InvalidGain: a matrix of the wrong shape or not finite.
    """

    lambda_: np.ndarray
    damping: np.ndarray
    gamma: np.ndarray
    phi0: np.ndarray
    project: bool = False

    def __post_init__(self) -> None:
        """Store the arrays as float64, check their shapes against Λ's nv and Φ̂0's p."""
        phi0 = np.ascontiguousarray(self.phi0, dtype=float)
        if phi0.ndim != 1 or not np.all(np.isfinite(phi0)):
            raise InvalidGain("phi0", f"array of shape {phi0.shape}", "expected a finite vector (p,)")
        object.__setattr__(self, "phi0", phi0)
        if np.ndim(self.lambda_) != 2:
            raise InvalidGain("lambda_", f"array of shape {np.shape(self.lambda_)}", "expected a matrix (nv, nv)")
        nv = np.shape(self.lambda_)[0]
        for name, size in (("lambda_", nv), ("damping", nv), ("gamma", phi0.size)):
            object.__setattr__(self, name, _gain(getattr(self, name), size, name))
        object.__setattr__(self, "project", bool(self.project))

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.lambda_.shape[0]

    @property
    def size(self) -> int:
        """Number of estimated parameters p."""
        return self.phi0.size


@dataclass(frozen=True, eq=False)
class KernelLaw:
    r"""A built-in control law as the compiled kernel runs it (what a built-in controller hands it).

    .. math::

        \text{ctc: } \tau = \mathrm{RNEA}_c(q, v, a_{des} + K_d \dot e + K_p e) \qquad
        \text{feedforward: } \tau = \mathrm{RNEA}_c(q_{des}, v_{des}, a_{des}) + M_0 (K_p e + K_d \dot e)

        \text{pd: } \tau = M_0 (K_p e + K_d \dot e) \qquad
        \text{pd\_gravity: } \tau = M_0 (K_p e + K_d \dot e) + G_c(q)

        \text{adaptive: } \tau = Y_c(q, v, \dot q_r, \ddot q_r)\,\hat\Phi + K_D s \quad \text{(see :class:`Adaptation`)}

        \text{task\_space: } \tau = \mathrm{RNEA}_c\big(q, v, J^+(a^* - \dot J v - J\ddot q_0) + \ddot q_0\big)
        \quad \text{(see :class:`TaskLaw`, :mod:`ctc.controller.task_space`)}

    plus :math:`\hat F(v)` (compensation "model") or :math:`\hat F(v_{des})` ("desired"), the
    controller model's friction.

    Attributes:
        kind: the law, one of :data:`CONTROLLER_KINDS`.
        model: the controller's model M_c (may differ from the plant's).
        kp: proportional gain K_p [1/s²], shape (nv, nv).
        kd: derivative gain K_d [1/s], shape (nv, nv).
        m0: constant inertia M_0 [kg m²] of the PD and feed-forward laws, shape (nv, nv) (zeros for ``"ctc"``).
        compensation: one of :data:`FRICTION_COMPENSATIONS`.
        friction: the controller model's friction F̂ (used unless compensation is "none").
        adaptation: the adaptation of kind "adaptive" (None for every other kind).
        task: the task of kind "task_space" (None for every other kind); kp, kd are then the posture's.

    Raises:
        InvalidSimulation: an unknown kind, a model that is not a ``pin.Model``, gains that are not numbers,
            an adaptation missing (kind "adaptive"), given to another kind, of the wrong size for the model,
            or on a model with mimic joints (Pinocchio's regressor refuses them).
        InvalidGain: a gain or M_0 of the wrong shape or not finite.
    """

    kind: ControllerKind
    model: pin.Model
    kp: np.ndarray
    kd: np.ndarray
    m0: np.ndarray
    compensation: FrictionCompensation = "none"
    friction: Friction | None = None
    adaptation: Adaptation | None = None
    task: TaskLaw | None = None

    def __post_init__(self) -> None:
        """Check the kind, the model and the matrices; store them as float64 arrays."""
        if self.kind not in CONTROLLER_KINDS:
            raise InvalidSimulation(f"kind: expected one of {', '.join(CONTROLLER_KINDS)}, got {self.kind!r}")
        if not isinstance(self.model, pin.Model):
            raise InvalidSimulation(f"model: expected a pin.Model, got {type(self.model).__name__}")
        for name in ("kp", "kd", "m0"):
            object.__setattr__(self, name, _gain(getattr(self, name), self.model.nv, name))
        if self.compensation not in FRICTION_COMPENSATIONS:
            raise InvalidSimulation(
                f"compensation: expected one of {', '.join(FRICTION_COMPENSATIONS)}, got {self.compensation!r}"
            )
        if self.friction is None:
            object.__setattr__(self, "friction", Friction.none(self.model.nv))
        elif self.friction.nv != self.model.nv:
            raise InvalidSimulation(f"friction: expected {self.model.nv} joints, got {self.friction.nv}")
        self._check_adaptation()
        self._check_task()

    def _check_task(self) -> None:
        """A task exactly for kind "task_space": a frame of the model, axes of (x .. rz), gains (m, m), ε > 0."""
        if (self.kind == "task_space") != (self.task is not None):
            raise InvalidSimulation(
                f"task: kind {self.kind!r} {'needs a' if self.kind == 'task_space' else 'takes no'} task"
            )
        t = self.task
        if t is None:
            return
        if not 0 <= t.frame < self.model.nframes:
            raise InvalidSimulation(f"task: frame {t.frame} is not a frame of the model ({self.model.nframes})")
        rows = tuple(int(r) for r in t.rows)
        if not rows or list(rows) != sorted(set(rows)) or rows[0] < 0 or rows[-1] > 5 or len(rows) > self.model.nv:
            raise InvalidSimulation(f"task: rows must be increasing axes of 0..5, at most nv, got {t.rows}")
        if not (math.isfinite(t.threshold) and t.threshold > 0):
            raise InvalidSimulation(f"task: threshold must be > 0, got {t.threshold!r}")
        kp, kd = _gain(t.kp, len(rows), "task kp"), _gain(t.kd, len(rows), "task kd")
        object.__setattr__(self, "task", TaskLaw(int(t.frame), rows, kp, kd, float(t.threshold)))

    def _check_adaptation(self) -> None:
        """An adaptation exactly for kind "adaptive", sized for the model (nv joints, 10 parameters per body)."""
        adaptive, given = self.kind == "adaptive", self.adaptation is not None
        if adaptive != given:
            raise InvalidSimulation(
                f"adaptation: kind {self.kind!r} {'needs' if adaptive else 'takes no'} adaptation, got "
                f"{'none' if not given else 'one'}"
            )
        if self.adaptation is None:
            return
        p = 10 * (self.model.njoints - 1)
        if (self.adaptation.nv, self.adaptation.size) != (self.model.nv, p):
            raise InvalidSimulation(
                f"adaptation: expected nv = {self.model.nv} and p = {p} parameters, got nv = "
                f"{self.adaptation.nv}, p = {self.adaptation.size}"
            )
        if has_mimic_joints(self.model):
            raise InvalidSimulation("adaptation: the model has mimic joints, which Pinocchio's regressor refuses")

    @property
    def friction_model(self) -> Friction:
        """F̂, the controller model's friction (zero when none was given)."""
        assert self.friction is not None  # set in __post_init__
        return self.friction


def _gain(value: object, nv: int, name: str) -> np.ndarray:
    try:
        arr = np.ascontiguousarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidSimulation(f"{name}: expected an array of numbers, got {type(value).__name__}") from None
    got = f"array of shape {arr.shape}"
    if arr.shape != (nv, nv):
        raise InvalidGain(name, got, f"expected shape ({nv}, {nv})")
    if not np.all(np.isfinite(arr)):
        raise InvalidGain(name, got, "expected finite numbers")
    return arr


@dataclass(frozen=True, eq=False)
class PlantTerms:
    r"""What the plant has beyond the rigid body of its model: the rest of eq. (1), actuators, sub-steps.

    .. math::

        \ddot q = \mathrm{ABA}_P\big(q, \dot q,\ \tau_a - F(\dot q) - \tau_d(t)\big), \qquad
        \dot\tau_a = (\operatorname{sat}(\tau_{cmd}) - \tau_a) / T_a

    (without a lag, :math:`\tau_a = \operatorname{sat}(\tau_{cmd})`; sat clamps to ±``torque_limit``).

    Attributes:
        friction: F(q̇) of the plant.
        disturbance: τ_d at t_j = j·dt/2 [N m | N], shape (2N+1, nv), or None; linearly interpolated
            between grid points at the stages of sub-steps.
        torque_limit: the clamp of the applied torque [N m | N], shape (nv,) (inf: none), or None.
        actuator_time_constant: T_a [s] of a first-order lag (0: none); τ_a starts at the first command.
        substeps: RK4 sub-steps of every step (≥ 1): more when a stiff term needs them everywhere.
        stiff_substeps: sub-steps of a step near a velocity reversal of a joint with dry friction,
            |v_i| ≤ dt |a_i| + 4 ε (≥ substeps).
        friction_step: "substep" (F(q̇) in the RK4 derivative) or "implicit" (on a step near a velocity
            reversal, F(q̇) out of it, in an L-stable step of its own before and after the RK4 step:
            :mod:`ctc.plant.friction_step`).
    """

    friction: Friction
    disturbance: np.ndarray | None = None
    torque_limit: np.ndarray | None = None
    actuator_time_constant: float = 0.0
    substeps: int = 1
    stiff_substeps: int = 1
    friction_step: FrictionStep = "substep"

    @classmethod
    def rigid(cls, nv: int) -> PlantTerms:
        """The rigid body alone: no friction, disturbance, limit or lag."""
        return cls(Friction.none(nv))


@dataclass(frozen=True, eq=False)
class SensorTerms:
    """What the controller measures (see :mod:`ctc.plant.sensor`), precomputed for both engines.

    Attributes:
        noise: the position noise at t_j = j·dt/2 [rad | m], shape (2N+1, nv), or None.
        resolution: encoder steps per degree of freedom [rad | m], shape (nv,) (0: none), or None.
        velocity: one of :data:`VELOCITY_ESTIMATES` ("difference": sampled control only).
        filter_gain: α of the velocity estimate's low-pass (1: none).
    """

    noise: np.ndarray | None = None
    resolution: np.ndarray | None = None
    velocity: VelocityEstimate = "exact"
    filter_gain: float = 1.0

    @property
    def is_exact(self) -> bool:
        """True when the controller measures the true state."""
        return self.noise is None and self.resolution is None and self.velocity == "exact"


class LoopController(Protocol):
    """The controller the engines call: its torque (Python loop) and its compiled law, if any (kernel)."""

    def torque(
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        """Joint torques τ [N m], shape (nv,), from q (nq,), v [rad/s] (nv,), q_des (nq,), v_des, a_des (nv,)."""
        ...

    def kernel_law(self) -> KernelLaw | None:
        """The law the compiled kernel runs in place of :meth:`torque` (None: Python only)."""
        ...


@runtime_checkable
class AdaptiveLoopController(LoopController, Protocol):
    """A controller with a state Φ̂ that the engines carry (the loops call :meth:`adaptive_torque`, not ``torque``)."""

    def adaptation(self) -> Adaptation:
        """Its adaptation law: Λ, K_D, Γ, Φ̂(0) and whether Φ̂ is projected."""
        ...

    def adaptive_torque(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_des: np.ndarray,
        v_des: np.ndarray,
        a_des: np.ndarray,
        phi: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(τ [N m] (nv,), Φ̂̇ (p,)) at the measured state, the desired motion and the estimates Φ̂ (p,)."""
        ...

    def project(self, phi: np.ndarray) -> np.ndarray:
        """Φ̂ (p,) made physically consistent (see :attr:`Adaptation.project`)."""
        ...


@runtime_checkable
class TaskLoopController(LoopController, Protocol):
    """A task-space controller: the engines call :meth:`task_torque` with the frame's desired motion."""

    def task_torque(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_des: np.ndarray,
        v_des: np.ndarray,
        a_des: np.ndarray,
        x_des: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    ) -> np.ndarray:
        """τ [N m] (nv,) at the measured state, the posture (q_des, v_des, a_des) and x_des = (p, R (3, 3), ν, ν̇)."""
        ...


def adaptation_of(controller: object) -> Adaptation | None:
    """The adaptation of an adaptive controller (:class:`AdaptiveLoopController`), None for any other."""
    if not hasattr(controller, "adaptation"):  # most controllers: no structural check needed (it is slow)
        return None
    return controller.adaptation() if isinstance(controller, AdaptiveLoopController) else None


@dataclass(frozen=True, eq=False)
class LoopInput:
    """One closed-loop run: the plant under a controller along a desired grid, N steps of RK4.

    Attributes:
        plant: the simulated robot's model P (``pin.aba`` integrates it).
        controller: the controller, with its own model.
        grid: the desired motion at t_j = j·dt/2, j = 0..2N.
        q0: initial configuration, shape (nq,).
        v0: initial velocity [rad/s], shape (nv,).
        dt: integration step [s].
        n_steps: number of steps N (the run lasts N·dt).
        hold: steps per control period under sampled control (zero-order hold); 0: continuous control.
        v_bound: the run diverges when max|v| exceeds it [rad/s].
        tau_bound: the run diverges when max|τ| exceeds it [N m].
        terms: the plant beyond its rigid body (friction, disturbance, limits, lag); None: the rigid body.
        sensor: what the controller measures; None: the true state.
        delay: sampled control: the command of period p is applied from period p + delay (periods before
            the first delayed command apply the first command).
        extras: the optional record arrays to fill: "a" (the plant's acceleration), "tau_cmd" (the
            controller's newest command), "q_meas", "v_meas" (the measured state), "phi" (an adaptive
            controller's estimates).
        forward_dynamics: the kernel's algorithm for the plant's acceleration; None: CRBA + Cholesky for
            nv ≤ :data:`CRBA_MAX_NV`, else ABA.
        record_every: record the rows of steps k = 0, r, 2r, ... ≤ N only (r ≥ 1); the run's
            :class:`LoopStats` cover every step all the same.
        generated: the kernel runs the plant's forward dynamics and the controller model's RNEA as
            generated code (:mod:`ctc.engines.dynamics_writer`) in place of Pinocchio's (the Python loop ignores it).
        generated_code: with ``generated``, the libraries already loaded for these very models (the plant's, then
            the controller model's when its law calls RNEA: :func:`ctc.engines.kernel.chosen_engine`'s); empty:
            the kernel looks them up by the models' hashes.
    """

    plant: pin.Model
    controller: LoopController
    grid: DesiredGrid
    q0: np.ndarray
    v0: np.ndarray
    dt: float
    n_steps: int
    hold: int = 0
    v_bound: float = math.inf
    tau_bound: float = math.inf
    terms: PlantTerms | None = None
    sensor: SensorTerms | None = None
    delay: int = 0
    extras: tuple[RecordExtra, ...] = ()
    forward_dynamics: ForwardDynamics | None = None
    record_every: int = 1
    generated: bool = False
    generated_code: tuple[GeneratedDynamics, ...] = ()

    @property
    def control(self) -> ControlMode:
        """The control mode: "continuous" (hold 0) or "sampled"."""
        return "sampled" if self.hold else "continuous"

    @property
    def forward_algorithm(self) -> ForwardDynamics:
        """The kernel's forward-dynamics algorithm for this run (see ``forward_dynamics``; "crba" with mimic joints)."""
        if has_mimic_joints(self.plant):
            return "crba"
        if self.forward_dynamics is not None:
            return self.forward_dynamics
        return "crba" if self.plant.nv <= CRBA_MAX_NV else "aba"

    @property
    def adaptation(self) -> Adaptation | None:
        """The controller's adaptation (None unless it is an :class:`AdaptiveLoopController`)."""
        return adaptation_of(self.controller)

    @property
    def parameters(self) -> int:
        """Number of estimated parameters p the loop carries (0 for a controller without a state)."""
        adaptation = self.adaptation
        return 0 if adaptation is None else adaptation.size

    @property
    def plant_terms(self) -> PlantTerms:
        """The plant's terms (the rigid body alone when none were given)."""
        return self.terms if self.terms is not None else PlantTerms.rigid(self.plant.nv)

    @property
    def sensor_terms(self) -> SensorTerms:
        """The sensor's terms (the true state when none were given)."""
        return self.sensor if self.sensor is not None else SensorTerms()


@dataclass(frozen=True, eq=False)
class Divergence:
    """The first unhealthy row of a run, kept apart from the record, and what broke where.

    Attributes:
        step: its step k (t = k·dt; the number of healthy steps before it).
        q: configuration, shape (nq,).
        v: velocity [rad/s], shape (nv,).
        tau: torque [N m], shape (nv,).
        e: position error [rad], shape (nv,).
        e_dot: velocity error [rad/s], shape (nv,).
        cause: the first failed test ("non_finite", "tau_bound" or "v_bound").
        joint: the first joint named in ``message``.
        message: what broke, by quantity and joint, e.g. "|v| > 1000 rad/s at joint2 (1861 rad/s)".
    """

    step: int
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    cause: DivergenceCause
    joint: str | None
    message: str


@dataclass(frozen=True, eq=False)
class LoopStats:
    """Figures of a run over every healthy step k (the record may hold every r-th row only).

    Both engines accumulate them in the same order (equal to the last bit).

    Attributes:
        steps: the steps counted.
        v_max: max |q̇| per joint [rad/s], shape (nv,).
        tau_max: max |τ| applied per joint [N m], shape (nv,).
        e_max: max |e| per joint [rad], shape (nv,).
        e_ssq: Σ (e / e_max)² over the steps per joint, shape (nv,): the sum of squares scaled by the running
            max |e| (LAPACK's nrm2 update), so that errors near the float limit do not overflow.
        q_min: the smallest configuration entries, shape (nq,) (inf without steps).
        q_max: the largest configuration entries, shape (nq,) (−inf without steps).
    """

    steps: int
    v_max: np.ndarray
    tau_max: np.ndarray
    e_max: np.ndarray
    e_ssq: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray

    @classmethod
    def start(cls, nq: int, nv: int) -> LoopStats:
        """The figures of no step (to accumulate into with :meth:`add`)."""
        return cls(
            0, np.zeros(nv), np.zeros(nv), np.zeros(nv), np.zeros(nv), np.full(nq, math.inf), np.full(nq, -math.inf)
        )

    def add(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, e: np.ndarray) -> LoopStats:
        """Count one more step, in place (the arrays are the accumulators; ``steps`` is counted by the loop)."""
        np.maximum(self.v_max, np.abs(v), out=self.v_max)
        np.maximum(self.tau_max, np.abs(tau), out=self.tau_max)
        e_max, ssq = self.e_max, self.e_ssq
        for i, x in enumerate(e.tolist()):  # scalar arithmetic in the kernel's order
            a = abs(x)
            if a > e_max[i]:
                r = e_max[i] / a
                ssq[i] = ssq[i] * (r * r) + 1.0
                e_max[i] = a
            elif a > 0.0:
                r = a / e_max[i]
                ssq[i] += r * r
        np.minimum(self.q_min, q, out=self.q_min)
        np.maximum(self.q_max, q, out=self.q_max)
        return self

    def rms_error(self) -> np.ndarray:
        """Root-mean-square e per joint [rad], shape (nv,): max |e| √(Σ (e / max |e|)² / steps); NaN without steps."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.e_max * np.sqrt(self.e_ssq / self.steps)


@dataclass(frozen=True, eq=False)
class LoopOutput:
    """The record of one closed-loop run, rows k = 0..rows−1 at t_k = k·dt.

    Attributes:
        q: configurations, shape (rows, nq).
        v: velocities [rad/s], shape (rows, nv).
        tau: torques [N m], shape (rows, nv): the first RK4 stage's, or the one held during step k.
        e: position errors q_des ⊖ q [rad], shape (rows, nv).
        e_dot: velocity errors v_des − v [rad/s], shape (rows, nv).
        status: "completed" (rows = N + 1), "diverged" or "interrupted" (the rows so far).
        divergence: the unhealthy row (index ``rows``) when ``status`` is "diverged", else None.
        extras: the optional arrays asked for (:data:`RECORD_EXTRAS`), shape (rows, nv) or (rows, nq); "phi":
            the estimates Φ̂ the newest command used, shape (rows, p) (see :mod:`ctc.engines.python_loop`).
        saturated: per joint, the steps whose applied command exceeded the torque limit, shape (nv,) (zeros
            without a limit).
        stats: the run's figures over every healthy step (:class:`LoopStats`; ``stats.steps`` healthy steps).
        loop_s: the loop's own wall time [s], without the checks and conversions around it.
    """

    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    status: RunStatus
    divergence: Divergence | None = None
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    saturated: np.ndarray | None = None
    stats: LoopStats | None = None
    loop_s: float | None = None

    @property
    def rows(self) -> int:
        """Number of valid rows."""
        return self.q.shape[0]

    @classmethod
    def of_record(
        cls,
        rec: dict[str, np.ndarray],
        rows: int,
        status: RunStatus,
        failed: Divergence | None = None,
        saturated: np.ndarray | None = None,
        stats: LoopStats | None = None,
        loop_s: float | None = None,
    ) -> LoopOutput:
        """The output of the first ``rows`` rows of the record arrays ``rec`` (views), extras included."""
        q, v, tau, e, e_dot = (rec[key][:rows] for key in RECORD_FIELDS)
        extras: dict[str, np.ndarray] = {key: rec[key][:rows] for key in RECORD_EXTRAS if key in rec}
        return cls(q, v, tau, e, e_dot, status, failed, extras, saturated, stats, loop_s)


#: The arrays of a record, in the order of :class:`LoopOutput` (and of the kernel's record).
RECORD_FIELDS = ("q", "v", "tau", "e", "e_dot")


def record_rows(n_steps: int, every: int = 1) -> int:
    """Rows of a record of N steps that keeps every r-th: steps k = 0, r, 2r, ... ≤ N, and a failing step's row."""
    return n_steps // every + 2


def empty_record(
    plant: pin.Model, n_steps: int, extras: Sequence[str] = (), parameters: int = 0, every: int = 1
) -> dict[str, np.ndarray]:
    """Uninitialised record arrays of :func:`record_rows` rows: "q" (rows, nq), "v", "tau", "e", "e_dot", the extras.

    The extra "phi" has ``parameters`` columns (the p estimates of an adaptive controller).
    """
    keys = (*RECORD_FIELDS, *(x for x in RECORD_EXTRAS if x in extras))
    width = {"q": plant.nq, "q_meas": plant.nq, "phi": parameters}
    rows = record_rows(n_steps, every)
    return {key: np.empty((rows, width.get(key, plant.nv))) for key in keys}


def unhealthy(
    q: np.ndarray, v: np.ndarray, tau: np.ndarray, v_bound: float, tau_bound: float
) -> DivergenceCause | None:
    """The first failed health test of a row (None when healthy), in the kernel's order.

    The tests: every entry of q, v and τ finite ("non_finite"), then max|τ| ≤ ``tau_bound``
    ("tau_bound"), then max|v| ≤ ``v_bound`` ("v_bound"). A healthy row (every row but the last of a
    diverged run) passes a filter on Python floats first, cheap for the loop: a sum is finite when
    every entry is (one that overflows falls through to the full test).

    Args:
        q: configuration, shape (nq,).
        v: velocity [rad/s], shape (nv,).
        tau: torque [N m], shape (nv,).
        v_bound: bound on max|v| [rad/s].
        tau_bound: bound on max|τ| [N m].
    """
    vs, taus = v.tolist(), tau.tolist()
    if (
        math.isfinite(sum(q.tolist()) + sum(vs) + sum(taus))
        and max(map(abs, taus), default=0.0) <= tau_bound
        and max(map(abs, vs), default=0.0) <= v_bound
    ):
        return None
    isfinite = np.isfinite
    if not (isfinite(q).all() and isfinite(v).all() and isfinite(tau).all()):
        return "non_finite"
    if tau.size and np.abs(tau).max() > tau_bound:
        return "tau_bound"
    if v.size and np.abs(v).max() > v_bound:
        return "v_bound"
    return None


def divergence(inp: LoopInput, step: int, row: dict[str, np.ndarray], cause: DivergenceCause) -> Divergence:
    """The :class:`Divergence` of an unhealthy row (``row``: "q", "v", "tau", "e", "e_dot"), named for ``inp.plant``.

    The message lists every quantity that broke and the joints concerned, in the order of the tests
    (non-finite q, v, τ; then |τ| and |v| above their bounds); ``joint`` is the first joint named.
    """
    q, v, tau = row["q"], row["v"], row["tau"]
    q_names, v_names = entry_names(inp.plant, "q"), entry_names(inp.plant, "v")
    parts: list[str] = []
    first: list[str] = []
    for what, values, names in (("q", q, q_names), ("v", v, v_names), ("tau", tau, v_names)):
        bad = [names[i] for i in np.flatnonzero(~np.isfinite(values))]
        if bad:
            parts.append(f"{what} not finite at {', '.join(bad)}")
            first += bad[:1]
    for what, values, bound, unit in (("tau", tau, inp.tau_bound, "N m"), ("v", v, inp.v_bound, "rad/s")):
        over = np.flatnonzero(np.isfinite(values) & (np.abs(values) > bound))
        if over.size:
            at = ", ".join(f"{v_names[i]} ({abs(values[i]):.4g} {unit})" for i in over)
            parts.append(f"|{what}| > {bound:g} {unit} at {at}")
            first.append(v_names[over[0]])
    return Divergence(
        step=step, cause=cause, joint=first[0] if first else None, message="; ".join(parts),
        **{key: row[key].copy() for key in RECORD_FIELDS},
    )  # fmt: skip
