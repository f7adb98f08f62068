"""One simulation run from a :class:`~ctc.runs.config.RunConfig`: build and simulate.

This is what ``ctc simulate`` does, as library calls::

    run = build_run(load_config("run.toml").override(kp=30.0))
    result = run.simulate()
    write_run("results", run, result, html="results/animation.html")  # ctc.runs.saved
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ctc.controller import PAPER_KD, PAPER_KP, Controller, make_controller
from ctc.engines.contract import engine_name
from ctc.error_dynamics import ideal_error_response
from ctc.exceptions import InvalidConfig, InvalidSimulation, InvalidTrajectory
from ctc.gains import Gains
from ctc.names import FRICTION_COMPENSATIONS
from ctc.plant.friction import friction_of_model
from ctc.plant.plant import Plant
from ctc.plant.sensor import Sensor
from ctc.record.result import SimulationResult
from ctc.robot import Robot, load_robot
from ctc.runs.budget import check_run_size
from ctc.runs.config import RunConfig, check_finite_numbers, check_one_gain_kind
from ctc.runs.plant_config import controller_robot, plant_from_table, sensor_from_table
from ctc.simulation import ProgressFn, default_trajectory, hold_steps, model_copy, simulate, steps_for
from ctc.trajectories import Trajectory, trajectory_from_dict


@dataclass
class Run:
    """A run ready to simulate.

    Attributes:
        config: the resolved configuration (all defaults filled in, paths absolute).
        robot: the robot as loaded (the nominal model; the plant's model when it has no payload or
            perturbation).
        controller: the controller (on its own copy of its model).
        trajectory: the desired motion.
        plant: the true robot of eq. (1) (``[plant]``).
        sensor: what the controller measures (``[sensor]``), or None for the exact state.
    """

    config: RunConfig
    robot: Robot
    controller: Controller
    trajectory: Trajectory
    plant: Plant | None = None
    sensor: Sensor | None = None

    def stability_warnings(self) -> list[str]:
        """Gains too fast for RK4 at this step, or a sampled loop they make unstable (one line per joint)."""
        from ctc.error_dynamics import stability_warnings

        c = self.config
        try:
            steps_for(c.duration, c.dt)
            hold = hold_steps(c.control_period, c.dt)
        except InvalidSimulation:
            return []  # the settings themselves are refused, by name, when the run starts
        gains = self.controller.gains
        return stability_warnings(gains.kp, gains.kd, c.dt, hold, self.robot.dof_names)

    def simulate(
        self, progress: ProgressFn | None = None, controller: Controller | None = None, record_every: int = 1
    ) -> SimulationResult:
        """Simulate this run (see :func:`ctc.simulation.simulate`); ``controller`` in place of the run's own."""
        c = self.config
        return simulate(
            self.plant if self.plant is not None else self.robot,
            controller or self.controller,
            self.trajectory,
            sensor=self.sensor,
            delay_periods=c.delay_periods,
            duration=c.duration,
            dt=c.dt,
            control_period=c.control_period,
            q0=c.q0,
            v0=c.v0,
            initial_error=c.initial_error,
            allow_limits=c.allow_limits,
            engine=engine_name(c.engine),
            progress=progress,
            record_every=record_every,
        )


def resolve_gains(cfg: RunConfig, nv: int) -> Gains:
    """K_p, K_d from the config: explicit kp/kd, or eq. (6) from wn/zeta, or the paper's 40/12.6."""
    check_one_gain_kind(vars(cfg))  # a RunConfig changed after it was made
    if cfg.wn is not None or cfg.zeta is not None:
        if cfg.wn is None or cfg.zeta is None:
            raise InvalidConfig("controller.wn" if cfg.wn is None else "controller.zeta", "wn and zeta go together")
        from ctc.gains import gains_from_wn_zeta

        return gains_from_wn_zeta(cfg.wn, cfg.zeta).to_gains(nv)
    return Gains.from_values(PAPER_KP if cfg.kp is None else cfg.kp, PAPER_KD if cfg.kd is None else cfg.kd, nv)


