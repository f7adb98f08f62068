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

import dataclasses
import math
import time
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.controller import PAPER_KD, PAPER_KP, ComputedTorque, Controller
from ctc.engines import python_loop
from ctc.engines.contract import (
    DesiredGrid,
    Divergence,
    LoopInput,
    LoopOutput,
    PlantTerms,
    ProgressFn,
    SensorTerms,
    adaptation_of,
)
from ctc.error_dynamics import error_bound
from ctc.exceptions import InvalidSimulation, InvalidTrajectory, SimulationDiverged
from ctc.gains import Gains
from ctc.names import EngineName, RecordExtra
from ctc.plant.friction import Friction, friction_of_model
from ctc.plant.plant import Plant
from ctc.plant.sensor import Sensor
from ctc.record.result import SimulationResult
from ctc.robot import Robot
from ctc.trajectories import Trajectory, limit_violations, paper_trajectory, velocity_coordinate_limits

__all__ = ["DEFAULT_DT", "DEFAULT_MAX_SPEED", "simulate"]

#: Default integration step [s] (the paper's run: 10 s at 1 ms).
DEFAULT_DT = 1e-3

#: A run whose speed exceeds this [rad/s] (or becomes non-finite) has diverged.
DEFAULT_MAX_SPEED = 1e3


