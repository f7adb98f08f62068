r"""Closed-loop simulation: the plant of eq. (1) (Pinocchio ABA, fixed-step RK4) under a controller.

The plant integrates eq. (1),

.. math::

    \ddot q = \mathrm{ABA}(q, \dot q, \tau_a - F(\dot q) - \tau_d)
            = M(q)^{-1} (\tau_a - C(q, \dot q)\dot q - F(\dot q) - G(q) - \tau_d)

(:class:`~ctc.plant.plant.Plant`: friction, disturbance, torque limit and actuator lag τ_a; a
:class:`~ctc.robot.Robot` alone is the plant with its URDF friction and nothing else) with the
classical fixed-step Runge–Kutta scheme (``pin.integrate`` for positions, so continuous joints
work; steps cut into sub-steps where dry friction is stiff). Two control modes:

- **continuous** (default): the controller is evaluated at each of the four RK4
  stages, the ideal of eq. (5);
- **sampled**: the controller runs every control period (an integer multiple
  ``m`` of the step) and its torque is held in between (zero-order hold), as a
  digital controller does.

The desired motion is evaluated up front on the half-step grid
``t_j = j·dt/2, j = 0..2N`` (RK4's stage times), so the Python loop and the
compiled kernel see the very same numbers.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.assembly import DEFAULT_DT, DEFAULT_MAX_SPEED, Assembly, Settings, assemble
from ctc.controller import PAPER_KD, PAPER_KP, ComputedTorque, Controller
from ctc.engines import python_loop
from ctc.engines.contract import Divergence, LoopInput, LoopOutput, ProgressFn
from ctc.error_dynamics import error_bound
from ctc.exceptions import SimulationDiverged
from ctc.gains import Gains
from ctc.names import EngineName
from ctc.plant.friction import friction_of_model
from ctc.plant.plant import Plant
from ctc.plant.sensor import Sensor
from ctc.record.info import RunInfo
from ctc.record.result import SimulationResult
from ctc.robot import Robot
from ctc.trajectories import Trajectory, paper_trajectory, velocity_coordinate_limits

__all__ = ["DEFAULT_DT", "DEFAULT_MAX_SPEED", "ProgressFn", "record_error_bound", "run_assembly", "simulate"]


def limit_usage(robot: Robot, result: SimulationResult, near: float = 0.9) -> dict:
    """How close a run came to the robot's limits, per joint (None where the URDF gives none).

    Returns:
        dict with "max_speed_fraction" (max |q̇| / speed limit), "max_effort_fraction"
        (max |τ| / effort limit), "position_range_fraction" (how far into the range from its
        middle the motion went: 1 = at a limit), each a list of nv entries, and "approached":
        True when any fraction exceeds ``near``. Torques are not saturated: a fraction above
        1 means the commanded torque exceeds the URDF's effort limit.
    """

    def fractions(values: np.ndarray, limits: np.ndarray) -> list[float | None]:
        return [float(x / lim) if np.isfinite(lim) else None for x, lim in zip(values, limits, strict=True)]

    stats = result.stats
    if (stats.steps if stats is not None else len(result.t)) == 0:
        return {"approached": False}
    peak_v = stats.v_max if stats is not None else np.max(np.abs(result.v), axis=0)
    speed = fractions(peak_v, robot.velocity_limits())
    effort = fractions(result.max_abs_torque(), robot.effort_limits())
    lower, upper = velocity_coordinate_limits(robot)
    position: list[float | None] = [None] * robot.nv
    if not robot.has_continuous_joints:
        mid, half = (upper + lower) / 2, (upper - lower) / 2
        if stats is not None:  # max |q - mid| from q's range over every step
            reach = np.maximum(np.abs(stats.q_max - mid), np.abs(stats.q_min - mid))
        else:
            reach = np.max(np.abs(result.q - mid), axis=0)
        position = fractions(reach, half)
    every = [x for x in (*speed, *effort, *position) if x is not None]
    return {
        "max_speed_fraction": speed,
        "max_effort_fraction": effort,
        "position_range_fraction": position,
        "approached": bool(every and max(every) > near),
    }


def limit_exceedances(robot: Robot, result: SimulationResult, plant: Plant) -> list[str]:
    """One line per joint whose applied torque or speed went past its URDF limit, with the peak ratio.

    Where the plant enforces a torque limit the applied torque cannot exceed it: the line gives the
    share of steps the limit clamped instead.
    """
    if len(result.t) == 0:
        return []
    unit = {True: ("N", "m/s"), False: ("N m", "rad/s")}
    lines = []
    effort, speed = robot.effort_limits(), robot.velocity_limits()
    peak_tau = result.max_abs_torque()
    peak_v = result.stats.v_max if result.stats is not None else np.max(np.abs(result.v), axis=0)
    shares = result.info.saturated_share
    for i, name in enumerate(robot.dof_names):
        prismatic = robot.is_prismatic(i)
        torque_unit, speed_unit = unit[prismatic]
        if plant.torque_limit is not None and shares is not None and shares[i] > 0:
            lines.append(
                f"joint {name!r}: the torque limit {plant.torque_limit[i]:.4g} {torque_unit} clamped the command on "
                f"{100 * shares[i]:.1f} % of the steps"
            )
        elif np.isfinite(effort[i]) and peak_tau[i] > effort[i]:
            lines.append(
                f"joint {name!r}: the applied torque reached {peak_tau[i]:.4g} {torque_unit}, "
                f"{peak_tau[i] / effort[i]:.2f}× its URDF effort limit {effort[i]:.4g} {torque_unit} (not enforced: "
                'plant.torque_limit = "urdf" clamps it)'
            )
        if np.isfinite(speed[i]) and peak_v[i] > speed[i]:
            lines.append(
                f"joint {name!r}: the speed reached {peak_v[i]:.4g} {speed_unit}, {peak_v[i] / speed[i]:.2f}× its URDF "
                f"velocity limit {speed[i]:.4g} {speed_unit}"
            )
    return lines


def default_controller(robot: Robot, smoothing: float | None = None) -> ComputedTorque:
    """Computed torque with the paper's gains K_p = 40, K_d = 12.6 on every joint, on a copy of the model.

    ``smoothing``: the ε [rad/s] of the model's dry friction it compensates (default 1e-3).
    """
    friction = None if smoothing is None else friction_of_model(robot.model, smoothing)
    return ComputedTorque(robot, Gains.from_values(PAPER_KP, PAPER_KD, robot.nv), friction=friction)


def default_trajectory(robot: Robot) -> Trajectory:
    """The paper's motion for the two-link arm, a seeded reach inside the limits for other robots."""
    if robot.is_paper_arm:
        return paper_trajectory()
    from ctc.trajectories import random_reach

    return random_reach(robot)


