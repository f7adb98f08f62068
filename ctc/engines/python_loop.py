r"""The reference closed loop in plain Python: any controller, the oracle of the compiled kernel.

Written in the shape of the C++ loop (``_kernel.cpp``: ``Loop::run``, ``rk4_step``,
``stage_torque``) so the two read side by side. For k = 0..N: the controller runs when
``hold == 0 or k % hold == 0`` (continuous control, or the first step of a control period),
row k is recorded (q, v, τ, e = q_des ⊖ q, ė = v_des − v against the desired sample 2k),
the row's health is checked (:func:`~ctc.engines.contract.unhealthy`), and for k < N one
classical RK4 step on the configuration manifold follows:

.. math::

    a_1 = \mathrm{ABA}(q, v, \tau_1),\quad
    (q_2, v_2) = (q \oplus \tfrac{dt}{2} v,\ v + \tfrac{dt}{2} a_1),\quad
    a_2 = \mathrm{ABA}(q_2, v_2, \tau_2),\ \dots

    q^+ = q \oplus \tfrac{dt}{6}(v + 2 v_2 + 2 v_3 + v_4),\quad
    v^+ = v + \tfrac{dt}{6}(a_1 + 2 a_2 + 2 a_3 + a_4)

with the stage torques τ_2, τ_3, τ_4 of the continuous law at the desired samples 2k+1,
2k+1, 2k+2, or τ_1 held (sampled control).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.engines.contract import (
    LoopInput,
    LoopOutput,
    ProgressFn,
    divergence,
    empty_record,
    unhealthy,
)

__all__ = ["run_loop"]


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
    aba, integrate, difference, torque = pin.aba, pin.integrate, pin.difference, inp.controller.torque
    q_des, v_des, a_des = inp.grid.q, inp.grid.v, inp.grid.a
    n, hold, dt, v_bound, tau_bound = inp.n_steps, inp.hold, inp.dt, inp.v_bound, inp.tau_bound
    h2, h6 = dt / 2, dt / 6
    rec = empty_record(model, n)
    rec_q, rec_v, rec_tau, rec_e, rec_e_dot = (rec[key] for key in ("q", "v", "tau", "e", "e_dot"))

    def stage_torque(q: np.ndarray, v: np.ndarray, j: int, held: np.ndarray) -> np.ndarray:
        """The continuous law's torque at the state (q, v) and the desired sample j, or the held torque."""
        return held if hold else torque(q, v, q_des[j], v_des[j], a_des[j])

    def rk4_step(k: int, q: np.ndarray, v: np.ndarray, tau1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One classical RK4 step from t_k; tau1 is the first stage's torque."""
        j = 2 * k
        a1 = aba(model, data, q, v, tau1)
        q2, v2 = integrate(model, q, h2 * v), v + h2 * a1
        a2 = aba(model, data, q2, v2, stage_torque(q2, v2, j + 1, tau1))
        q3, v3 = integrate(model, q, h2 * v2), v + h2 * a2
        a3 = aba(model, data, q3, v3, stage_torque(q3, v3, j + 1, tau1))
        q4, v4 = integrate(model, q, dt * v3), v + dt * a3
        a4 = aba(model, data, q4, v4, stage_torque(q4, v4, j + 2, tau1))
        return integrate(model, q, h6 * (v + 2 * v2 + 2 * v3 + v4)), v + h6 * (a1 + 2 * a2 + 2 * a3 + a4)

    q, v = inp.q0, inp.v0
    tau: np.ndarray  # set at k = 0
    every = max(n // 100, 1)
    rows = 0
    try:
        for k in range(n + 1):
            j = 2 * k
            # tau: the continuous law's first stage torque, or the torque held during step k.
            if hold == 0 or k % hold == 0:
                tau = torque(q, v, q_des[j], v_des[j], a_des[j])
            rec_q[k], rec_v[k], rec_tau[k] = q, v, tau
            rec_e[k], rec_e_dot[k] = difference(model, q, q_des[j]), v_des[j] - v
            cause = unhealthy(q, v, tau, v_bound, tau_bound)
            if cause is not None:
                failed = divergence(inp, k, {key: x[k] for key, x in rec.items()}, cause)
                return LoopOutput.of_record(rec, k, "diverged", failed)
            rows = k + 1
            if k < n:
                q, v = rk4_step(k, q, v, tau)
                if progress is not None and k % every == 0:
                    progress(k, n)
    except KeyboardInterrupt:
        return LoopOutput.of_record(rec, rows, "interrupted")
    if progress is not None:
        progress(n, n)
    return LoopOutput.of_record(rec, n + 1, "completed")
