"""One run from its spec: the robot loaded, the plant, controller, trajectory and sensor built, ready to simulate.

::

    run = build_run(RunSpec.load("run.toml").with_values({"controller.kp": 30.0}))
    result = run.simulate()
    ctc.run(spec, out="results")    # build, simulate and write the run folder (ctc.runs.saved)

:func:`build_run` is the one place a spec becomes objects; a sweep passes a :class:`~ctc.memo.Memo` so that
its cases share the robot, the plant's model, the controller's model and the trajectory.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctc.assembly import Assembly, Settings, assemble, hold_steps, steps_for
from ctc.budget import check_run_size
from ctc.controller import Controller, make_controller
from ctc.controller.spec import GAIN_KEYS
from ctc.error_dynamics import ideal_error_response
from ctc.exceptions import InvalidConfig, InvalidSimulation, InvalidTrajectory
from ctc.gains import Gains
from ctc.memo import Memo, canonical_json, remember
from ctc.plant.friction import friction_of_model
from ctc.plant.plant import Plant, build_plant, simulated_robot
from ctc.plant.sensor import Sensor
from ctc.record.result import SimulationResult
from ctc.robot import TWO_LINK, Robot, RobotSpec
from ctc.simulation import ProgressFn, default_trajectory, run_assembly
from ctc.spec.run_spec import RunSpec
from ctc.trajectories import Trajectory, trajectory_for

__all__ = ["Run", "build_controller", "build_run", "controller_robot", "ideal_error"]


@dataclass(frozen=True, eq=False)
class Run:
    """A run ready to simulate.

    Attributes:
        spec: the spec it was built from.
        robot: the robot as loaded (the nominal model).
        plant: the true robot of eq. (1).
        controller: the controller (on its own copy of its model).
        trajectory: the desired motion (nv joints).
        sensor: what the controller measures (None: the exact state).
    """

    spec: RunSpec
    robot: Robot
    plant: Plant
    controller: Controller
    trajectory: Trajectory
    sensor: Sensor | None = None

    def settings(
        self, record_every: int = 1, *, auto_generated: bool = True, auto_steps: int | None = None
    ) -> Settings:
        """The spec's ``[simulation]`` settings (and the controller's delay) for :func:`~ctc.assembly.assemble`."""
        s = self.spec.simulation
        return Settings(
            duration=s.duration, dt=s.dt, control_period=s.control_period, q0=s.q0, v0=s.v0,
            initial_error=s.initial_error, allow_limits=s.allow_limits, engine=s.engine,
            delay_periods=self.spec.controller.delay_periods, record_every=record_every,
            auto_generated=auto_generated, auto_steps=auto_steps,
        )  # fmt: skip

    def assemble(
        self,
        *,
        memo: Memo | None = None,
        record_every: int = 1,
        auto_generated: bool = True,
        auto_steps: int | None = None,
    ) -> Assembly:
        """The engine's input of this run (:func:`ctc.assembly.assemble`; auto_*: :class:`~ctc.assembly.Settings`)."""
        settings = self.settings(record_every, auto_generated=auto_generated, auto_steps=auto_steps)
        return assemble(
            self.plant, self.controller, self.trajectory, settings,
            sensor=self.sensor, memo=memo,
        )  # fmt: skip

    def simulate(
        self, progress: ProgressFn | None = None, controller: Controller | None = None, record_every: int = 1
    ) -> SimulationResult:
        """Simulate this run (see :func:`ctc.simulation.simulate`); ``controller`` in place of the run's own."""
        run = self if controller is None else dataclasses.replace(self, controller=controller)
        return run_assembly(run.assemble(record_every=record_every), progress)

    def stability_warnings(self) -> list[str]:
        """Gains too fast for RK4 at this step, or a sampled loop they make unstable (one line per joint).

        Sampled control: the exact discrete loop of :mod:`ctc.analysis.loop` (the delay, the actuator lag, the
        velocity estimate and the gravity stiffness at the start included).
        """
        from ctc.error_dynamics import stability_warnings

        s = self.spec.simulation
        try:
            steps = steps_for(s.duration, s.dt)
            hold = hold_steps(s.control_period, s.dt)
        except InvalidSimulation:
            return []  # the settings themselves are refused, by name, when the run starts
        gains = self.controller.gains
        if hold and isinstance(gains, Gains):  # the exact sampled loop: hold, delay, lag, estimate, gravity
            from ctc.analysis.linearise import warnings_of_run

            return warnings_of_run(self, hold * s.dt, steps // hold)
        return stability_warnings(gains.kp, gains.kd, s.dt, hold, self.robot.dof_names)

    def resolved_spec(self) -> RunSpec:
        """The spec with what the run used filled in, so that it repeats the run from any folder.

        The robot's source and package folders as absolute paths (a robot name stays a name), its gravity
        magnitude, K_p and K_d (eq. (6) applied to wn/zeta), the controller's model file as an absolute path,
        the trajectory with all its parameters.

        Raises:
            InvalidConfig: a resolved value that is not finite (``controller.kp`` from huge specs), by key.
        """
        gains = self.controller.gains
        values = gains.as_dict()
        for key, value in values.items():
            if not np.all(np.isfinite(value)):
                raise InvalidConfig(f"controller.{key}", f"expected finite gains, got {value!r}")
        ctrl = self.spec.controller
        model = ctrl.model
        if model not in (None, "nominal"):
            model = self.controller.robot.source
        specs: dict[str, Any] = {k: None for k in GAIN_KEYS[2:]}  # the specs resolved to the gains they give
        controller = dataclasses.replace(ctrl, kp=_tuples(values["kp"]), kd=_tuples(values["kd"]), model=model, **specs)
        assert self.robot.spec is not None  # loaded by RobotSpec.load
        return dataclasses.replace(self.spec, robot=self.robot.spec, controller=controller, trajectory=self.trajectory)


def _tuples(value: list) -> tuple:
    return tuple(_tuples(x) if isinstance(x, list) else float(x) for x in value)


def controller_robot(robot: Robot, spec: RunSpec) -> Robot:
    """The robot the controller believes: ``controller.model`` None/"nominal" the robot as loaded, else another.

    Raises:
        InvalidConfig: a model whose joints do not match the plant's (the key named).
    """
    model = spec.controller.model
    if model is None or model == "nominal":
        return robot
    if not model:
        raise InvalidConfig("controller.model", f'expected "nominal", a URDF path or a robot name, got {model!r}')
    r = spec.robot
    other = RobotSpec(model, None if model == TWO_LINK else r.gravity, r.lock, r.package_dirs).load()
    if (other.nq, other.nv) != (robot.nq, robot.nv) or other.joint_names != robot.joint_names:
        raise InvalidConfig(
            "controller.model",
            f"the controller's model {model!r} has joints {other.joint_names} (nq = {other.nq}, nv = {other.nv}); "
            f"the plant has {robot.joint_names} (nq = {robot.nq}, nv = {robot.nv})",
        )
    return other


def _plant(spec: RunSpec, robot: Robot, memo: Memo | None) -> Plant:
    """The plant of ``[plant]``; with a memo, its model (payloads, perturbation) shared by cases that give the same."""
    p, seed = spec.plant, spec.simulation.seed
    if memo is None:
        return build_plant(robot, p, seed=seed)
    unseeded = p.perturb is not None and p.perturb.seed is None
    model_key = (id(robot), p.payload, p.perturb, seed if unseeded else None)
    simulated = memo.get("plant_model", model_key, lambda: simulated_robot(robot, p, seed), keep=(robot,))
    noisy = any(d.kind == "noise" and d.seed is None for d in p.disturbance)
    key = (id(simulated), p, seed if noisy else None)
    return memo.get("plant", key, lambda: build_plant(robot, p, seed=seed, simulated=simulated), keep=(simulated,))


def build_controller(spec: RunSpec, robot: Robot, plant: Plant, memo: Memo | None = None) -> Controller:
    """The run's controller on its own copy of its model; with a memo, the copy (and a compiled law) shared.

    Its friction F̂ is its model's URDF ``<dynamics>`` with the plant's dry-friction smoothing ε.
    """
    c = spec.controller
    task = c.kind == "task_space"  # gains per task axis (ctc.controller.task_space)
    gains: Gains | None = (
        None
        if task
        else remember(memo, "gains", lambda: (id(robot), c.kp, c.kd, c.wn, c.zeta), lambda: c.gains(robot.nv))
    )
    smoothing = plant.friction.smoothing

    def make(own: Robot, copy_model: bool) -> Controller:
        friction = remember(
            memo, "friction", lambda: (id(own), smoothing), lambda: friction_of_model(own.model, smoothing), keep=(own,)
        )  # the model's URDF friction: one per model copy (and ε), whatever the gains
        if gains is None:
            from ctc.controller.task_space import task_space_from_spec

            return task_space_from_spec(c, own, friction=friction, copy_model=copy_model)
        return make_controller(
            c.kind, own, gains, friction_compensation=c.friction_compensation, friction=friction, copy_model=copy_model
        )

    if memo is None:
        return make(controller_robot(robot, spec), True)
    own = memo.get(
        "controller_model", (id(robot), c.model), lambda: controller_robot(robot, spec).copy(), keep=(robot,)
    )
    from ctc.engines import kernel

    if spec.simulation.engine == "python" or not kernel.available():
        return make(own, False)  # the Python loop uses the controller's own data: one per case
    key = (id(own), c.kind, c if gains is None else id(gains), c.friction_compensation, smoothing)
    return memo.get("controller", key, lambda: make(own, False), keep=(own, gains))


def _trajectory(spec: RunSpec, robot: Robot, memo: Memo | None) -> Trajectory:
    if spec.trajectory is None:
        return remember(memo, "trajectory", lambda: (id(robot), None), lambda: default_trajectory(robot), keep=(robot,))
    t = spec.trajectory

    def make() -> Trajectory:
        try:
            return trajectory_for(t, robot)
        except InvalidTrajectory as err:
            raise InvalidTrajectory(f"config 'trajectory': {err}") from err

    return remember(memo, "trajectory", lambda: (canonical_json(t.to_dict()), id(robot)), make, keep=(robot,))


def build_run(spec: RunSpec, memo: Memo | None = None) -> Run:
    """Load the robot and build the plant, controller, trajectory and sensor of a spec.

    Args:
        spec: the run spec.
        memo: what many runs share (a sweep's); None builds everything afresh.

    Raises:
        RobotNotFound, RobotFileError: the robot does not load.
        RunTooLarge: a record beyond the memory budget.
        InvalidConfig, InvalidGain, InvalidTrajectory: a value that does not fit the robot (named by key).
    """
    robot = remember(memo, "robot", lambda: spec.robot, spec.robot.load)
    s = spec.simulation
    check_run_size(s.duration, s.dt, robot.nq, robot.nv)  # before anything is built or a step is counted
    plant = _plant(spec, robot, memo)
    controller = build_controller(spec, robot, plant, memo)
    trajectory = _trajectory(spec, robot, memo)
    sensor = spec.sensor.with_seed(spec.simulation.seed)
    return Run(spec, robot, plant, controller, trajectory, None if sensor.is_exact else sensor)


def ideal_error(run: Run, result: SimulationResult) -> np.ndarray | None:
    """The response of eq. (5) from the run's initial error (None when it starts on the trajectory)."""
    if not np.any(result.e[0]) and not np.any(result.e_dot[0]):
        return None
    g = run.controller.gains
    if g.kp.shape[0] != result.e.shape[1]:  # a task-space law: its gains act on the task's axes, not the joints
        return None
    e, _ = ideal_error_response(g.kp, g.kd, result.e[0], result.e_dot[0], result.t - result.t[0])
    return e
