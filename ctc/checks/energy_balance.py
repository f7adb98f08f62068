"""The energy balance of eq. (1): d/dt (T + U) = q̇ᵀτ, along a forward-dynamics run.

:func:`simulate_energy` integrates the motion and the work of the input torque with
classical RK4; :meth:`EnergyRun.balance_error` says how well the energy change
follows the work. :func:`ctc.checks.properties.energy_rows` makes the check row of it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ctc.checks.dynamics import Dynamics, Vec


@dataclass(frozen=True)
class EnergyRun:
    """A forward-dynamics run with the energy and the work of the input torque.

    Attributes:
        t: times [s], shape (K,).
        energy: kinetic + potential energy E [J], shape (K,).
        work: ∫ q̇ᵀτ dt from 0 [J], shape (K,).
        abs_work: ∫ |q̇ᵀτ| dt from 0 [J], shape (K,) (the scale of the balance).
    """

    t: np.ndarray
    energy: np.ndarray
    work: np.ndarray
    abs_work: np.ndarray

    def balance_error(self) -> float:
        """Return max |E(t) − E(0) − W(t)| / ∫|q̇ᵀτ| dt over the run (inf if the run broke off)."""
        err = np.abs(self.energy - self.energy[0] - self.work)
        if not np.all(np.isfinite(err)):
            return float("inf")
        return float(err.max() / self.abs_work[-1]) if self.abs_work[-1] > 0 else float(err.max())


def probe_torque(dyn: Dynamics, q_ref: Vec, period: float = 1.0) -> Callable[[float, Vec, Vec], Vec]:
    """τ(t, q, q̇) = G(q) + diag(M(q_ref)) · 1 rad/s² · sin(2π t/period + φ_i), a smooth bounded input [N m]."""
    nv = dyn.model.nv
    amplitude = np.diag(dyn.mass(q_ref)) * 1.0  # (nv,)
    phase = np.linspace(0.0, np.pi, nv, endpoint=False)

    def torque(t: float, q: Vec, v: Vec) -> Vec:
        return dyn.gravity(q) + amplitude * np.sin(2 * np.pi * t / period + phase)

    return torque


def simulate_energy(
    dyn: Dynamics,
    q0: Vec,
    v0: Vec,
    torque: Callable[[float, Vec, Vec], Vec],
    duration: float = 1.0,
    dt: float = 1e-3,
) -> EnergyRun:
    """Integrate q̈ = forward(q, q̇, τ) and Ẇ = q̇ᵀτ with classical RK4 (positions by ``pin.integrate``).

    Args:
        dyn: the dynamics.
        q0: initial configuration, shape (nq,).
        v0: initial velocity [rad/s], shape (nv,).
        torque: τ(t, q, q̇) [N m], shape (nv,).
        duration: simulated time [s].
        dt: step [s].

    Returns:
        the run; it stops early (last values non-finite) if the state stops being finite.
    """

    def deriv(t: float, q: Vec, v: Vec) -> tuple[Vec, Vec, float, float]:
        tau = torque(t, q, v)
        power = float(v @ tau)
        return v, dyn.forward(q, v, tau), power, abs(power)

    steps = round(duration / dt)
    q, v, w, w_abs = np.array(q0, dtype=float), np.array(v0, dtype=float), 0.0, 0.0
    ts, es, ws, was = [0.0], [dyn.kinetic(q, v) + dyn.potential(q)], [0.0], [0.0]
    with np.errstate(all="ignore"):
        for k in range(steps):
            t = k * dt
            k1 = deriv(t, q, v)
            k2 = deriv(t + dt / 2, dyn.integrate(q, dt / 2 * k1[0]), v + dt / 2 * k1[1])
            k3 = deriv(t + dt / 2, dyn.integrate(q, dt / 2 * k2[0]), v + dt / 2 * k2[1])
            k4 = deriv(t + dt, dyn.integrate(q, dt * k3[0]), v + dt * k3[1])
            q = dyn.integrate(q, dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]))
            v = v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            w += dt / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            w_abs += dt / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
            ts.append(t + dt)
            es.append(dyn.kinetic(q, v) + dyn.potential(q))
            ws.append(w)
            was.append(w_abs)
            if not (np.all(np.isfinite(v)) and np.isfinite(es[-1])):
                break
    return EnergyRun(np.array(ts), np.array(es), np.array(ws), np.array(was))
