"""One assembly: (plant, controller, trajectory, settings) to the engines' :class:`~ctc.engines.contract.LoopInput`.

:func:`assemble` is the one function that turns a run's objects into what an engine runs: it checks the
settings (step count, control period, record stride, memory budget, delay), samples the desired motion on
RK4's stage grid and checks it against the limits, sets the initial state, the sensor's and the plant's
terms and the plant's sub-steps, and chooses the engine. :func:`ctc.simulate`, a run folder
(:mod:`ctc.runs`) and every case of a sweep (:mod:`ctc.sweeps`) call it; a sweep passes a
:class:`~ctc.memo.Memo`, which keeps the desired grid and the plant's terms that cases share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.engines.contract import (
    DesiredGrid,
    LoopController,
    LoopInput,
    PlantTerms,
    SensorTerms,
    TaskGrid,
    adaptation_of,
)
from ctc.exceptions import InvalidSimulation, InvalidTrajectory
from ctc.memo import Memo, remember
from ctc.names import EngineName, RecordExtra
from ctc.plant.friction import Friction
from ctc.plant.plant import Plant
from ctc.plant.sensor import Sensor
from ctc.robot import Robot
from ctc.trajectories import Trajectory, limit_violations, velocity_coordinate_limits

__all__ = [
    "DEFAULT_DT",
    "DEFAULT_MAX_SPEED",
    "Assembly",
    "Settings",
    "assemble",
    "desired_grid",
    "half_step_times",
    "hold_steps",
    "initial_state",
    "steps_for",
    "with_task",
]

#: Default integration step [s] (the paper's run: 10 s at 1 ms).
DEFAULT_DT = 1e-3
#: A run whose speed exceeds this [rad/s] (or becomes non-finite) has diverged.
DEFAULT_MAX_SPEED = 1e3


@dataclass(frozen=True)
class Settings:
    """The settings of one run that are neither plant, controller nor trajectory.

    Attributes:
        duration: simulated time [s], a whole number of steps.
        dt: the RK4 step [s].
        control_period: the sampling period [s] of a zero-order-hold controller (None: continuous control).
        q0: the initial configuration (nq,) (None: q_des(0)).
        v0: the initial velocity [rad/s] (nv,) (None: v_des(0)).
        initial_error: an offset δ [rad] added to q0 on every joint (e(0) = −δ).
        allow_limits: run a desired motion that leaves the joint limits (the violations become warnings).
        engine: "auto", "python", "kernel" or "generated".
        max_speed: |q̇| [rad/s] beyond which the run counts as diverged.
        delay_periods: sampled control: the command of period p applied from period p + d.
        record_every: record the steps k = 0, r, 2r, ... only (r >= 1).
        auto_generated: engine "auto" may take generated dynamics (a sweep's only when its cases share one
            model: :mod:`ctc.sweeps.engine`).
        auto_steps: the steps engine "auto" weighs building generated dynamics against (None: this run's; a
            sweep's: all its cases').
    """

    duration: float = 10.0
    dt: float = DEFAULT_DT
    control_period: float | None = None
    q0: ArrayLike | None = None
    v0: ArrayLike | None = None
    initial_error: float | None = None
    allow_limits: bool = False
    engine: EngineName = "auto"
    max_speed: float = DEFAULT_MAX_SPEED
    delay_periods: int = 0
    record_every: int = 1
    auto_generated: bool = True
    auto_steps: int | None = None


@dataclass(frozen=True, eq=False)
class Assembly:
    """A run ready for its engine.

    Attributes:
        inp: the engine's input.
        engine: the engine that runs it: "python", "kernel" or "generated".
        engine_note: why "auto" did not take generated dynamics (None: it did, or was not asked).
        substeps: the plant's RK4 sub-steps (``every_step``, ``near_stick``, ``stiffness_per_s``).
        plant: the plant.
        sensor: the sensor (None: the true state).
        duration: the simulated time asked for [s].
    """

    inp: LoopInput
    engine: EngineName
    engine_note: str | None
    substeps: dict[str, Any]
    plant: Plant
    sensor: Sensor | None
    duration: float


def steps_for(duration: float, dt: float) -> int:
    """Number of steps N = duration / dt, which must be a whole number (to 1e-9).

    Raises:
        InvalidSimulation: non-finite or non-positive values, or duration not a multiple of dt.
    """
    for name, value in (("duration", duration), ("dt", dt)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise InvalidSimulation(f"{name}: expected a finite positive number of seconds, got {value!r}")
    ratio = duration / dt
    if not math.isfinite(ratio):
        raise InvalidSimulation(f"duration {duration} s / dt {dt} s is {ratio} steps: beyond any run")
    n = round(ratio)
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


def _checked_steps(s: Settings) -> tuple[int, int]:
    """(N, m) of the settings, with the record stride, the delay and the period's length checked.

    Raises:
        InvalidSimulation: a bad step, duration, period, stride or delay, a period longer than the run, or a
            delay of as many periods as the run has (none of its commands would act).
    """
    n = steps_for(s.duration, s.dt)
    hold = hold_steps(s.control_period, s.dt)
    every = s.record_every
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise InvalidSimulation(f"record_every: expected a whole number of steps >= 1, got {every!r}")
    if hold > n:
        raise InvalidSimulation(
            f"control_period {s.control_period:g} s is longer than the run ({s.duration:g} s): the controller would "
            "run once; give a period of at most the duration"
        )
    d = s.delay_periods
    if isinstance(d, bool) or not isinstance(d, int) or d < 0:
        raise InvalidSimulation(f"delay_periods: expected a whole number of control periods >= 0, got {d!r}")
    if d and not hold:
        raise InvalidSimulation(
            f"delay_periods = {d}: a delay counts control periods, it needs sampled control (give a control period)"
        )
    periods = -(-n // hold) if hold else 0  # the control periods the run holds (its buffer would hold d commands)
    if d >= periods > 0:
        raise InvalidSimulation(
            f"delay_periods = {d}: the run has {periods} control periods ({s.duration:g} s of "
            f"{s.control_period:g} s), so no command would reach the plant; give fewer than {periods}"
        )
    return n, hold


def half_step_times(n: int, dt: float) -> np.ndarray:
    """RK4's stage times t_j = j·dt/2, j = 0..2N [s], shape (2N+1,)."""
    return np.arange(2 * n + 1) * (dt / 2)


