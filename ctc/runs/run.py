"""One simulation run from a :class:`~ctc.runs.config.RunConfig`: build, simulate, write out.

This is what ``ctc simulate`` does, as library calls::

    run = build_run(load_config("run.toml"))
    result = run.simulate()
    write_outputs(Path("results"), run, result)
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ctc.controller import PAPER_KD, PAPER_KP, Controller, make_controller
from ctc.error_dynamics import ideal_error_response
from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.gains import Gains
from ctc.result import SimulationResult
from ctc.robot import Robot, load_robot
from ctc.runs.config import RunConfig, check_one_gain_kind, config_to_toml
from ctc.runs.folder import RunDir, folder_status
from ctc.simulation import ProgressFn, default_trajectory, model_copy, simulate
from ctc.trajectories import Trajectory, trajectory_from_dict

#: Files a run writes besides the figures.
RECORD_FILE, CONFIG_FILE, SUMMARY_FILE = "record.csv", "config.toml", "summary.json"


@dataclass
class Run:
    """A run ready to simulate.

    Attributes:
        config: the resolved configuration (all defaults filled in, paths absolute).
        robot: the plant.
        controller: the controller (on its own copy of the model).
        trajectory: the desired motion.
    """

    config: RunConfig
    robot: Robot
    controller: Controller
    trajectory: Trajectory

    def simulate(self, progress: ProgressFn | None = None) -> SimulationResult:
        """Simulate this run (see :func:`ctc.simulation.simulate`)."""
        c = self.config
        return simulate(
            self.robot,
            self.controller,
            self.trajectory,
            duration=c.duration,
            dt=c.dt,
            control_period=c.control_period,
            q0=c.q0,
            v0=c.v0,
            initial_error=c.initial_error,
            allow_limits=c.allow_limits,
            engine=c.engine,
            progress=progress,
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
    """
    robot = load_robot(cfg.source, gravity=cfg.gravity, lock=cfg.lock, package_dirs=cfg.package_dirs)
    gains = resolve_gains(cfg, robot.nv)
    controller = make_controller(cfg.kind, model_copy(robot), gains)
    trajectory = default_trajectory(robot) if cfg.trajectory is None else _config_trajectory(cfg.trajectory, robot.nv)
    resolved = cfg.override(
        source=robot.source,
        package_dirs=_absolute_paths(cfg.package_dirs),
        gravity=robot.gravity_magnitude,
        trajectory=trajectory.to_dict(),
        **gains.as_dict(),
    )
    return Run(config=resolved, robot=robot, controller=controller, trajectory=trajectory)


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


def summary(run: Run, result: SimulationResult) -> dict:
    """The content of summary.json (the robot's name, source and package folders as in config.toml, nq, nv)."""
    info = result.summary()
    info.update(
        robot=run.robot.name,
        robot_source=run.config.source,
        package_dirs=list(run.config.package_dirs),
        nq=run.robot.nq,
        nv=run.robot.nv,
        duration_s=run.config.duration,
        simulated_s=float(result.t[-1]) if len(result.t) else 0.0,
        written_at=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    )
    return info


def write_outputs(
    target: Path | RunDir, run: Run, result: SimulationResult, figures: bool = True, force: bool = False
) -> list[Path]:
    """Write record.csv, config.toml, summary.json and (optionally) the four figures.

    Args:
        target: the output folder, or an open :class:`~ctc.runs.folder.RunDir` (the caller then
            adds more files and commits). A folder is written as a whole and committed
            with the result's status (see :mod:`ctc.runs.folder`).
        run: the run.
        result: its record (complete or partial).
        figures: also write positions.png, velocities.png, errors.png, torques.png.
        force: write into a folder that holds files ctc did not write.

    Returns:
        the final paths of the written files.

    Raises:
        OutputDirError: the folder holds foreign files and ``force`` is False.
    """
    out = target if isinstance(target, RunDir) else RunDir(target, force=force)
    names = [RECORD_FILE, CONFIG_FILE, SUMMARY_FILE]
    out.write_text(RECORD_FILE, result.to_csv_text())
    out.write_text(CONFIG_FILE, config_to_toml(run.config))
    out.write_text(SUMMARY_FILE, json.dumps(summary(run, result), indent=2) + "\n")
    if figures and len(result.t) > 1:
        from ctc.runs.plots import FIGURES, save_figures

        save_figures(result, out.path_for, ideal_error(run, result))
        names += list(FIGURES)
    if not isinstance(target, RunDir):
        out.commit(folder_status(result.status))
    return [out.path / name for name in names]
