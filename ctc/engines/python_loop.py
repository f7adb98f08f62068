r"""The reference closed loop in plain Python: any controller, the oracle of the compiled kernel.

Written in the shape of the C++ loop so that the two read side by side: :class:`ReferenceLoop` is
``_kernel.cpp``'s ``class Loop`` method for method (``run``, ``loop``, ``control``, ``law``,
``measure_q``, ``estimate_velocity``, ``delayed``, ``saturate``, ``stage_torque``, ``derivative``,
``forward``, ``substeps_of``, ``rk4_step``, ``friction_half_step``, ``check``), and :func:`run_loop` builds one and
runs it.
For k = 0..N (:meth:`ReferenceLoop.loop`):

1. at a control instant (every row under continuous control, ``k % hold == 0`` under sampled
   control: :meth:`~ReferenceLoop.control`) the controller measures (q_m = Q(q ⊕ n_j), n the sensor
   noise at j = 2k and Q the encoder; q̇_m = q̇, or under sampled control the low-passed difference
   of q_m), computes its command, which a delay line holds back ``delay`` periods, and the torque
   limit clamps;
2. row k is recorded (q, q̇, the applied torque τ, e = q_des ⊖ q, ė = v_des − q̇ against the
   desired sample 2k — the true errors — and the extras asked for) and its health checked
   (:meth:`~ReferenceLoop.record_row`);
3. for k < N one step of classical RK4 on the configuration manifold of the plant of eq. (1)
   (:meth:`~ReferenceLoop.rk4_step` over :meth:`~ReferenceLoop.derivative`),

.. math::

    \ddot q = \mathrm{ABA}_P(q, \dot q,\ \tau_a - F(\dot q) - \tau_d(t)),\qquad
    \dot\tau_a = (\tau_{in} - \tau_a) / T_a

(τ_a = τ_in without an actuator lag; τ_in the clamped command, held over the step under sampled
control, the continuous law's at each stage under continuous control; on a model with mimic joints,
which ABA refuses, q̈ = M⁻¹(u − nle) by CRBA and a dense solve), cut into ``substeps`` (or, near a
velocity reversal of a joint with dry friction, ``stiff_substeps``) RK4 sub-steps. With the implicit friction
step (``plant_terms.friction_step == "implicit"``, :mod:`ctc.plant.friction_step`) a step near a velocity
reversal of a joint with dry friction (where sub-steps would cut it) takes F(q̇) out of the stages:
a_0 = q̈ of the rest at (q_k, q̇_k) (no friction), q̇ ← the friction sub-problem q̇' = a_0 − M(q_k)⁻¹F(q̇) over dt/2
(:meth:`~ReferenceLoop.friction_half_step`), the RK4 sub-steps of the rest minus a_0 (the first stage evaluated
afresh at the new q̇), then the same half-step at q_{k+1} (balanced Strang splitting). A stage at a
fractional position of the half-step grid reads the desired motion by cubic Hermite interpolation
(q_des from q_des and v_des at both ends, on the configuration manifold; v_des from v_des and
a_des), a_des, the disturbance and the noise linearly.

An adaptive controller (:class:`~ctc.engines.contract.AdaptiveLoopController`) adds its estimates Φ̂
to the state, with the rate :math:`\dot{\hat\Phi} = \Gamma Y^\top s` its law returns with τ:

- continuous control: RK4 on (q, q̇, τ_a, Φ̂), τ and Φ̂̇ evaluated at every stage (of every
  sub-step) at the stage's state and estimates;
- sampled control: at a control instant of period p the command uses Φ̂_p, then
  :math:`\hat\Phi_{p+1} = \hat\Phi_p + T\,\dot{\hat\Phi}_p` (forward Euler over the period T =
  ``hold``·dt, from the measured state of the instant, as a digital controller computes it); Φ̂ is
  held in between;
- with projection (:attr:`~ctc.engines.contract.Adaptation.project`), Φ̂ is made physically consistent
  at every control instant (every row under continuous control), before the law uses it.

The record's "phi" row k is the Φ̂ the newest command used (continuous: Φ̂(t_k)).

A task-space controller (:class:`~ctc.engines.contract.TaskLoopController`, the grid holding the frame's
desired motion in ``grid.task``) is called as ``task_torque(q, v, q_0, 0, 0, x_des)`` with x_des = (p, R, ν,
ν̇) of the stage: the grid row, or between rows (sub-steps) the cubic Hermite interpolation of p from (p, ṗ),
of R on SO(3), R = exp₃(h10·hs·ω_i + h01·log₃(R_{i+1}R_iᵀ) + h11·hs·ω_{i+1}) R_i, of ν from (ν, ν̇), ν̇
linearly (:meth:`ReferenceLoop.task_at`); its joint grid is the posture q_0 at rest.

With ``record_every`` r > 1 the rows of steps k = 0, r, 2r, ... are recorded (and a failing step's);
the :class:`~ctc.engines.contract.LoopStats` count every healthy step, in the kernel's order. A grid on
the steps alone (``half_steps`` False, sampled control) is read at row k for step k.

Every floating-point operation happens in the order of the kernel's (and of this loop's first,
single-function version: its records are equal to the bit).
"""