def to_configuration(robot: Robot, x: np.ndarray) -> np.ndarray:
    """Map trajectory coordinates (joint angles, shape (N, nv)) to configurations (N, nq).

    For revolute and prismatic joints the two coincide; a continuous joint's angle θ
    becomes (cos θ, sin θ) through ``pin.integrate(model, neutral, x)``.
    """
    import pinocchio as pin

    if not robot.has_continuous_joints:
        return x
    neutral = pin.neutral(robot.model)
    return np.array([pin.integrate(robot.model, neutral, row) for row in x])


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
    import pinocchio as pin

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


def with_task(controller: LoopController, trajectory: Trajectory, grid: DesiredGrid, q0: np.ndarray) -> DesiredGrid:
    """The grid of a task-space run: the frame's desired motion from its pose at q0, the posture q0 at rest.

    A joint-space run's grid is returned as it is.

    Raises:
        InvalidConfig: a task-space controller with a joint trajectory, or a task trajectory with a joint-space
            controller.
        InvalidTrajectory: a pose of the path out of the frame's reach.
    """
    from ctc.controller.task_space import TaskSpace
    from ctc.exceptions import InvalidConfig
    from ctc.trajectories.task import TaskTrajectory

    task_law, task_path = isinstance(controller, TaskSpace), isinstance(trajectory, TaskTrajectory)
    if not task_law and not task_path:
        return grid
    if not task_law:
        raise InvalidConfig(
            "trajectory.kind", f"a {trajectory.kind} trajectory moves a frame: it takes controller kind 'task_space'"
        )
    if not task_path:
        raise InvalidConfig(
            "controller.kind", f"a task_space controller follows a task trajectory (task_line, task_circle, "
            f"task_waypoints, task_data), got {trajectory.kind!r}"
        )  # fmt: skip
    assert isinstance(controller, TaskSpace) and isinstance(trajectory, TaskTrajectory)
    current = controller.frame_pose(q0)
    controller.check_reach(trajectory.waypoints(current), q0)
    x = trajectory.task_sample(grid.t, current)
    for name in ("p", "rot", "v", "a"):
        if not np.all(np.isfinite(getattr(x, name))):
            raise InvalidTrajectory(f"the frame's desired {name} is not finite over [0, {grid.t[-1]:g}] s")
    rows = len(grid.t)
    task = TaskGrid(x.p, np.ascontiguousarray(x.rot.reshape(rows, 9)), x.v, x.a)
    posture = np.ascontiguousarray(np.broadcast_to(q0, (rows, q0.shape[0])))
    rest = np.zeros((rows, grid.v.shape[1]))
    return DesiredGrid(grid.t, posture, rest, rest.copy(), grid.warnings, grid.half_steps, task)