def steps_for(duration: float, dt: float) -> int:
    """Number of steps N = duration / dt, which must be a whole number (to 1e-9).

    Raises:
        InvalidSimulation: non-finite or non-positive values, or duration not a multiple of dt.
    """
    for name, value in (("duration", duration), ("dt", dt)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise InvalidSimulation(f"{name}: expected a finite positive number of seconds, got {value!r}")
    n = round(duration / dt)
    if n < 1 or abs(n * dt - duration) > 1e-9 * max(1.0, duration):
        raise InvalidSimulation(f"duration {duration} s is not a whole number of steps of dt = {dt} s")
    return n


def hold_steps(control_period: float | None, dt: float) -> int:
    """Steps per control period m (0 for continuous control).

    Raises:
        InvalidSimulation: a period that is not finite, positive and a whole multiple of dt.
    """
    if control_period is None:
        return 0
    if not (isinstance(control_period, (int, float)) and math.isfinite(control_period) and control_period > 0):
        raise InvalidSimulation(f"control_period: expected a finite positive number of seconds, got {control_period!r}")
    m = round(control_period / dt)
    if m < 1 or abs(m * dt - control_period) > 1e-9 * control_period:
        raise InvalidSimulation(
            f"control_period {control_period} s is not a whole multiple of the step dt = {dt} s "
            f"(nearest: {max(m, 1) * dt:g} s)"
        )
    return m


def to_configuration(robot: Robot, x: np.ndarray) -> np.ndarray:
    """Map trajectory coordinates (joint angles, shape (N, nv)) to configurations (N, nq).

    For revolute and prismatic joints the two coincide; a continuous joint's angle θ
    becomes (cos θ, sin θ) through ``pin.integrate(model, neutral, x)``.
    """
    if not robot.has_continuous_joints:
        return x
    neutral = pin.neutral(robot.model)
    return np.array([pin.integrate(robot.model, neutral, row) for row in x])


def half_step_times(n: int, dt: float) -> np.ndarray:
    """RK4's stage times t_j = j·dt/2, j = 0..2N [s], shape (2N+1,)."""
    return np.arange(2 * n + 1) * (dt / 2)


def desired_grid(
    robot: Robot, trajectory: Trajectory, dt: float, n: int, allow_limits: bool = False, half_steps: bool = True
) -> DesiredGrid:
    """Evaluate the trajectory at RK4's stage times t_j = j·dt/2, j = 0..2N (or the steps t_k = k·dt), and check it.

    ``half_steps`` False samples the steps alone (N+1 rows): what sampled control reads.

    Raises:
        InvalidSimulation: the trajectory has the wrong number of joints.
        InvalidTrajectory: non-finite values, or a motion outside the joint position or
            speed limits (unless ``allow_limits``; the messages are then warnings).
    """
    if trajectory.n != robot.nv:
        raise InvalidSimulation(f"trajectory has {trajectory.n} joints, robot {robot.name!r} has nv = {robot.nv}")
    t = half_step_times(n, dt) if half_steps else np.arange(n + 1) * dt
    s = trajectory.sample(t)
    for name in ("q", "v", "a"):
        if not np.all(np.isfinite(getattr(s, name))):
            raise InvalidTrajectory(f"desired {name} is not finite over [0, {t[-1]:g}] s")
    problems = limit_violations(s, *velocity_coordinate_limits(robot), robot.velocity_limits(), robot.dof_names)
    if problems and not allow_limits:
        raise InvalidTrajectory(
            f"the desired motion leaves the limits of {robot.name!r}: "
            + "; ".join(problems)
            + " (allow it with allow_limits=True, --allow-limits on the command line)"
        )
    return DesiredGrid(t, to_configuration(robot, s.q), s.v, s.a, tuple(problems), half_steps)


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
    shares = result.info.get("saturated_share")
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


def model_copy(robot: Robot) -> Robot:
    """The robot on its own copy of the Pinocchio model: the controller's, apart from the plant's."""
    return dataclasses.replace(robot, model=robot.model.copy())


def default_controller(robot: Robot, smoothing: float | None = None) -> ComputedTorque:
    """Computed torque with the paper's gains K_p = 40, K_d = 12.6 on every joint, on a copy of the model.

    ``smoothing``: the ε [rad/s] of the model's dry friction it compensates (default 1e-3).
    """
    friction = None if smoothing is None else friction_of_model(robot.model, smoothing)
    return ComputedTorque(model_copy(robot), Gains.from_values(PAPER_KP, PAPER_KD, robot.nv), friction=friction)


def default_trajectory(robot: Robot) -> Trajectory:
    """The paper's motion for the two-link arm, a seeded reach inside the limits for other robots."""
    if robot.is_paper_arm:
        return paper_trajectory()
    from ctc.trajectories import random_reach

    return random_reach(robot)


def initial_state(
    robot: Robot,
    grid: DesiredGrid,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    initial_error: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The start (q0, v0): on the trajectory by default, offset by ``initial_error`` [rad] on every joint.

    With an offset δ, q(0) = q_des(0) ⊕ δ·1, so e(0) = −δ·1 and ė(0) = 0.
    """
    q = grid.q[0].copy() if q0 is None else np.asarray(q0, dtype=float).copy()
    v = grid.v[0].copy() if v0 is None else np.asarray(v0, dtype=float).copy()
    if q.shape != (robot.nq,) or v.shape != (robot.nv,):
        raise InvalidSimulation(f"initial state: expected q0 ({robot.nq},), v0 ({robot.nv},), got {q.shape}, {v.shape}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise InvalidSimulation("initial state is not finite")
    if initial_error:
        if not math.isfinite(initial_error):
            raise InvalidSimulation(f"initial_error: expected a finite number of radians, got {initial_error!r}")
        q = pin.integrate(robot.model, q, np.full(robot.nv, float(initial_error)))
    return q, v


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
    n = steps_for(duration, dt)
    hold = hold_steps(control_period, dt)
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise InvalidSimulation(f"record_every: expected a whole number of steps >= 1, got {record_every!r}")
    if hold > n:
        raise InvalidSimulation(
            f"control_period {control_period:g} s is longer than the run ({duration:g} s): the controller would "
            "run once; give a period of at most the duration"
        )
    plant = robot if isinstance(robot, Plant) else Plant.of(robot)
    robot = plant.robot
    controller = controller or default_controller(plant.nominal, plant.friction.smoothing)
    trajectory = trajectory or default_trajectory(plant.nominal)
    grid = desired_grid(robot, trajectory, dt, n, allow_limits, half_steps=not hold)  # sampled: the steps alone
    q_start, v_start = initial_state(robot, grid, q0, v0, initial_error)
    from ctc.engines.kernel import engine_choice  # the extension loads when a run needs it, not at import ctc

    engine_used, engine_note = engine_choice(engine, controller, robot.model)
    sensor_terms = sensor_terms_of(sensor, robot, n, hold, dt)
    terms, substeps = plant_terms(plant, grid, n, q_start, dt, cancelled_friction(controller, hold, sensor_terms))
    delay = checked_delay(delay_periods, hold)
    extras = record_extras(controller, terms, sensor_terms, delay)
    inp = LoopInput(
        robot.model, controller, grid, q_start, v_start, dt, n, hold, v_bound=max_speed,
        terms=terms, sensor=sensor_terms, delay=delay, extras=extras, record_every=record_every,
        generated=engine_used == "generated",
    )  # fmt: skip
    run_loop = python_loop.run_loop
    if engine_used in ("kernel", "generated"):
        from ctc.engines import kernel  # the extension loads when a run needs it, not at import ctc

        run_loop = kernel.run_loop
    start = time.perf_counter()
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging run overflows: caught as "diverged"
        out = run_loop(inp, progress)
    wall = time.perf_counter() - start
    result = _assemble(robot, controller, inp, out)
    result.info.update(
        wall_time_s=wall,
        loop_s=out.loop_s,
        record_every=record_every,
        engine=engine_used,
        engine_note=engine_note,
        duration_s=duration,
        limit_warnings=list(grid.warnings),
        limits=limit_usage(robot, result),
        plant=plant.describe(),
        sensor=None if sensor is None or sensor.is_exact else sensor.to_dict(),
        delay_periods=delay,
        substeps=substeps,
        saturated_share=_saturated_share(out, plant),
        controller_terms=controller.describe().get("terms"),
        error_bound_rad=_bound(controller, result),
    )
    result.info["limit_exceedances"] = limit_exceedances(robot, result, plant)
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


def plant_terms(
    plant: Plant, grid: DesiredGrid, n: int, q0: np.ndarray, dt: float, cancelled: Friction | None = None
) -> tuple[PlantTerms | None, dict]:
    """The plant's terms on the half-step grid of N steps (None for the rigid body alone) and its sub-steps.

    The sub-steps follow from M's smallest eigenvalue along the desired motion (50 samples and q0)
    and from the friction not ``cancelled`` by the controller (see :meth:`Plant.substeps`).
    """
    if plant.is_rigid:
        return None, {"every_step": 1, "near_stick": 1}
    samples = np.vstack([q0, grid.q[:: max(1, len(grid.q) // 50)]])
    every, stiff, lam = plant.substeps(samples, dt, cancelled)
    terms = PlantTerms(
        plant.friction,
        plant.disturbance_on(half_step_times(n, dt)),
        plant.torque_limit,
        plant.actuator_time_constant,
        every,
        stiff,
    )
    return terms, {"every_step": every, "near_stick": stiff, "stiffness_per_s": lam}


def sensor_terms_of(sensor: Sensor | None, robot: Robot, n: int, hold: int, dt: float) -> SensorTerms | None:
    """The sensor's terms on the half-step grid of N steps (None for the true state).

    Raises:
        InvalidSimulation: a velocity estimate by difference under continuous control.
    """
    if sensor is None or sensor.is_exact:
        return None
    if sensor.velocity == "difference" and not hold:
        raise InvalidSimulation(
            "sensor velocity 'difference' differences the positions over the control period: it needs sampled "
            "control (give a control period)"
        )
    resolution = sensor.resolutions(robot.model)
    return SensorTerms(
        noise=sensor.noise_grid(2 * n + 1) if np.any(sensor.position_noise) else None,
        resolution=resolution if np.any(resolution) else None,
        velocity=sensor.velocity,
        filter_gain=sensor.filter_gain(hold * dt) if hold else 1.0,
    )


def cancelled_friction(controller: Controller, hold: int, sensor_terms: SensorTerms | None) -> Friction | None:
    """The friction model a built-in law cancels at every RK4 stage, else None.

    That is continuous control on the true state with ``friction_compensation="model"``: the plant's
    sub-steps then need only the rest.
    """
    if not hold and sensor_terms is None and getattr(controller, "friction_compensation", None) == "model":
        return getattr(controller, "friction", None)
    return None


def record_extras(
    controller: Controller, terms: PlantTerms | None, sensor_terms: SensorTerms | None, delay: int
) -> tuple[RecordExtra, ...]:
    """The record's columns beside q, v, τ, e, ė.

    The plant's acceleration always; the commanded torque when a limit, a lag or a delay makes it
    differ from τ; the measured state with a sensor; Φ̂ when adaptive.
    """
    extras: tuple[RecordExtra, ...] = ("a",)
    if (terms is not None and (terms.torque_limit is not None or terms.actuator_time_constant > 0)) or delay:
        extras += ("tau_cmd",)
    if sensor_terms is not None:
        extras += ("q_meas", "v_meas")
    if adaptation_of(controller) is not None:
        extras += ("phi",)
    return extras


def checked_delay(delay_periods: int, hold: int) -> int:
    """The delay in whole control periods (≥ 0), refused without sampled control.

    Raises:
        InvalidSimulation: not a whole number ≥ 0, or a delay under continuous control.
    """
    if isinstance(delay_periods, bool) or not isinstance(delay_periods, int) or delay_periods < 0:
        raise InvalidSimulation(
            f"delay_periods: expected a whole number of control periods >= 0, got {delay_periods!r}"
        )
    if delay_periods and not hold:
        raise InvalidSimulation(
            f"delay_periods = {delay_periods}: a delay counts control periods, it needs sampled control "
            "(give a control period)"
        )
    return delay_periods


def _saturated_share(out: LoopOutput, plant: Plant) -> list[float] | None:
    """Per joint, the share of the steps whose applied command the torque limit clamped (None without a limit)."""
    steps = out.stats.steps if out.stats is not None else out.rows
    if plant.torque_limit is None or out.saturated is None or steps == 0:
        return None
    return (out.saturated / steps).tolist()


def _bound(controller: Controller, result: SimulationResult) -> list[float] | None:
    """The bound of max |e| from the unmodelled acceleration (:func:`ctc.error_dynamics.error_bound`), or None."""
    gains = getattr(controller, "gains", None)
    if result.a is None or not isinstance(gains, Gains) or len(result.t) == 0:
        return None
    rows = len(result.t)
    bound = error_bound(result.e, result.e_dot, result.a_des, result.a[:rows], gains.kp, gains.kd, result.t)
    return None if bound is None else bound.tolist()


def _assemble(robot: Robot, controller: Controller, inp: LoopInput, out: LoopOutput) -> SimulationResult:
    """The result of a run: the loop's record (its e and e_dot) with the desired samples of its rows."""
    grid, hold, dt = inp.grid, inp.hold, inp.dt
    rows = grid.at_steps(inp.record_every)  # views of the grid's rows of the recorded steps
    info: dict[str, Any] = {
        "robot": robot.name,
        "robot_source": robot.source,
        "controller": controller.kind or type(controller).__name__,
        "dt_s": dt,
        "steps_planned": inp.n_steps,
        "control_mode": inp.control,
        "control_period_s": hold * dt if hold else None,
        **{k: val for k, val in controller.describe().items() if k in ("kp", "kd")},
    }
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
        info=info,
        a=out.extras.get("a"),
        tau_cmd=out.extras.get("tau_cmd"),
        q_meas=out.extras.get("q_meas"),
        v_meas=out.extras.get("v_meas"),
        q_units=["1" if u == "" else u for u in robot.config_units()],
        prismatic=[robot.is_prismatic(i) for i in range(robot.nv)],
        phi=out.extras.get("phi"),
        stats=out.stats,
    )