def build_run(cfg: RunConfig) -> Run:
    """Load the robot, build gains, controller and trajectory; resolve the config.

    The resolved config holds what the run used, so that it repeats the run from any folder:
    the gravity, K_p and K_d (eq. (6) applied to wn/zeta), the trajectory with all its
    parameters, a URDF source and the package folders as absolute paths (a robot name stays
    a name).

    Raises:
        RunTooLarge: the record would exceed the memory budget (:mod:`ctc.runs.budget`).
        InvalidConfig: an input whose resolved value is not finite (``gravity = 1e300`` gives
            |g| = inf), named by its key.
    """
    robot = load_robot(
        cfg.source,
        gravity=cfg.gravity,
        lock=cfg.lock,
        package_dirs=cfg.package_dirs,
        balance_inertia=cfg.balance_inertia,
    )
    check_run_size(cfg.duration, cfg.dt, robot.nq, robot.nv)
    check_gravity(robot, cfg.gravity)
    gains = resolve_gains(cfg, robot.nv)
    plant = plant_from_table(robot, cfg.plant, cfg.seed)
    sensor = sensor_from_table(cfg.sensor, robot.nv, cfg.seed)
    controller = build_controller(cfg, robot, gains, plant.friction.smoothing)
    trajectory = default_trajectory(robot) if cfg.trajectory is None else _config_trajectory(cfg.trajectory, robot.nv)
    resolved = cfg.override(
        source=robot.source,
        package_dirs=_absolute_paths(cfg.package_dirs),
        gravity=robot.gravity_magnitude,
        trajectory=trajectory.to_dict(),
        **gains.as_dict(),
    )
    for key, value in (
        ("controller.kp", resolved.kp),
        ("controller.kd", resolved.kd),
        ("trajectory", resolved.trajectory),
    ):
        check_finite_numbers(key, value)
    return Run(config=resolved, robot=robot, controller=controller, trajectory=trajectory, plant=plant, sensor=sensor)


def build_controller(
    cfg: RunConfig, robot: Robot, gains: Gains, smoothing: float, kind: str | None = None
) -> Controller:
    """The run's controller of ``kind`` (default the config's), on its own copy of its model (``controller.model``).

    Its friction F̂ is its model's URDF ``<dynamics>`` with the plant's dry-friction smoothing ε.
    """
    model = controller_robot(robot, cfg.model, gravity=cfg.gravity, lock=cfg.lock, package_dirs=cfg.package_dirs)
    own = model_copy(model)
    given = cfg.friction_compensation
    compensation = next((c for c in FRICTION_COMPENSATIONS if c == given), None)
    if given is not None and compensation is None:
        raise InvalidConfig(
            "controller.friction_compensation", f"unknown compensation {given!r}", FRICTION_COMPENSATIONS
        )
    return make_controller(
        kind or cfg.kind, own, gains,
        friction_compensation=compensation,
        friction=friction_of_model(own.model, smoothing),
    )  # fmt: skip


def check_gravity(robot: Robot, given: float | None) -> None:
    """Refuse a gravity whose magnitude is not finite (``gravity = 1e300`` gives |g| = inf).

    Raises:
        InvalidConfig: key ``robot.gravity``, with the value given and the magnitude.
    """
    with np.errstate(over="ignore"):
        magnitude = robot.gravity_magnitude
    if not math.isfinite(magnitude):
        raise InvalidConfig("robot.gravity", f"{given!r} gives |g| = {magnitude}: expected a finite magnitude")


def _absolute_paths(paths: Sequence[str | os.PathLike[str]]) -> list[str]:
    """The paths made absolute (``~`` expanded, links and ``..`` resolved against the working folder)."""
    return [os.fspath(Path(p).expanduser().resolve()) for p in paths]


def _config_trajectory(table: dict, nv: int) -> Trajectory:
    """The trajectory of a config's [trajectory] table; a value it refuses is named with its table."""
    try:
        return trajectory_from_dict(table, nv)
    except InvalidTrajectory as err:
        raise InvalidTrajectory(f"config 'trajectory': {err}") from err


def ideal_error(run: Run, result: SimulationResult) -> np.ndarray | None:
    """The response of eq. (5) from the run's initial error (None when it starts on the trajectory)."""
    if not np.any(result.e[0]) and not np.any(result.e_dot[0]):
        return None
    g = run.controller.gains
    e, _ = ideal_error_response(g.kp, g.kd, result.e[0], result.e_dot[0], result.t - result.t[0])
    return e