def sensor_terms_of(sensor: Sensor | None, robot: Robot, n: int, hold: int, dt: float) -> SensorTerms | None:
    """The sensor's terms on the half-step grid of N steps (None for the true state).

    Raises:
        InvalidConfig: a per-joint value of the wrong length (the key named).
        InvalidSimulation: a velocity estimate by difference under continuous control.
    """
    if sensor is None or sensor.is_exact:
        return None
    if sensor.velocity == "difference" and not hold:
        raise InvalidSimulation(
            "sensor velocity 'difference' differences the positions over the control period: it needs sampled "
            "control (give a control period)"
        )
    noise = sensor.noise_std(robot.nv)
    resolution = sensor.resolutions(robot.model)
    return SensorTerms(
        noise=sensor.noise_grid(2 * n + 1, robot.nv) if np.any(noise) else None,
        resolution=resolution if np.any(resolution) else None,
        velocity=sensor.velocity,
        filter_gain=sensor.filter_gain(hold * dt) if hold else 1.0,
    )


def cancelled_friction(controller: LoopController, hold: int, sensor_terms: SensorTerms | None) -> Friction | None:
    """The friction model a built-in law cancels at every RK4 stage, else None.

    That is continuous control on the true state with ``friction_compensation="model"``: the plant's
    sub-steps then need only the rest.
    """
    if not hold and sensor_terms is None and getattr(controller, "friction_compensation", None) == "model":
        return getattr(controller, "friction", None)
    return None


