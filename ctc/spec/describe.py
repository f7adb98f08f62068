"""Objects to a spec: the run spec of a robot, controller, trajectory, plant and sensor built in Python.

What a built-in object was made from is what its spec section says: a robot records how it was loaded
(:class:`~ctc.robot.RobotSpec`), a plant its settings (:class:`~ctc.plant.plant.PlantSpec`), a built-in
controller its kind, gains and friction compensation, a built-in trajectory its parameters. An object the
spec cannot say how to make again (a user's controller class, a robot built by hand, a custom trajectory
kind, options the spec has no key for) is refused by name rather than described wrongly.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ctc.controller.spec import ControllerSpec
from ctc.exceptions import InvalidConfig
from ctc.names import ControllerKind
from ctc.plant.plant import PlantSpec
from ctc.plant.sensor import Sensor
from ctc.robot import RobotSpec
from ctc.trajectories import Trajectory

if TYPE_CHECKING:
    from ctc.controller import Controller
    from ctc.plant.plant import Plant
    from ctc.robot import Robot

__all__ = ["describe_objects", "gain_value"]


def describe_objects(
    robot: Robot,
    controller: Controller | None,
    trajectory: Trajectory | None,
    *,
    plant: Plant | None,
    sensor: Sensor | None,
    delay_periods: int,
    seed: int = 0,
) -> dict[str, Any]:
    """The sections robot, controller, trajectory, plant and sensor of these objects, by name.

    See :meth:`ctc.spec.run_spec.RunSpec.from_objects`.
    """
    robot_spec = robot_section(robot, "robot")
    plant_spec = plant_section(plant, robot)
    smoothing = plant_spec.coulomb_smoothing
    return {
        "robot": robot_spec,
        "controller": controller_section(controller, robot, robot_spec, smoothing, delay_periods),
        "trajectory": trajectory_section(trajectory),
        "plant": plant_spec,
        "sensor": sensor_section(sensor, seed),
    }


def run_seed(plant: Plant | None, seed: int | None) -> int:
    """The run's seed: the one given, or the plant's (the seed its seedless random terms were drawn with).

    Raises:
        InvalidConfig: a seed other than the one the plant was built with (its random terms would change).
    """
    built = 0 if plant is None else plant.seed
    if seed is None:
        return built
    if plant is not None and seed != built:
        raise InvalidConfig(
            "simulation.seed", f"the plant was built with seed {built}, not {seed}: build it with "
            f"ctc.build_plant(..., seed={seed}) or leave the seed out",
        )  # fmt: skip
    return seed


def robot_section(robot: Robot, what: str) -> RobotSpec:
    """How ``robot`` was loaded.

    Raises:
        InvalidConfig: a robot not made by :func:`ctc.load_robot` (its spec is unknown).
    """
    spec = getattr(robot, "spec", None)
    if not isinstance(spec, RobotSpec):
        raise InvalidConfig(
            what, f"robot {getattr(robot, 'name', robot)!r} was not loaded by ctc.load_robot: a run spec cannot "
            "say how to load it again (load it with ctc.load_robot)",
        )  # fmt: skip
    return spec


def plant_section(plant: Plant | None, robot: Robot) -> PlantSpec:
    """The settings ``plant`` was built with (None: the robot as loaded).

    Raises:
        InvalidConfig: a plant built on another robot, or not by :func:`ctc.build_plant`.
    """
    if plant is None:
        return PlantSpec()
    if plant.nominal is not robot and plant.nominal.spec != robot_section(robot, "robot"):
        raise InvalidConfig("plant", f"the plant is of robot {plant.nominal.name!r}, not of the robot given")
    if not isinstance(plant.spec, PlantSpec):
        raise InvalidConfig("plant", "the plant was not built by ctc.build_plant: its settings are unknown")
    return plant.spec


def controller_section(
    controller: Controller | None, robot: Robot, robot_spec: RobotSpec, smoothing: float, delay_periods: int
) -> ControllerSpec:
    """The kind, gains, model and compensation of a built-in controller (None: the default computed torque).

    Raises:
        InvalidConfig: a user's controller class, options the spec has no key for (an adaptive law's Λ, Γ ...),
            a friction model other than the controller model's URDF friction, a model of other joints.
    """
    from ctc.controller import is_builtin
    from ctc.plant.friction import friction_of_model

    if controller is None:
        return ControllerSpec(delay_periods=delay_periods)
    name = type(controller).__name__
    if not is_builtin(controller):
        raise InvalidConfig(
            "controller", f"controller class {name!r} is not a built-in kind: a run spec cannot describe it "
            f"(built-in kinds: ctc.make_controller)",
        )  # fmt: skip
    extra = getattr(controller, "options", {})
    if extra:
        raise InvalidConfig(
            "controller", f"{name} was given {', '.join(sorted(extra))}, which a run spec has no key for"
        )
    own = controller.robot
    model = None
    if own.spec != robot_spec:
        model_spec = robot_section(own, "controller.model")
        if (model_spec.lock, model_spec.package_dirs) != (robot_spec.lock, robot_spec.package_dirs):
            raise InvalidConfig(
                "controller.model", "the controller's robot was loaded with other locked joints or package folders "
                "than the robot: a run spec loads both alike",
            )  # fmt: skip
        model = model_spec.source
    expected = friction_of_model(own.model, smoothing)
    f = controller.friction
    same = f.smoothing == expected.smoothing
    same = same and np.array_equal(f.viscous, expected.viscous) and np.array_equal(f.coulomb, expected.coulomb)
    if not same:
        raise InvalidConfig(
            "controller.friction", "the controller's friction is not its model's URDF friction with the plant's "
            f"smoothing ε = {smoothing:g}: a run spec has no key for another",
        )  # fmt: skip
    gains = controller.gains
    return ControllerSpec(
        kind=cast(ControllerKind, controller.kind), kp=gain_value(gains.kp), kd=gain_value(gains.kd), model=model,
        friction_compensation=controller.friction_compensation, delay_periods=delay_periods,
    )  # fmt: skip


def gain_value(k: np.ndarray) -> float | tuple[float, ...] | tuple[tuple[float, ...], ...]:
    """A gain matrix (nv, nv) as the spec writes it: one number, one per joint (diagonal), or the matrix."""
    diagonal = np.diag(k)
    if np.array_equal(k, np.diag(diagonal)):
        if np.all(diagonal == diagonal[0]):
            return float(diagonal[0])
        return tuple(float(x) for x in diagonal)
    return tuple(tuple(float(x) for x in row) for row in k)


def trajectory_section(trajectory: Trajectory | None) -> Trajectory | None:
    """A built-in trajectory as it is (its parameters are its table).

    Raises:
        InvalidConfig: a trajectory of a kind the spec does not know.
    """
    from ctc.trajectories.config import TRAJECTORY_KINDS
    from ctc.trajectories.function import FunctionTrajectory

    if trajectory is None:
        return None
    if isinstance(trajectory, FunctionTrajectory):
        trajectory.to_dict()  # refused, naming the function
    kind = getattr(trajectory, "kind", None)
    if (
        not isinstance(trajectory, Trajectory)
        or kind not in TRAJECTORY_KINDS
        or type(trajectory).__module__.split(".")[0] != "ctc"
    ):
        raise InvalidConfig(
            "trajectory", f"trajectory class {type(trajectory).__name__!r} is not a built-in kind "
            f"({', '.join(TRAJECTORY_KINDS)}): a run spec cannot describe it",
        )  # fmt: skip
    return trajectory


def sensor_section(sensor: Sensor | None, seed: int = 0) -> Sensor:
    """The sensor as simulate runs it (None: the exact state); a seedless one draws with seed 0 there."""
    if sensor is None:
        return Sensor()
    if not isinstance(sensor, Sensor):
        raise InvalidConfig("sensor", f"expected a ctc.plant.sensor.Sensor, got {type(sensor).__name__}")
    return sensor if sensor.seed is not None or seed == 0 else dataclasses.replace(sensor, seed=0)
