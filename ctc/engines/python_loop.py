r"""The closed loops behind :func:`ctc.simulation.simulate`: the Python reference and the compiled kernel.

Both integrate the plant with classical RK4 (``pin.aba`` for the accelerations,
``pin.integrate`` for the positions) under a controller that runs at every RK4
stage (continuous control) or every ``hold`` steps with its torque held in between
(sampled control), over the desired motion evaluated up front on the half-step grid.
:func:`run_python` is the oracle, plain and general (any :class:`~ctc.controller.Controller`);
:func:`run_kernel` runs the built-in controllers in ``ctc.engines._kernel`` and gives the same
record to round-off. Both stop at the first unhealthy state (non-finite, or
|q̇| > ``max_speed``) and return the rows recorded so far.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ctc.controller import Controller
from ctc.robot import Robot

#: A run whose speed exceeds this [rad/s] (or becomes non-finite) has diverged.
DEFAULT_MAX_SPEED = 1e3

ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True)
class DesiredGrid:
    """The desired motion on the half-step grid t_j = j·dt/2, j = 0..2N.

    Attributes:
        t: times [s], shape (2N+1,).
        q: desired configurations, shape (2N+1, nq).
        v: desired velocities [rad/s], shape (2N+1, nv).
        a: desired accelerations [rad/s²], shape (2N+1, nv).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    warnings: tuple[str, ...] = ()


def _empty_record(robot: Robot, rows: int) -> dict[str, np.ndarray]:
    nq, nv = robot.nq, robot.nv
    return {
        "q": np.full((rows, nq), np.nan),
        "v": np.full((rows, nv), np.nan),
        "tau": np.full((rows, nv), np.nan),
    }


def _healthy(q: np.ndarray, v: np.ndarray, tau: np.ndarray, max_speed: float) -> bool:
    return bool(np.all(np.isfinite(q)) and np.all(np.isfinite(tau)) and np.all(np.abs(v) <= max_speed))


def divergence_cause(
    robot: Robot, q: np.ndarray, v: np.ndarray, tau: np.ndarray, max_speed: float
) -> tuple[str, str | None]:
    """What broke in an unhealthy state, by quantity and joint, and the first joint named.

    Args:
        robot: the plant (for the joint names).
        q: the configuration, shape (nq,).
        v: the velocity [rad/s], shape (nv,).
        tau: the torque [N m], shape (nv,).
        max_speed: the divergence bound on |v| [rad/s].

    Returns:
        (text such as "|v| > 1000 rad/s at joint2 (1861 rad/s); tau not finite at joint1", first joint),
        ("", None) when the state is healthy.
    """
    parts, first = [], []
    for what, values, names in (("q", q, robot.config_names), ("v", v, robot.dof_names), ("tau", tau, robot.dof_names)):
        bad = [names[i] for i in np.flatnonzero(~np.isfinite(values))]
        if bad:
            parts.append(f"{what} not finite at {', '.join(bad)}")
            first += bad[:1]
    fast = np.flatnonzero(np.isfinite(v) & (np.abs(v) > max_speed))
    if fast.size:
        at = ", ".join(f"{robot.dof_names[i]} ({abs(v[i]):.4g} rad/s)" for i in fast)
        parts.append(f"|v| > {max_speed:g} rad/s at {at}")
        first.append(robot.dof_names[fast[0]])
    return "; ".join(parts), (first[0] if first else None)