def plant_terms(
    plant: Plant, grid: DesiredGrid, n: int, q0: np.ndarray, dt: float, cancelled: Friction | None = None
) -> tuple[PlantTerms | None, dict[str, Any]]:
    """The plant's terms on the half-step grid of N steps (None for the rigid body alone) and its sub-steps.

    The sub-steps follow from M's smallest eigenvalue along the desired motion (50 samples and q0)
    and from the friction not ``cancelled`` by the controller (see :meth:`Plant.substeps`).
    """
    if plant.is_rigid:
        return None, {"every_step": 1, "near_stick": 1}
    samples = np.vstack([q0, grid.q[:: max(1, len(grid.q) // 50)]])
    every, stiff, lam = plant.substeps(samples, dt, cancelled)
    step = plant.friction_step_for(cancelled)
    terms = PlantTerms(
        plant.friction,
        plant.disturbance_on(half_step_times(n, dt)),
        plant.torque_limit,
        plant.actuator_time_constant,
        every,
        stiff,
        step,
    )
    return terms, {"every_step": every, "near_stick": stiff, "stiffness_per_s": lam, "friction_step": step}


def _terms_key(plant: Plant, q0: np.ndarray, dt: float, cancelled: Friction | None, grid: DesiredGrid) -> tuple:
    """What the plant's terms are a pure function of (a plant without a disturbance)."""
    f = plant.friction
    limit = None if plant.torque_limit is None else plant.torque_limit.tobytes()
    back = (
        None if cancelled is None else (cancelled.viscous.tobytes(), cancelled.coulomb.tobytes(), cancelled.smoothing)
    )
    return (
        id(plant.robot.model), id(grid), q0.tobytes(), dt, f.viscous.tobytes(), f.coulomb.tobytes(), f.smoothing,
        limit, plant.actuator_time_constant, back, plant.friction_step,
    )  # fmt: skip


def record_extras(
    controller: LoopController, terms: PlantTerms | None, sensor_terms: SensorTerms | None, delay: int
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


def assemble(
    plant: Plant,
    controller: LoopController,
    trajectory: Trajectory,
    settings: Settings,
    *,
    sensor: Sensor | None = None,
    memo: Memo | None = None,
) -> Assembly:
    """The engine's input of one run, and the engine that runs it.

    Args:
        plant: the true robot of eq. (1).
        controller: the controller (its own model).
        trajectory: the desired motion (nv joints).
        settings: step, duration, control mode, start, engine, delay, record stride.
        sensor: what the controller measures (None: the true state).
        memo: what runs share (a sweep's); None builds everything afresh.

    Raises:
        InvalidSimulation: bad settings, a start of the wrong shape, a sensor or delay the control mode
            cannot have, a plant term too stiff for the step.
        InvalidTrajectory: a desired motion that is not finite or leaves the joint limits.
        RunTooLarge: a record beyond the memory budget.
    """
    from ctc.budget import check_run_size
    from ctc.engines.kernel import chosen_engine  # the extension loads when a run needs it, not at import ctc

    s = settings
    robot = plant.robot
    check_run_size(s.duration, s.dt, robot.nq, robot.nv)  # first: a count of steps beyond any memory
    n, hold = _checked_steps(s)
    grid = remember(
        memo, "grid",
        lambda: (id(plant.nominal), id(trajectory), s.dt, n, s.allow_limits, not hold),
        lambda: desired_grid(robot, trajectory, s.dt, n, s.allow_limits, half_steps=not hold),
        keep=(plant.nominal, trajectory),
    )  # fmt: skip  # sampled control reads the steps alone
    q0, v0 = initial_state(robot, grid, s.q0, s.v0, s.initial_error)
    grid = with_task(controller, trajectory, grid, q0)
    steps = n if s.auto_steps is None else s.auto_steps
    law_model = getattr(getattr(controller, "robot", None), "model", None)
    engine, note, code = remember(
        memo, "engine",
        lambda: (s.engine, s.auto_generated, steps, id(robot.model), type(controller),
                 getattr(controller, "kind", None), id(law_model)),
        lambda: chosen_engine(s.engine, controller, robot.model, generated=s.auto_generated, steps=steps),
        keep=(robot.model, law_model),
    )  # fmt: skip  # a sweep's cases on one model: the engine chosen once (the gains do not change it)
    sensor_terms = sensor_terms_of(sensor, robot, n, hold, s.dt)
    cancelled = cancelled_friction(controller, hold, sensor_terms)
    if plant.disturbances or memo is None:
        terms, substeps = plant_terms(plant, grid, n, q0, s.dt, cancelled)
    else:  # without a disturbance the terms are a pure function of the plant, the grid and the start
        terms, substeps = memo.get(
            "terms", _terms_key(plant, q0, s.dt, cancelled, grid),
            lambda: plant_terms(plant, grid, n, q0, s.dt, cancelled), keep=(plant.robot.model, grid),
        )  # fmt: skip
    extras = record_extras(controller, terms, sensor_terms, s.delay_periods)
    inp = LoopInput(
        robot.model, controller, grid, q0, v0, s.dt, n, hold, v_bound=s.max_speed,
        terms=terms, sensor=sensor_terms, delay=s.delay_periods, extras=extras, record_every=s.record_every,
        generated=engine == "generated", generated_code=code,
    )  # fmt: skip
    return Assembly(inp, engine, note, substeps, plant, sensor, s.duration)