def tracking_errors(
    robot: Robot, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Tracking errors e = q_des ⊖ q [rad] and ė = q̇_des − q̇ [rad/s] row by row, shapes (N, nv)."""
    if robot.has_continuous_joints:
        e = np.array([pin.difference(robot.model, qa, qb) for qa, qb in zip(q, q_des, strict=True)])
        e = e.reshape(len(q), robot.nv)
    else:
        e = q_des - q
    return e, v_des - v


def simulate(
    robot: Robot | Plant,
    controller: Controller | None = None,
    trajectory: Trajectory | None = None,
    *,
    duration: float = 10.0,
    dt: float = DEFAULT_DT,
    control_period: float | None = None,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    initial_error: float | None = None,
    max_speed: float = DEFAULT_MAX_SPEED,
    allow_limits: bool = False,
    engine: EngineName = "auto",
    progress: ProgressFn | None = None,
    sensor: Sensor | None = None,
    delay_periods: int = 0,
    record_every: int = 1,
) -> SimulationResult:
    """Simulate the closed loop of ``robot`` (the plant) under ``controller``.

    Args:
        robot: the plant: a :class:`~ctc.plant.plant.Plant` (friction, payloads, disturbance,
            limits, lag: see :func:`ctc.plant.plant.build_plant`), or a robot (its URDF friction only).
        controller: default computed torque with the paper's gains on a copy of the nominal model.
        trajectory: the desired motion (in joint coordinates, nv of them); default the
            paper's motion for the two-link arm, a seeded reach for other robots.
        duration: simulated time [s], a whole number of steps.
        dt: RK4 step [s] (default 1 ms).
        control_period: None for continuous control; else the sampling period [s] of a
            zero-order-hold controller, a whole multiple of dt.
        q0: initial configuration (nq,), default q_des(0).
        v0: initial velocity [rad/s] (nv,), default q̇_des(0).
        initial_error: offset δ [rad] added to q0 on every joint (e(0) = −δ).
        max_speed: |q̇| [rad/s] beyond which the run counts as diverged.
        allow_limits: run a desired motion that leaves the joint limits (the violations
            are recorded in ``result.info["limit_warnings"]``) instead of refusing it.
        engine: "python" (the reference loop, any controller), "kernel" (the compiled
            loop, built-in controllers only; same record to round-off), "generated" (the
            kernel on the model's dynamics generated as C and compiled once per model,
            :mod:`ctc.engines.dynamics_writer`: revolute, continuous and prismatic joints) or "auto"
            (generated when the models' dynamics can be generated and compiled, else the kernel,
            else Python: see :func:`ctc.engines.kernel.engine_choice`). ``info["engine"]`` says
            which ran; ``info["engine_note"]`` why "auto" did not take generated dynamics (or None).
        progress: called as progress(k, N) while running.
        sensor: what the controller measures (None: the true state).
        delay_periods: sampled control: the command of period p is applied from period p + d (the
            first command is applied until then).
        record_every: record the steps k = 0, r, 2r, ... ≤ N only (r ≥ 1: a long run's record in 1/r of the
            memory); ``result.stats`` and the summary's figures still cover every step.

    Returns:
        the record; ``status`` is "completed", or "interrupted" after Ctrl-C (the rows so far).

    Raises:
        InvalidSimulation: bad step, duration, control period or initial state.
        InvalidTrajectory: a desired motion that is not finite or leaves the joint limits.
        SimulationDiverged: the state or torque became non-finite or too fast; the error
            carries the partial record in ``.result``.
    """
    plant = robot if isinstance(robot, Plant) else Plant.of(robot)
    controller = controller or default_controller(plant.nominal, plant.friction.smoothing)
    trajectory = (trajectory or default_trajectory(plant.nominal)).for_robot(plant.nominal)  # columns, timing
    settings = Settings(
        duration=duration, dt=dt, control_period=control_period, q0=q0, v0=v0, initial_error=initial_error,
        allow_limits=allow_limits, engine=engine, max_speed=max_speed, delay_periods=delay_periods,
        record_every=record_every,
    )  # fmt: skip
    return run_assembly(assemble(plant, controller, trajectory, settings, sensor=sensor), progress)


def run_assembly(asm: Assembly, progress: ProgressFn | None = None) -> SimulationResult:
    """Run an assembled run on its engine; the record with its :class:`~ctc.record.info.RunInfo`.

    Raises:
        SimulationDiverged: the state or torque became non-finite or too fast (the partial record in ``.result``).
    """
    inp, plant = asm.inp, asm.plant
    run_loop = python_loop.run_loop
    if asm.engine in ("kernel", "generated"):
        from ctc.engines import kernel  # the extension loads when a run needs it, not at import ctc

        run_loop = kernel.run_loop
    start = time.perf_counter()
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging run overflows: caught as "diverged"
        out = run_loop(inp, progress)
    wall = time.perf_counter() - start
    controller = inp.controller
    result = _record(plant.robot, inp, out)
    described: dict[str, Any] = controller.describe() if isinstance(controller, Controller) else {}
    sensor = asm.sensor
    info = RunInfo(
        robot=plant.robot.name,
        robot_source=plant.robot.source,
        controller=getattr(controller, "kind", "") or type(controller).__name__,
        kp=described.get("kp"),
        kd=described.get("kd"),
        controller_terms=described.get("terms"),
        dt_s=inp.dt,
        duration_s=asm.duration,
        steps_planned=inp.n_steps,
        control_mode=inp.control,
        control_period_s=inp.hold * inp.dt if inp.hold else None,
        delay_periods=inp.delay,
        record_every=inp.record_every,
        engine=asm.engine,
        engine_note=asm.engine_note,
        wall_time_s=wall,
        loop_s=out.loop_s,
        substeps=asm.substeps,
        plant=plant.describe(),
        sensor=None if sensor is None or sensor.is_exact else sensor.to_dict(),
        limit_warnings=tuple(inp.grid.warnings),
        saturated_share=_saturated_share(out, plant),
        error_bound_rad=record_error_bound(getattr(controller, "gains", None), result, sampled=inp.hold > 0),
    )
    result.info = info
    result.info = info.replace(
        limits=limit_usage(plant.robot, result), limit_exceedances=tuple(limit_exceedances(plant.robot, result, plant))
    )
    if inp.grid.task is not None:  # a task-space run: the frame's motion, its errors, where the damping acted
        from ctc.controller.task_record import task_record

        task_record(result, controller, inp)
    if out.divergence is not None:
        raise _diverged(inp, out.divergence, result)
    return result


def _diverged(inp: LoopInput, failed: Divergence, result: SimulationResult) -> SimulationDiverged:
    """The error of a diverged run: when (step, time), what broke where (the failing row's message), the record."""
    step, t_bad = failed.step, failed.step * inp.dt
    kept = f"the record up to t = {result.t[-1]:.4g} s is kept" if len(result.t) else "nothing was recorded"
    return SimulationDiverged(
        f"the run diverged at t = {t_bad:.4g} s (step {step} of {inp.n_steps}): {failed.message}; {kept}",
        time=t_bad,
        step=step,
        result=result,
        joint=failed.joint,
    )


def _saturated_share(out: LoopOutput, plant: Plant) -> list[float] | None:
    """Per joint, the share of the steps whose applied command the torque limit clamped (None without a limit)."""
    steps = out.stats.steps if out.stats is not None else out.rows
    if plant.torque_limit is None or out.saturated is None or steps == 0:
        return None
    return (out.saturated / steps).tolist()


def record_error_bound(gains: object, result: SimulationResult, sampled: bool) -> list[float] | None:
    """The bound of max |e| from the unmodelled acceleration (:func:`ctc.error_dynamics.error_bound`), or None.

    None under sampled control: between two samples the held torque leaves an acceleration error that the
    record's rows (taken at the samples) do not see, so the supremum over them bounds nothing; None too for
    a controller without diagonal PD gains of ζ >= 1 or an empty record. ``ctc.simulate``'s
    ``info.error_bound_rad`` and a sweep's ``error_bound_rad`` column are this.
    """
    if sampled or result.a is None or not isinstance(gains, Gains) or len(result.t) == 0:
        return None
    if gains.kp.shape[0] != result.e.shape[1]:  # a task-space law's gains act on its axes, not on the joints
        return None
    rows = len(result.t)
    with np.errstate(over="ignore", invalid="ignore"):
        bound = error_bound(result.e, result.e_dot, result.a_des, result.a[:rows], gains.kp, gains.kd, result.t)
    return None if bound is None else bound.tolist()


def _record(robot: Robot, inp: LoopInput, out: LoopOutput) -> SimulationResult:
    """The result of a run: the loop's record (its e and e_dot) with the desired samples of its rows."""
    grid = inp.grid
    rows = grid.at_steps(inp.record_every)  # views of the grid's rows of the recorded steps
    return SimulationResult(
        t=grid.t[rows][: out.rows],
        q=out.q,
        v=out.v,
        q_des=grid.q[rows][: out.rows],
        v_des=grid.v[rows][: out.rows],
        a_des=grid.a[rows][: out.rows],
        tau=out.tau,
        e=out.e,
        e_dot=out.e_dot,
        q_names=robot.config_names,
        v_names=robot.dof_names,
        status=out.status,
        a=out.extras.get("a"),
        tau_cmd=out.extras.get("tau_cmd"),
        q_meas=out.extras.get("q_meas"),
        v_meas=out.extras.get("v_meas"),
        q_units=["1" if u == "" else u for u in robot.config_units()],
        prismatic=[robot.is_prismatic(i) for i in range(robot.nv)],
        phi=out.extras.get("phi"),
        stats=out.stats,
    )