from __future__ import annotations

import math
import time
from typing import cast

import numpy as np
import pinocchio as pin

from ctc.engines.contract import (
    AdaptiveLoopController,
    Divergence,
    DivergenceCause,
    LoopInput,
    LoopOutput,
    LoopStats,
    ProgressFn,
    TaskLoopController,
    divergence,
    empty_record,
    unhealthy,
)
from ctc.joints import has_mimic_joints
from ctc.names import RunStatus
from ctc.plant.friction_step import friction_flow
from ctc.plant.sensor import quantize

__all__ = ["STICK_BAND", "ReferenceLoop", "grid_pos", "hermite", "run_loop"]

#: A step of a joint with dry friction is sub-stepped when |v_i| ≤ dt |a_i| + STICK_BAND ε (as the kernel).
STICK_BAND = 4.0

_NO_RATE = np.zeros(0)  # Φ̂ and its rate of a controller without a state (never written to)

#: A frame's desired motion at one stage: p [m] (3,), R (3, 3), ν [m/s, rad/s] (6,), ν̇ (6,).
TaskSampleRow = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def grid_pos(k: int, s: int, m: int, c: int) -> tuple[int, float]:
    """Stage c (0, 1, 2 half sub-steps) of sub-step s of m in step k: (row i, fraction w) of 2k + (2s + c)/m."""
    if m == 1:
        return 2 * k + c, 0.0
    f = (2 * s + c) / m
    fl = math.floor(f)
    return 2 * k + fl, f - fl


def _sample(x: np.ndarray, i: int, w: float) -> np.ndarray:
    """Row i of a grid array, or the linear interpolation a fraction w towards row i + 1."""
    return x[i] if w == 0.0 else x[i] + w * (x[i + 1] - x[i])


def hermite(w: float) -> tuple[float, float, float, float]:
    """The cubic Hermite basis (h00, h10, h01, h11) at w in [0, 1]."""
    w2, w3 = w * w, w * w * w
    return 2.0 * w3 - 3.0 * w2 + 1.0, w3 - 2.0 * w2 + w, -2.0 * w3 + 3.0 * w2, w3 - w2