def run_python(
    plant: Robot,
    controller: Controller,
    grid: DesiredGrid,
    q0: np.ndarray,
    v0: np.ndarray,
    dt: float,
    n: int,
    hold: int,
    *,
    max_speed: float = DEFAULT_MAX_SPEED,
    progress: ProgressFn | None = None,
) -> tuple[dict[str, np.ndarray], int, str]:
    """The reference closed loop in plain Python (the oracle of the compiled kernel).

    Args:
        plant: the simulated robot (its model integrates the motion).
        controller: any :class:`~ctc.controller.Controller` (its own model).
        grid: the desired motion on the half-step grid.
        q0: initial configuration, shape (nq,).
        v0: initial velocity [rad/s], shape (nv,).
        dt: step [s].
        n: number of steps N.
        hold: steps per control period (0: continuous control).
        max_speed: divergence bound on |q̇| [rad/s].
        progress: called as progress(k, N) now and then.

    Returns:
        (record with "q" (N+1, nq), "v", "tau" (N+1, nv); rows filled; status), where
        status is "completed", "diverged" (rows = last healthy row + 1; row ``rows`` holds the
        unhealthy state) or "interrupted".
    """
    model, data = plant.model, plant.data()
    aba, integrate, torque = pin.aba, pin.integrate, controller.torque
    qd, vd, ad = grid.q, grid.v, grid.a
    rec = _empty_record(plant, n + 1)
    h2, h6 = dt / 2, dt / 6
    q, v = q0, v0
    tau = torque(q, v, qd[0], vd[0], ad[0])
    every = max(n // 100, 1)
    rows = 0
    try:
        for k in range(n):
            j = 2 * k
            if not hold:
                tau = torque(q, v, qd[j], vd[j], ad[j]) if k else tau
            elif k % hold == 0 and k:
                tau = torque(q, v, qd[j], vd[j], ad[j])
            if not _healthy(q, v, tau, max_speed):
                rec["q"][k], rec["v"][k], rec["tau"][k] = q, v, tau  # the bad state, past the rows
                return rec, k, "diverged"
            rec["q"][k], rec["v"][k], rec["tau"][k] = q, v, tau
            rows = k + 1
            a1 = aba(model, data, q, v, tau)
            q2, v2 = integrate(model, q, h2 * v), v + h2 * a1
            a2 = aba(model, data, q2, v2, tau if hold else torque(q2, v2, qd[j + 1], vd[j + 1], ad[j + 1]))
            q3, v3 = integrate(model, q, h2 * v2), v + h2 * a2
            a3 = aba(model, data, q3, v3, tau if hold else torque(q3, v3, qd[j + 1], vd[j + 1], ad[j + 1]))
            q4, v4 = integrate(model, q, dt * v3), v + dt * a3
            a4 = aba(model, data, q4, v4, tau if hold else torque(q4, v4, qd[j + 2], vd[j + 2], ad[j + 2]))
            q = integrate(model, q, h6 * (v + 2 * v2 + 2 * v3 + v4))
            v = v + h6 * (a1 + 2 * a2 + 2 * a3 + a4)
            if progress is not None and k % every == 0:
                progress(k, n)
    except KeyboardInterrupt:
        return rec, rows, "interrupted"
    if not hold or n % hold == 0:
        tau = torque(q, v, qd[2 * n], vd[2 * n], ad[2 * n])
    if not _healthy(q, v, tau, max_speed):
        rec["q"][n], rec["v"][n], rec["tau"][n] = q, v, tau  # the bad state, past the rows
        return rec, n, "diverged"
    rec["q"][n], rec["v"][n], rec["tau"][n] = q, v, tau
    if progress is not None:
        progress(n, n)
    return rec, n + 1, "completed"


#: Steps per kernel call: the kernel runs in chunks so a long run shows progress and stops on Ctrl-C.
KERNEL_CHUNK_STEPS = 20_000


def kernel_reason(controller: Controller) -> str | None:
    """Why the compiled kernel cannot run this controller (None when it can)."""
    from ctc.controller import CONTROLLERS, is_builtin
    from ctc.engines import kernel

    if not is_builtin(controller):
        return (
            f"the kernel runs the built-in controllers only ({', '.join(CONTROLLERS)}), not {type(controller).__name__}"
        )
    return kernel.unavailable_reason()


def run_kernel(
    plant: Robot,
    controller: Controller,
    grid: DesiredGrid,
    q0: np.ndarray,
    v0: np.ndarray,
    dt: float,
    n: int,
    hold: int,
    *,
    max_speed: float = DEFAULT_MAX_SPEED,
    progress: ProgressFn | None = None,
) -> tuple[dict[str, np.ndarray], int, str]:
    """The same closed loop as :func:`run_python`, in the compiled kernel (``ctc.engines.kernel``).

    The run is cut into chunks of whole control periods (about ``KERNEL_CHUNK_STEPS``
    steps each), each starting from the last state of the previous one: the record is
    the same as one call's, and between chunks progress is reported and Ctrl-C honoured.
    Arguments and return value as :func:`run_python`.
    """
    from ctc.engines import kernel

    period = max(hold, 1)
    chunk = period * max(1, round(KERNEL_CHUNK_STEPS / period))
    rec = _empty_record(plant, n + 1)
    m0 = getattr(controller, "m0", None)
    gains, mode = controller.gains, "sampled" if hold else "continuous"
    k0, rows, q, v = 0, 0, q0, v0
    try:
        while True:
            steps = min(chunk, n - k0)
            window = slice(2 * k0, 2 * (k0 + steps) + 1)
            case = kernel.KernelCase(
                controller.kind, gains.kp, gains.kd, dt, steps, q, v,
                grid.q[window], grid.v[window], grid.a[window],
                m0=m0, control=mode, hold=period, v_bound=max_speed,
            )  # fmt: skip
            res = kernel.run(plant.model, case, controller_model=controller.robot.model)
            got = res.n_valid
            rec["q"][k0 : k0 + got], rec["v"][k0 : k0 + got], rec["tau"][k0 : k0 + got] = res.q, res.v, res.tau
            rows = k0 + got
            if res.diverged:
                _replay_failure(plant, controller, grid, rec, rows, q0, v0, dt, hold, max_speed)
                return rec, rows, "diverged"
            k0 += steps
            if progress is not None:
                progress(k0, n)
            if k0 >= n:
                return rec, n + 1, "completed"
            q, v = res.q[-1], res.v[-1]
    except KeyboardInterrupt:
        return rec, rows, "interrupted"


def _replay_failure(plant, controller, grid, rec, rows, q0, v0, dt, hold, max_speed) -> None:
    """Put the kernel's unhealthy state into row ``rows`` (for the error message), replaying in Python.

    The replay starts at the last control period's first row, where the controller runs
    afresh, so it repeats the kernel's arithmetic and stops at the same step.
    """
    r0 = 0 if rows == 0 else ((rows - 1) // hold * hold if hold else rows - 1)
    q, v = (q0, v0) if rows == 0 else (rec["q"][r0], rec["v"][r0])
    steps = max(rows - r0, 1)
    window = slice(2 * r0, 2 * (r0 + steps) + 1)
    sub = DesiredGrid(t=grid.t[window], q=grid.q[window], v=grid.v[window], a=grid.a[window])
    replay, got, status = run_python(plant, controller, sub, q, v, dt, steps, hold, max_speed=max_speed)
    if status == "diverged" and r0 + got == rows:
        for name in ("q", "v", "tau"):
            rec[name][rows] = replay[name][got]
