r"""The reference closed loop in plain Python: any controller, the oracle of the compiled kernel.

Written in the shape of the C++ loop (``_kernel.cpp``: ``Loop::run``, ``control``, ``measure_q``,
``stage_torque``, ``derivative``, ``rk4_step``) so the two read side by side. For k = 0..N:

1. at a control instant (every row under continuous control, ``k % hold == 0`` under sampled
   control) the controller measures (q_m = Q(q ⊕ n_j), n the sensor noise at j = 2k and Q the
   encoder; q̇_m = q̇, or under sampled control the low-passed difference of q_m), computes its
   command, which a delay line holds back ``delay`` periods, and the torque limit clamps;
2. row k is recorded (q, q̇, the applied torque τ, e = q_des ⊖ q, ė = v_des − q̇ against the
   desired sample 2k — the true errors — and the extras asked for) and its health checked;
3. for k < N one step of classical RK4 on the configuration manifold of the plant of eq. (1),

.. math::

    \ddot q = \mathrm{ABA}_P(q, \dot q,\ \tau_a - F(\dot q) - \tau_d(t)),\qquad
    \dot\tau_a = (\tau_{in} - \tau_a) / T_a

(τ_a = τ_in without an actuator lag; τ_in the clamped command, held over the step under sampled
control, the continuous law's at each stage under continuous control), cut into ``substeps``
(or, near a velocity reversal of a joint with dry friction, ``stiff_substeps``) RK4 sub-steps.
A stage at a fractional position of the half-step grid reads the desired motion by cubic Hermite
interpolation (q_des from q_des and v_des at both ends, on the configuration manifold; v_des from
v_des and a_des), a_des, the disturbance and the noise linearly.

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

With ``record_every`` r > 1 the rows of steps k = 0, r, 2r, ... are recorded (and a failing step's);
the :class:`~ctc.engines.contract.LoopStats` count every healthy step, in the kernel's order. A grid on
the steps alone (``half_steps`` False, sampled control) is read at row k for step k.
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
    LoopInput,
    LoopOutput,
    LoopStats,
    ProgressFn,
    divergence,
    empty_record,
    unhealthy,
)
from ctc.joints import has_mimic_joints
from ctc.names import RunStatus
from ctc.plant.sensor import quantize

__all__ = ["STICK_BAND", "grid_pos", "run_loop"]

#: A step of a joint with dry friction is sub-stepped when |v_i| ≤ dt |a_i| + STICK_BAND ε (as the kernel).
STICK_BAND = 4.0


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


def _crba_forward(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """q̈ = M(q)⁻¹ (τ − nle(q, q̇)) by CRBA and a dense solve: for models with mimic joints (ABA refuses them)."""
    m = pin.crba(model, data, q)
    return np.linalg.solve(np.triu(m) + np.triu(m, 1).T, tau - pin.nonLinearEffects(model, data, q, v))


def run_loop(inp: LoopInput, progress: ProgressFn | None = None) -> LoopOutput:
    """Run the closed loop of ``inp`` in Python (``inp.controller.torque`` at every control instant).

    Args:
        inp: the run (its inputs are trusted: :func:`ctc.simulation.simulate` checks them).
        progress: called as progress(k, N) about every N/100 steps, and at the end.

    Returns:
        the record: "completed" with N + 1 rows, "diverged" with the rows before the first unhealthy
        one (kept in ``divergence``), or "interrupted" (Ctrl-C) with the rows so far.
    """
    model, data = inp.plant, inp.plant.createData()
    integrate, difference, torque = pin.integrate, pin.difference, inp.controller.torque
    aba = _crba_forward if has_mimic_joints(model) else pin.aba
    q_des, v_des, a_des = inp.grid.q, inp.grid.v, inp.grid.a
    n, hold, dt, v_bound, tau_bound = inp.n_steps, inp.hold, inp.dt, inp.v_bound, inp.tau_bound
    terms, sensor = inp.plant_terms, inp.sensor_terms
    friction, disturbance, limit = terms.friction, terms.disturbance, terms.torque_limit
    has_friction = not friction.is_zero
    lag, lag_t = terms.actuator_time_constant > 0, terms.actuator_time_constant
    noise, resolution = sensor.noise, sensor.resolution
    difference_estimate = bool(hold) and sensor.velocity == "difference"
    period_s = hold * dt
    adaptation = inp.adaptation
    every, per_step = inp.record_every, inp.grid.per_step
    rec = empty_record(model, n, inp.extras, inp.parameters, every)
    stats = LoopStats.start(model.nq, model.nv)
    rec_q, rec_v, rec_tau, rec_e, rec_e_dot = (rec[key] for key in ("q", "v", "tau", "e", "e_dot"))
    rec_a, rec_cmd, rec_qm, rec_vm, rec_phi = (rec.get(key) for key in ("a", "tau_cmd", "q_meas", "v_meas", "phi"))
    saturated = np.zeros(model.nv, dtype=np.int64)
    ring = np.zeros((inp.delay + 1, model.nv)) if inp.delay else None

    def measure_q(q: np.ndarray, i: int, w: float) -> np.ndarray:
        """The measured configuration at grid position (i, w): q ⊕ noise, quantised to the encoder steps."""
        qm = q if noise is None else integrate(model, q, _sample(noise, i, w))
        return qm if resolution is None else quantize(model, qm, resolution)

    def saturate(cmd: np.ndarray) -> np.ndarray:
        return cmd if limit is None else np.clip(cmd, -limit, limit)

    no_rate = np.zeros(0)  # Φ̂ and its rate of a controller without a state
    adaptive = adaptation is not None
    project = adaptation is not None and adaptation.project
    integrate_phi = adaptive and hold == 0  # RK4 on Φ̂ (continuous control); else held between instants
    adaptive_ctrl = cast(AdaptiveLoopController, inp.controller)  # used only when adaptive

    def stateless(
        q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray, phi: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        return torque(q, v, q_des, v_des, a_des), no_rate

    law = adaptive_ctrl.adaptive_torque if adaptive else stateless  # (τ, Φ̂̇) at a measured state

    hs = 0.5 * dt  # the grid's spacing

    def stage_torque(
        q: np.ndarray, v: np.ndarray, phi: np.ndarray, i: int, w: float, held: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(actuator input, Φ̂̇) at a stage: the continuous law at (q, v, Φ̂) and grid position (i, w), or the held."""
        if hold:
            return held, no_rate
        qm = measure_q(q, i, w)
        if w == 0.0:
            tau, rate = law(qm, v, q_des[i], v_des[i], a_des[i], phi)
            return saturate(tau), rate
        h00, h10, h01, h11 = hermite(w)
        d = difference(model, q_des[i], q_des[i + 1])
        qd = integrate(model, q_des[i], (h10 * hs) * v_des[i] + h01 * d + (h11 * hs) * v_des[i + 1])
        vd = h00 * v_des[i] + (h10 * hs) * a_des[i] + h01 * v_des[i + 1] + (h11 * hs) * a_des[i + 1]
        tau, rate = law(qm, v, qd, vd, _sample(a_des, i, w), phi)
        return saturate(tau), rate

    def derivative(
        q: np.ndarray, v: np.ndarray, ta: np.ndarray, i: int, w: float, tin: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q̈, τ̇_a) of the plant of eq. (1) at a stage; ``tin`` the actuator's input."""
        applied = ta if lag else tin
        if not has_friction and disturbance is None:
            acc = aba(model, data, q, v, applied)
        else:
            u = applied
            if has_friction:
                u = u - friction.force(v)
            if disturbance is not None:
                u = u - _sample(disturbance, i, w)
            acc = aba(model, data, q, v, u)
        return acc, ((tin - ta) / lag_t if lag else ta)

    def substeps_of(v: np.ndarray, a1: np.ndarray) -> int:
        if terms.stiff_substeps > terms.substeps:
            near = (friction.coulomb > 0) & (np.abs(v) <= dt * np.abs(a1) + STICK_BAND * friction.smoothing)
            if np.any(near):
                return terms.stiff_substeps
        return terms.substeps

    def rk4_step(
        k: int,
        q: np.ndarray,
        v: np.ndarray,
        ta: np.ndarray,
        phi: np.ndarray,
        tin1: np.ndarray,
        a1: np.ndarray,
        dta1: np.ndarray,
        dphi1: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Classical RK4 over step k in m sub-steps from (q, v, τ_a, Φ̂); the first stage (a1, dta1, dphi1) is known."""
        m = substeps_of(v, a1)
        h = dt / m
        h2, h6 = 0.5 * h, h / 6.0
        for s in range(m):
            i0, w0 = grid_pos(k, s, m, 0)
            i1, w1 = grid_pos(k, s, m, 1)
            i2, w2 = grid_pos(k, s, m, 2)
            if s > 0:
                tin_s, dphi1 = stage_torque(q, v, phi, i0, w0, tin1)
                a1, dta1 = derivative(q, v, ta, i0, w0, tin_s)
            q2, v2 = integrate(model, q, h2 * v), v + h2 * a1
            ta2 = ta + h2 * dta1 if lag else ta
            phi2 = phi + h2 * dphi1 if integrate_phi else phi
            tin2, dphi2 = stage_torque(q2, v2, phi2, i1, w1, tin1)
            a2, dta2 = derivative(q2, v2, ta2, i1, w1, tin2)
            q3, v3 = integrate(model, q, h2 * v2), v + h2 * a2
            ta3 = ta + h2 * dta2 if lag else ta
            phi3 = phi + h2 * dphi2 if integrate_phi else phi
            tin3, dphi3 = stage_torque(q3, v3, phi3, i1, w1, tin1)
            a3, dta3 = derivative(q3, v3, ta3, i1, w1, tin3)
            q4, v4 = integrate(model, q, h * v3), v + h * a3
            ta4 = ta + h * dta3 if lag else ta
            phi4 = phi + h * dphi3 if integrate_phi else phi
            tin4, dphi4 = stage_torque(q4, v4, phi4, i2, w2, tin1)
            a4, dta4 = derivative(q4, v4, ta4, i2, w2, tin4)
            q = integrate(model, q, h6 * (v + 2.0 * v2 + 2.0 * v3 + v4))
            v = v + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            if lag:
                ta = ta + h6 * (dta1 + 2.0 * dta2 + 2.0 * dta3 + dta4)
            if integrate_phi:
                phi = phi + h6 * (dphi1 + 2.0 * dphi2 + 2.0 * dphi3 + dphi4)
        return q, v, ta, phi

    q, v = inp.q0, inp.v0
    phi = no_rate if adaptation is None else adaptation.phi0  # the estimates Φ̂, a state of the loop
    cmd = applied_cmd = tin = ta = vm = est = q_prev = np.zeros(model.nv)  # set at k = 0
    dphi = phi_cmd = no_rate
    report = max(n // 100, 1)
    rows = steps = 0
    start = time.perf_counter()

    def output(status: RunStatus, failed: Divergence | None = None) -> LoopOutput:
        out_stats = LoopStats(steps, stats.v_max, stats.tau_max, stats.e_max, stats.e_ssq, stats.q_min, stats.q_max)
        return LoopOutput.of_record(rec, rows, status, failed, saturated, out_stats, time.perf_counter() - start)

    try:
        for k in range(n + 1):
            j, jd = 2 * k, per_step * k
            if hold == 0 or k % hold == 0:  # the control instant: measure, command, delay, clamp
                qm = measure_q(q, j, 0.0)
                if project:
                    phi = adaptive_ctrl.project(phi)
                phi_cmd = phi
                if hold == 0:
                    cmd, dphi = law(qm, v, q_des[jd], v_des[jd], a_des[jd], phi)
                    applied_cmd = cmd
                else:
                    period = k // hold
                    if sensor.velocity == "exact":
                        vm = v
                    else:
                        if period == 0:
                            est = v  # the estimator starts on the true initial velocity
                        else:
                            est = est + sensor.filter_gain * (difference(model, q_prev, qm) / period_s - est)
                        q_prev = qm
                        vm = est
                    cmd, dphi = law(qm, vm, q_des[jd], v_des[jd], a_des[jd], phi)
                    if adaptive:
                        phi = phi + period_s * dphi  # forward Euler over the period
                    if ring is None:
                        applied_cmd = cmd
                    else:
                        if period == 0:
                            ring[:] = cmd
                        ring[period % len(ring)] = cmd
                        applied_cmd = ring[(period + 1) % len(ring)].copy()
                tin = saturate(applied_cmd)
            if k == 0 and lag:
                ta = tin  # the actuator starts settled on the first command
            applied = ta if lag else tin
            e, e_dot = difference(model, q, q_des[jd]), v_des[jd] - v
            if limit is not None:
                saturated += np.abs(applied_cmd) > limit
            cause = unhealthy(q, v, applied, v_bound, tau_bound)
            row = rows  # the row of step k, when it is recorded
            recorded = k % every == 0 or cause is not None
            if recorded:
                rec_q[row], rec_v[row], rec_tau[row], rec_e[row], rec_e_dot[row] = q, v, applied, e, e_dot
                if rec_cmd is not None:
                    rec_cmd[row] = cmd
                if rec_qm is not None:
                    rec_qm[row] = measure_q(q, j, 0.0)
                if rec_vm is not None:
                    rec_vm[row] = vm if difference_estimate else v
                if rec_phi is not None:
                    rec_phi[row] = phi_cmd
            if cause is not None:
                failed = divergence(inp, k, {key: x[row] for key, x in rec.items()}, cause)
                return output("diverged", failed)
            if recorded:
                rows = row + 1
            steps = k + 1
            stats.add(q, v, applied, e)
            a1, dta1 = derivative(q, v, ta, j, 0.0, tin)
            if recorded and rec_a is not None:
                rec_a[row] = a1
            if k < n:
                q, v, ta, phi = rk4_step(k, q, v, ta, phi, tin, a1, dta1, dphi)
                if progress is not None and k % report == 0:
                    progress(k, n)
    except KeyboardInterrupt:
        return output("interrupted")
    if progress is not None:
        progress(n, n)
    return output("completed")