class ReferenceLoop:
    """The closed loop of one :class:`~ctc.engines.contract.LoopInput`, step by step as the kernel's ``Loop``.

    Built once per run from its input (trusted: :func:`ctc.simulation.simulate` checks it), run once by
    :meth:`run`. The loop's state lives in its attributes, as the C++ members; the methods read it and
    each step's arrays are fresh (no array is changed in place but the record and its counters).

    Attributes:
        q: configuration, shape (nq,).
        v: velocity [rad/s], shape (nv,).
        ta: the actuator's torque τ_a [N m], shape (nv,) (τ_in without a lag).
        phi: the estimates Φ̂, shape (p,) (empty without adaptation).
        cmd: the controller's newest command [N m], shape (nv,).
        applied_cmd: the command in force (the delay line's output) [N m], shape (nv,).
        tin: the actuator's input, the clamped ``applied_cmd`` [N m], shape (nv,).
        vm: the velocity the controller measured at the last instant [rad/s], shape (nv,).
        rows: the record's valid rows so far.
        steps: the healthy steps so far.
        failed: the unhealthy row once the run diverged, else None.
    """

    # Fixed slots (every attribute __init__ sets): cheaper attribute reads in the per-stage methods.
    __slots__ = (
        "a_des", "adaptive", "adaptive_ctrl", "applied_cmd", "cmd", "data", "difference_estimate", "disturbance",
        "dphi", "dt", "est", "every", "failed", "friction", "has_friction", "hold", "hs", "implicit", "inertia_q",
        "inp", "integrate_phi", "lag", "lag_t", "limit", "mimic", "model", "n", "noise", "per_step", "period_s", "phi",
        "phi_cmd", "project", "q",
        "q_des", "q_prev", "rec", "rec_a", "rec_cmd", "rec_phi", "rec_qm", "rec_vm", "resolution", "rigid", "ring",
        "rows", "saturated", "sensor", "start", "stats", "steps", "ta", "task", "task_torque", "tau_bound", "terms",
        "tin", "torque", "v", "v_bound", "v_des", "vm", "zero"
    )  # fmt: skip

    def __init__(self, inp: LoopInput) -> None:
        """Take the run's constants out of ``inp`` and set the loop's state at k = 0 (q0, q̇0, Φ̂(0))."""
        model = inp.plant
        nv = model.nv
        self.inp, self.model, self.data = inp, model, model.createData()
        self.mimic = has_mimic_joints(model)  # forward dynamics by CRBA (ABA refuses mimic joints)
        self.q_des, self.v_des, self.a_des = inp.grid.q, inp.grid.v, inp.grid.a
        self.n, self.hold, self.dt, self.per_step = inp.n_steps, inp.hold, inp.dt, inp.grid.per_step
        self.hs, self.period_s = 0.5 * inp.dt, inp.hold * inp.dt  # the grid's spacing, the control period [s]
        self.v_bound, self.tau_bound, self.every = inp.v_bound, inp.tau_bound, inp.record_every
        self.terms, self.sensor = terms, sensor = inp.plant_terms, inp.sensor_terms
        self.friction, self.disturbance, self.limit = terms.friction, terms.disturbance, terms.torque_limit
        self.has_friction = not terms.friction.is_zero
        self.rigid = not self.has_friction and terms.disturbance is None  # no term but the actuator's torque
        self.implicit = self.has_friction and terms.friction_step == "implicit"  # F(q̇) out of RK4 (friction_flow)
        self.inertia_q: np.ndarray | None = None  # M(q) [kg m²] (nv, nv) of the current q (implicit friction step)
        self.zero = np.zeros(nv)  # the balance a_0 = 0: q̈ of the rest of eq. (1) alone
        self.lag, self.lag_t = terms.actuator_time_constant > 0, terms.actuator_time_constant
        self.noise, self.resolution = sensor.noise, sensor.resolution
        self.difference_estimate = bool(inp.hold) and sensor.velocity == "difference"
        adaptation = inp.adaptation
        self.adaptive = adaptation is not None
        self.project = adaptation is not None and adaptation.project
        self.integrate_phi = self.adaptive and inp.hold == 0  # RK4 on Φ̂ (continuous control); else held
        self.torque = inp.controller.torque
        self.task = inp.grid.task  # a task-space law's desired frame motion (None: a joint-space law)
        self.task_torque = cast(TaskLoopController, inp.controller).task_torque if self.task is not None else None
        self.adaptive_ctrl = cast(AdaptiveLoopController, inp.controller)  # used only when adaptive
        self.rec = rec = empty_record(model, inp.n_steps, inp.extras, inp.parameters, inp.record_every)
        self.rec_a, self.rec_cmd, self.rec_qm, self.rec_vm, self.rec_phi = (
            rec.get(key) for key in ("a", "tau_cmd", "q_meas", "v_meas", "phi")
        )
        self.stats = LoopStats.start(model.nq, nv)
        self.saturated = np.zeros(nv, dtype=np.int64)
        self.ring = np.zeros((inp.delay + 1, nv)) if inp.delay else None  # the delay line, one command a row
        self.q, self.v = inp.q0, inp.v0
        self.phi = _NO_RATE if adaptation is None else adaptation.phi0
        self.cmd = self.applied_cmd = self.tin = self.ta = self.vm = self.est = self.q_prev = np.zeros(nv)
        self.dphi = self.phi_cmd = _NO_RATE  # Φ̂̇ at the last instant, the Φ̂ its command used
        self.rows = self.steps = 0
        self.failed: Divergence | None = None
        self.start = time.perf_counter()

    def run(self, progress: ProgressFn | None = None) -> LoopOutput:
        """Run the loop from k = 0 once: the record (see :func:`run_loop`), timed."""
        self.start = time.perf_counter()
        try:
            status = self.loop(progress)
        except KeyboardInterrupt:
            return self.output("interrupted")
        if status == "completed" and progress is not None:
            progress(self.n, self.n)
        return self.output(status)

    def loop(self, progress: ProgressFn | None) -> RunStatus:
        """Rows k = 0..N: control at an instant, record and check row k, one RK4 step; "completed" or "diverged"."""
        n, hold, lag, rec_a = self.n, self.hold, self.lag, self.rec_a
        control, record_row, derivative, rk4_step = self.control, self.record_row, self.derivative, self.rk4_step
        report = max(n // 100, 1)
        for k in range(n + 1):
            if hold == 0 or k % hold == 0:  # the control instant: measure, command, delay, clamp
                control(k)
            if k == 0 and lag:
                self.ta = self.tin  # the actuator starts settled on the first command
            row = record_row(k)
            if self.failed is not None:
                return "diverged"
            a1, dta1 = derivative(self.q, self.v, self.ta, 2 * k, 0.0, self.tin)
            if row is not None and rec_a is not None:
                rec_a[row] = a1
            if k < n:
                rk4_step(k, a1, dta1)
                if progress is not None and k % report == 0:
                    progress(k, n)
        return "completed"

    def control(self, k: int) -> None:
        """The control instant of row k: measure, (project Φ̂,) run the law, (update Φ̂,) delay, clamp.

        Sets ``cmd`` (and Φ̂̇ ``dphi`` at the instant: the first RK4 stage's under continuous control),
        ``applied_cmd`` and the actuator's input ``tin``.
        """
        jd = self.per_step * k
        qm = self.measure_q(self.q, 2 * k, 0.0)
        if self.project:
            self.phi = self.adaptive_ctrl.project(self.phi)
        self.phi_cmd = self.phi
        if self.hold == 0:
            self.cmd, self.dphi = self.law(
                qm, self.v, self.q_des[jd], self.v_des[jd], self.a_des[jd], self.phi, self.task_at(jd, 0.0)
            )
            self.applied_cmd = self.cmd
        else:
            period = k // self.hold
            vm = self.estimate_velocity(period, qm)
            self.cmd, self.dphi = self.law(
                qm, vm, self.q_des[jd], self.v_des[jd], self.a_des[jd], self.phi, self.task_at(jd, 0.0)
            )
            if self.adaptive:
                self.phi = self.phi + self.period_s * self.dphi  # forward Euler over the period
            self.applied_cmd = self.delayed(period)
        self.tin = self.saturate(self.applied_cmd)

    def law(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_des: np.ndarray,
        v_des: np.ndarray,
        a_des: np.ndarray,
        phi: np.ndarray,
        x_des: TaskSampleRow | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The law at a measured state (q (nq,), v [rad/s] (nv,)) and desired sample: (τ [N m] (nv,), Φ̂̇ (p,)) at Φ̂.

        A task-space law also takes the frame's desired motion ``x_des`` (:meth:`task_at`).
        """
        if self.adaptive:
            return self.adaptive_ctrl.adaptive_torque(q, v, q_des, v_des, a_des, phi)
        if self.task_torque is not None and x_des is not None:
            return self.task_torque(q, v, q_des, v_des, a_des, x_des), _NO_RATE
        return self.torque(q, v, q_des, v_des, a_des), _NO_RATE

    def task_at(self, i: int, w: float) -> TaskSampleRow | None:
        """The frame's desired (p [m] (3,), R (3, 3), ν (6,), ν̇ (6,)) at grid position (i, w) (None: no task).

        Between rows (w > 0) by cubic Hermite interpolation as the joints' (:meth:`stage_torque`): p from p and ṗ,
        R = exp₃(h10 hs ω_i + h01 log₃(R_{i+1} R_iᵀ) + h11 hs ω_{i+1}) R_i on the rotations, ν from ν and ν̇;
        ν̇ linear.
        """
        task = self.task
        if task is None:
            return None
        if w == 0.0:
            return task.p[i], task.rot[i].reshape(3, 3), task.v[i], task.a[i]
        h00, h10, h01, h11 = hermite(w)
        hs = self.hs
        v0, v1, a0, a1 = task.v[i], task.v[i + 1], task.a[i], task.a[i + 1]
        r0, r1 = task.rot[i].reshape(3, 3), task.rot[i + 1].reshape(3, 3)
        p = task.p[i] + ((h10 * hs) * v0[:3] + h01 * (task.p[i + 1] - task.p[i]) + (h11 * hs) * v1[:3])
        rot = pin.exp3((h10 * hs) * v0[3:] + h01 * pin.log3(r1 @ r0.T) + (h11 * hs) * v1[3:]) @ r0
        nu = h00 * v0 + (h10 * hs) * a0 + h01 * v1 + (h11 * hs) * a1
        return p, rot, nu, a0 + w * (a1 - a0)

    def measure_q(self, q: np.ndarray, i: int, w: float) -> np.ndarray:
        """The measured configuration (nq,) at grid position (i, w): q ⊕ noise, quantised to the encoder steps."""
        qm = q if self.noise is None else pin.integrate(self.model, q, _sample(self.noise, i, w))
        return qm if self.resolution is None else quantize(self.model, qm, self.resolution)

    def estimate_velocity(self, period: int, qm: np.ndarray) -> np.ndarray:
        """The measured velocity [rad/s] (nv,) of the instant of ``period``, ``qm`` (nq,) just measured.

        The true q̇, or the backward difference of the measured positions over the period T, low-passed:
        est ← est + α ((q_m ⊖ q_m,prev) / T − est), started on the true q̇ at period 0.
        """
        if self.sensor.velocity == "exact":
            self.vm = self.v
            return self.vm
        if period == 0:
            self.est = self.v  # the estimator starts on the true initial velocity
        else:
            raw = pin.difference(self.model, self.q_prev, qm) / self.period_s
            self.est = self.est + self.sensor.filter_gain * (raw - self.est)
        self.q_prev = qm
        self.vm = self.est
        return self.vm

    def delayed(self, period: int) -> np.ndarray:
        """The command [N m] (nv,) of period − delay; the line starts full of the first command."""
        ring = self.ring
        if ring is None:
            return self.cmd
        if period == 0:
            ring[:] = self.cmd
        ring[period % len(ring)] = self.cmd
        return ring[(period + 1) % len(ring)].copy()

    def saturate(self, cmd: np.ndarray) -> np.ndarray:
        """The command [N m] (nv,) clamped to ±the torque limit (itself without a limit)."""
        return cmd if self.limit is None else np.clip(cmd, -self.limit, self.limit)

    def stage_torque(
        self, q: np.ndarray, v: np.ndarray, phi: np.ndarray, i: int, w: float, held: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(actuator input [N m] (nv,), Φ̂̇ (p,)) at a stage: the continuous law at (q, v, Φ̂) and (i, w), or ``held``.

        Between grid rows (w > 0) the desired motion is the cubic Hermite interpolation: q_des from q_des
        and v_des at both rows (on the manifold), v_des from v_des and a_des; a_des linear.
        """
        if self.hold:
            return held, _NO_RATE
        qm = self.measure_q(q, i, w)
        if w == 0.0:
            tau, rate = self.law(qm, v, self.q_des[i], self.v_des[i], self.a_des[i], phi, self.task_at(i, 0.0))
            return self.saturate(tau), rate
        q_des, v_des, a_des = self.q_des, self.v_des, self.a_des
        h00, h10, h01, h11 = hermite(w)
        hs, model = self.hs, self.model
        d = pin.difference(model, q_des[i], q_des[i + 1])  # (nv,)
        qd = pin.integrate(model, q_des[i], (h10 * hs) * v_des[i] + h01 * d + (h11 * hs) * v_des[i + 1])
        vd = h00 * v_des[i] + (h10 * hs) * a_des[i] + h01 * v_des[i + 1] + (h11 * hs) * a_des[i + 1]
        tau, rate = self.law(qm, v, qd, vd, _sample(a_des, i, w), phi, self.task_at(i, w))
        return self.saturate(tau), rate

    def derivative(
        self,
        q: np.ndarray,
        v: np.ndarray,
        ta: np.ndarray,
        i: int,
        w: float,
        tin: np.ndarray,
        balance: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q̈ [rad/s²] (nv,), τ̇_a [N m/s] (nv,)) of the plant of eq. (1) at a stage; ``tin`` the actuator's input.

        With a ``balance`` a_0 [rad/s²] (nv,): q̈ of the rest of eq. (1) (no friction) less a_0, the RK4 part of
        the implicit friction step (:mod:`ctc.plant.friction_step`).
        """
        lag = self.lag
        applied = ta if lag else tin
        if self.rigid:
            acc = self.forward(q, v, applied)
        else:
            u = applied
            if self.has_friction and balance is None:
                u = u - self.friction.force(v)
            if self.disturbance is not None:
                u = u - _sample(self.disturbance, i, w)
            acc = self.forward(q, v, u)
        if balance is not None:
            acc = acc - balance
        return acc, ((tin - ta) / self.lag_t if lag else ta)

    def forward(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Forward dynamics q̈ = M(q)⁻¹ (u − nle(q, q̇)) [rad/s²] (nv,): ABA, or CRBA and a dense solve (mimic joints)."""
        model, data = self.model, self.data
        if not self.mimic:
            return pin.aba(model, data, q, v, u)
        m = pin.crba(model, data, q)  # (nv, nv)
        return np.linalg.solve(np.triu(m) + np.triu(m, 1).T, u - pin.nonLinearEffects(model, data, q, v))

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """M(q) [kg m²], shape (nv, nv), by CRBA (its upper triangle, mirrored)."""
        m = pin.crba(self.model, self.data, q)
        return np.triu(m) + np.triu(m, 1).T

    def friction_half_step(self, q: np.ndarray, v: np.ndarray, a0: np.ndarray, start: bool) -> np.ndarray:
        """The velocity [rad/s] (nv,) after the friction sub-problem v̇ = a_0 − M(q)⁻¹F(v) over dt/2.

        The sub-problem is :func:`~ctc.plant.friction_step.friction_flow`'s.

        M(q) is taken at the ``start`` of a step when the end of the one before has not left it, else afresh.
        """
        if not start or self.inertia_q is None:
            self.inertia_q = self.inertia(q)
        return friction_flow(self.inertia_q, v, self.hs, self.friction, a0)

    def near_stick(self, v: np.ndarray, a1: np.ndarray) -> bool:
        """True when a step from v [rad/s], q̈ a1 (nv,) is near a velocity reversal of a joint with dry friction."""
        friction = self.friction
        near = (friction.coulomb > 0) & (np.abs(v) <= self.dt * np.abs(a1) + STICK_BAND * friction.smoothing)
        return bool(np.any(near))

    def friction_start(
        self, k: int, q: np.ndarray, v: np.ndarray, ta: np.ndarray, a1: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(q̇ [rad/s], a_0 [rad/s²]) (nv,) to start step k from: the implicit friction step's first half, or (v, None).

        The implicit friction step is taken near a velocity reversal of a joint with dry friction only
        (:meth:`near_stick`); a_0 is q̈ of the rest of eq. (1) at (q_k, q̇_k), under the step's input.
        """
        if not (self.implicit and self.near_stick(v, a1)):
            self.inertia_q = None  # q moves on: the cached M(q) is no longer of it
            return v, None
        a0 = self.derivative(q, v, ta, 2 * k, 0.0, self.tin, self.zero)[0]
        return self.friction_half_step(q, v, a0, start=True), a0

    def substeps_of(self, v: np.ndarray, a1: np.ndarray) -> int:
        """Sub-steps of a step from v [rad/s], q̈ a1 (nv,): more near a velocity reversal of a dry-friction joint."""
        terms = self.terms
        if terms.stiff_substeps > terms.substeps and self.near_stick(v, a1):
            return terms.stiff_substeps
        return terms.substeps

    def rk4_step(self, k: int, a1: np.ndarray, dta1: np.ndarray) -> None:
        """Classical RK4 over step k in m sub-steps from (q, v, τ_a, Φ̂), in place on the loop's state.

        The first stage (a1, dta1 with input ``tin``, and Φ̂̇ ``dphi``) is known (with the implicit friction
        step it is evaluated afresh, after the first friction half-step); under sampled control Φ̂ is held.
        """
        q, v, ta, phi, tin1, dphi1 = self.q, self.v, self.ta, self.phi, self.tin, self.dphi
        model, integrate, lag, integrate_phi = self.model, pin.integrate, self.lag, self.integrate_phi
        stage_torque, derivative = self.stage_torque, self.derivative
        m = self.substeps_of(v, a1)
        h = self.dt / m
        h2, h6 = 0.5 * h, h / 6.0
        v, a0 = self.friction_start(k, q, v, ta, a1)  # a0: None, or F(q̇) out of the stages (less a_0)
        for s in range(m):
            i0, w0 = grid_pos(k, s, m, 0)
            i1, w1 = grid_pos(k, s, m, 1)
            i2, w2 = grid_pos(k, s, m, 2)
            if s > 0 or a0 is not None:
                tin_s, dphi1 = stage_torque(q, v, phi, i0, w0, tin1)
                a1, dta1 = derivative(q, v, ta, i0, w0, tin_s, a0)
            q2, v2 = integrate(model, q, h2 * v), v + h2 * a1
            ta2 = ta + h2 * dta1 if lag else ta
            phi2 = phi + h2 * dphi1 if integrate_phi else phi
            tin2, dphi2 = stage_torque(q2, v2, phi2, i1, w1, tin1)
            a2, dta2 = derivative(q2, v2, ta2, i1, w1, tin2, a0)
            q3, v3 = integrate(model, q, h2 * v2), v + h2 * a2
            ta3 = ta + h2 * dta2 if lag else ta
            phi3 = phi + h2 * dphi2 if integrate_phi else phi
            tin3, dphi3 = stage_torque(q3, v3, phi3, i1, w1, tin1)
            a3, dta3 = derivative(q3, v3, ta3, i1, w1, tin3, a0)
            q4, v4 = integrate(model, q, h * v3), v + h * a3
            ta4 = ta + h * dta3 if lag else ta
            phi4 = phi + h * dphi3 if integrate_phi else phi
            tin4, dphi4 = stage_torque(q4, v4, phi4, i2, w2, tin1)
            a4, dta4 = derivative(q4, v4, ta4, i2, w2, tin4, a0)
            q = integrate(model, q, h6 * (v + 2.0 * v2 + 2.0 * v3 + v4))
            v = v + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            if lag:
                ta = ta + h6 * (dta1 + 2.0 * dta2 + 2.0 * dta3 + dta4)
            if integrate_phi:
                phi = phi + h6 * (dphi1 + 2.0 * dphi2 + 2.0 * dphi3 + dphi4)
        if a0 is not None:
            v = self.friction_half_step(q, v, a0, start=False)
        self.q, self.v, self.ta, self.phi = q, v, ta, phi

    def check(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> DivergenceCause | None:
        """The first failed health test of a row (q (nq,), v [rad/s], τ [N m] (nv,)), None when healthy."""
        return unhealthy(q, v, tau, self.v_bound, self.tau_bound)

    def record_row(self, k: int) -> int | None:
        """Row k: the applied torque and the true errors, checked, recorded when due, counted in the statistics.

        A recorded row holds q, q̇, the applied τ, e, ė and the extras asked for (but "a", the loop's).

        Returns:
            the record's row of step k, or None when it is not recorded (a failing row is always recorded,
            past the valid rows, and kept in ``failed``).
        """
        q, v, jd = self.q, self.v, self.per_step * k
        applied = self.ta if self.lag else self.tin
        e, e_dot = pin.difference(self.model, q, self.q_des[jd]), self.v_des[jd] - v
        if self.limit is not None:
            self.saturated += np.abs(self.applied_cmd) > self.limit
        cause = self.check(q, v, applied)
        row = self.rows  # the row of step k, when it is recorded
        recorded = k % self.every == 0 or cause is not None
        if recorded:
            rec = self.rec
            rec["q"][row], rec["v"][row], rec["tau"][row], rec["e"][row], rec["e_dot"][row] = q, v, applied, e, e_dot
            if self.rec_cmd is not None:
                self.rec_cmd[row] = self.cmd
            if self.rec_qm is not None:
                self.rec_qm[row] = self.measure_q(q, 2 * k, 0.0)
            if self.rec_vm is not None:
                self.rec_vm[row] = self.vm if self.difference_estimate else v
            if self.rec_phi is not None:
                self.rec_phi[row] = self.phi_cmd
        if cause is not None:
            self.failed = divergence(self.inp, k, {key: x[row] for key, x in self.rec.items()}, cause)
            return row
        if recorded:
            self.rows = row + 1
        self.steps = k + 1
        self.stats.add(q, v, applied, e)
        return row if recorded else None

    def output(self, status: RunStatus) -> LoopOutput:
        """The record's valid rows, the status, the failing row ("diverged"), the counters and the loop's time."""
        s = self.stats
        stats = LoopStats(self.steps, s.v_max, s.tau_max, s.e_max, s.e_ssq, s.q_min, s.q_max)
        failed = self.failed if status == "diverged" else None
        return LoopOutput.of_record(
            self.rec, self.rows, status, failed, self.saturated, stats, time.perf_counter() - self.start
        )


def run_loop(inp: LoopInput, progress: ProgressFn | None = None) -> LoopOutput:
    """Run the closed loop of ``inp`` in Python (``inp.controller.torque`` at every control instant).

    Args:
        inp: the run (its inputs are trusted: :func:`ctc.simulation.simulate` checks them).
        progress: called as progress(k, N) about every N/100 steps, and at the end.

    Returns:
        the record: "completed" with N + 1 rows, "diverged" with the rows before the first unhealthy
        one (kept in ``divergence``), or "interrupted" (Ctrl-C) with the rows so far.
    """
    return ReferenceLoop(inp).run(progress)
