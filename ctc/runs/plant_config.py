"""The ``[plant]`` and ``[sensor]`` tables of a run configuration, and the controller's model.

::

    [plant]                      # the true robot; default: the robot as loaded, its URDF damping/friction
    viscous = [0.8, 0.5]         # F_v per joint [N m s/rad | N s/m]; replaces the URDF damping
    coulomb = [0.6, 0.4]         # F_c per joint [N m | N]; dry friction F_c tanh(q̇/ε)
    coulomb_smoothing = 1e-3     # ε [rad/s | m/s]
    payload = { link = "link2", mass = 0.5, com = [0.0, 0.0, 0.2], inertia = [0, 0, 0, 0, 0, 0] }
    perturb = { percent = 10.0, seed = 7 }
    disturbance = { kind = "constant", value = [0.3, 0.0] }   # or a list of tables, summed
    torque_limit = "urdf"        # or a list per joint [N m | N]
    actuator_time_constant = 0.0 # [s]

    [sensor]                     # what the controller measures; absent: the exact state
    position_noise = [1e-4, 1e-4]
    encoder_counts = 4096
    velocity = "exact"           # or "difference" (sampled control), with velocity_filter_hz
    seed = 1

    [controller]                 # besides kind and gains (see ctc.runs.config)
    model = "nominal"            # the robot as loaded, or a URDF path / robot name
    friction_compensation = "model"   # "desired", "none"
    delay_periods = 0

Values whose length depends on the robot are checked when the plant is built
(:func:`plant_from_table`), with the key named.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

from ctc.exceptions import InvalidConfig
from ctc.plant.disturbance import disturbances_from_config
from ctc.plant.friction import DEFAULT_SMOOTHING
from ctc.plant.payload import payloads_from_config
from ctc.plant.plant import Plant, build_plant
from ctc.plant.sensor import Sensor, sensor_from_dict
from ctc.robot import TWO_LINK, Robot, load_robot

PLANT_KEYS = (
    "viscous",
    "coulomb",
    "coulomb_smoothing",
    "payload",
    "perturb",
    "disturbance",
    "torque_limit",
    "actuator_time_constant",
)
SENSOR_KEYS = ("position_noise", "encoder_counts", "encoder_resolution", "velocity", "velocity_filter_hz", "seed")
_PERTURB_KEYS = ("percent", "seed")


def check_plant_table(table: Mapping[str, Any]) -> dict[str, Any]:
    """The ``[plant]`` table's keys and the types that do not depend on the robot.

    Raises:
        InvalidConfig: an unknown key or a value of the wrong type (the key named).
    """
    if not isinstance(table, Mapping):
        raise InvalidConfig("plant", f"expected a table [plant], got {table!r}")
    for key in table:
        if key not in PLANT_KEYS:
            raise InvalidConfig(f"plant.{key}", "unknown key", [f"plant.{k}" for k in PLANT_KEYS])
    for key in ("coulomb_smoothing", "actuator_time_constant"):
        if key in table:
            value = table[key]
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise InvalidConfig(f"plant.{key}", f"expected a number, got {value!r}")
    if "perturb" in table:
        perturb = table["perturb"]
        if not isinstance(perturb, Mapping):
            raise InvalidConfig("plant.perturb", f"expected a table {{percent = ..., seed = ...}}, got {perturb!r}")
        for key in perturb:
            if key not in _PERTURB_KEYS:
                raise InvalidConfig(
                    f"plant.perturb.{key}", "unknown key", [f"plant.perturb.{k}" for k in _PERTURB_KEYS]
                )
        if "percent" not in perturb:
            raise InvalidConfig("plant.perturb.percent", "missing, required for a perturbation")
    return dict(table)


def check_sensor_table(table: Mapping[str, Any]) -> dict[str, Any]:
    """The ``[sensor]`` table's keys (values are checked by :func:`sensor_from_table`)."""
    if not isinstance(table, Mapping):
        raise InvalidConfig("sensor", f"expected a table [sensor], got {table!r}")
    for key in table:
        if key not in SENSOR_KEYS:
            raise InvalidConfig(f"sensor.{key}", "unknown key", [f"sensor.{k}" for k in SENSOR_KEYS])
    return dict(table)


def plant_from_table(robot: Robot, table: Mapping[str, Any] | None, seed: int = 0) -> Plant:
    """The plant of ``robot`` that the ``[plant]`` table describes (None or empty: the robot as loaded).

    ``seed`` seeds what the table leaves unseeded (the noise disturbance, the perturbation).

    Raises:
        InvalidConfig: values of the wrong length or sign, a payload on a link that does not exist.
    """
    t = check_plant_table(table or {})
    perturb = None
    if "perturb" in t:
        perturb = (t["perturb"]["percent"], t["perturb"].get("seed", seed))
    return build_plant(
        robot,
        viscous=t.get("viscous"),
        coulomb=t.get("coulomb"),
        coulomb_smoothing=t.get("coulomb_smoothing", DEFAULT_SMOOTHING),
        payloads=payloads_from_config(t["payload"]) if "payload" in t else (),
        perturb=perturb,
        disturbances=disturbances_from_config(t["disturbance"], robot.nv, seed) if "disturbance" in t else (),
        torque_limit=t.get("torque_limit"),
        actuator_time_constant=t.get("actuator_time_constant", 0.0),
    )


def sensor_from_table(table: Mapping[str, Any] | None, nv: int, seed: int = 0) -> Sensor | None:
    """The sensor the ``[sensor]`` table describes (None without a table: the exact state)."""
    if not table:
        return None
    return sensor_from_dict(check_sensor_table(table), nv, seed)


def controller_robot(
    robot: Robot,
    model: str | None,
    *,
    gravity: float | None = None,
    lock: Sequence[str] = (),
    package_dirs: Sequence[str | os.PathLike[str]] = (),
) -> Robot:
    """The robot the controller believes: ``"nominal"`` (or None) the robot as loaded, else another URDF or name.

    Raises:
        InvalidConfig: a model whose joints do not match the plant's (the key named).
    """
    if model is None or model == "nominal":
        return robot
    if not isinstance(model, str) or not model:
        raise InvalidConfig("controller.model", f'expected "nominal", a URDF path or a robot name, got {model!r}')
    other = load_robot(model, gravity=gravity if model != TWO_LINK else None, lock=lock, package_dirs=package_dirs)
    if (other.nq, other.nv) != (robot.nq, robot.nv) or other.joint_names != robot.joint_names:
        raise InvalidConfig(
            "controller.model",
            f"the controller's model {model!r} has joints {other.joint_names} (nq = {other.nq}, nv = {other.nv}); "
            f"the plant has {robot.joint_names} (nq = {robot.nq}, nv = {robot.nv})",
        )
    return other
