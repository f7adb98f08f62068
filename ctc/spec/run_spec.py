"""The run spec: everything that defines one run, as typed sections whose fields are the schema.

::

    [robot]                      # ctc.robot.RobotSpec
    source = "two_link"          # URDF path, "two_link" or an example-robot-data name
    gravity = 9.8                # [m/s²] along −z; default 9.8 for two_link, else 9.81
    lock = ["panda_finger_joint1", "panda_finger_joint2"]
    package_dirs = ["/path/to/meshes"]

    [controller]                 # ctc.controller.spec.ControllerSpec
    kind = "ctc"                 # "ctc", "feedforward", "pd", "pd_gravity" or "adaptive"
    kp = 40.0                    # [1/s²]: one number, one per joint, or an nv×nv matrix
    kd = 12.6                    # [1/s]
    # or, instead of kp/kd, the specs of eq. (6): wn = 6.3246 [rad/s], zeta = 1.0
    model = "nominal"            # the controller's model: the robot as loaded, or a URDF path / robot name
    friction_compensation = "model"   # "desired", "none"
    delay_periods = 0            # sampled control: apply each command this many periods later

    [trajectory]                 # a ctc.trajectories kind and its keys (default: the robot's default motion)
    kind = "quintic"
    q_start = 0.0
    q_end = [0.5, 1.0]
    duration = 2.0

    [plant]                      # ctc.plant.plant.PlantSpec: the true robot of eq. (1)
    viscous = [0.8, 0.5]         # F_v per joint [N m s/rad | N s/m]; replaces the URDF damping
    coulomb = [0.6, 0.4]         # F_c per joint [N m | N]; dry friction F_c tanh(q̇/ε)
    payload = { link = "link2", mass = 0.5, com = [0.0, 0.0, 0.2] }

    [sensor]                     # ctc.plant.sensor.Sensor: what the controller measures
    position_noise = 1e-4

    [simulation]                 # SimulationSpec
    duration = 10.0              # [s]
    dt = 0.001                   # RK4 step [s]
    control_period = 0.001       # [s]: sampled (zero-order hold); omit for continuous
    engine = "auto"

Every key is optional. Loading, saving, defaults, validation (once, naming the dotted key) and the list
of valid keys (:meth:`RunSpec.keys`) all derive from the sections' fields (:mod:`ctc.spec.schema`);
dotted paths over them (:mod:`ctc.spec.paths`) address one setting, in CLI overrides and sweep axes.
A relative URDF path or package folder is taken from the working folder of the run.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ctc.budget import TOML_FILE_LIMIT, format_bytes
from ctc.controller.spec import ControllerSpec
from ctc.exceptions import InvalidConfig
from ctc.names import EngineName
from ctc.plant.plant import PlantSpec
from ctc.plant.sensor import Sensor
from ctc.robot import RobotSpec
from ctc.spec import paths, schema
from ctc.trajectories import Trajectory
from ctc.trajectories.config import trajectory_from_toml

if TYPE_CHECKING:
    from ctc.controller import Controller
    from ctc.plant.plant import Plant
    from ctc.robot import Robot

__all__ = ["RunSpec", "SimulationSpec"]


def _what(text: str) -> dict[str, str]:
    return {"what": text}


@dataclass(frozen=True)
class SimulationSpec:
    """The ``[simulation]`` section: time, step, control mode, start, engine and seed.

    Attributes:
        duration: simulated time [s], a whole number of steps.
        dt: the RK4 step [s].
        control_period: the sampling period [s] of a zero-order-hold controller, a whole multiple of dt
            (None: continuous control).
        initial_error: an offset δ [rad] added to q(0) on every joint (e(0) = −δ).
        allow_limits: run a desired motion outside the joint limits (warn only).
        engine: "auto", "python", "kernel" or "generated" (see :func:`ctc.simulate`).
        q0: the initial configuration (nq,) (None: on the trajectory).
        v0: the initial velocity (nv,) [rad/s] (None: on the trajectory).
        seed: the seed of the run's random terms that have none of their own (plant, sensor), >= 0.
    """

    duration: float = field(default=10.0, metadata=_what("a number of seconds"))
    dt: float = field(default=1e-3, metadata=_what("a number of seconds"))
    control_period: float | None = field(default=None, metadata=_what("a number of seconds"))
    initial_error: float = field(default=0.0, metadata=_what("a number of radians"))
    allow_limits: bool = False
    engine: EngineName = "auto"
    q0: tuple[float, ...] | None = None
    v0: tuple[float, ...] | None = None
    seed: int = field(default=0, metadata=_what("an integer >= 0"))

    def __post_init__(self) -> None:
        """Refuse a negative seed."""
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidConfig("seed", f"expected a whole number >= 0, got {self.seed!r}")


#: The sections a spec file holds, in the order it writes them; plant and sensor leave out their defaults.
SECTIONS = ("robot", "controller", "trajectory", "plant", "sensor", "simulation")


@dataclass(frozen=True)
class RunSpec:
    """Everything that defines a run (see the module docstring); each section a frozen dataclass.

    Attributes:
        robot: which robot, and how it is loaded.
        controller: the law, its gains and its model.
        trajectory: the desired motion (None: the robot's default, the paper's for the two-link arm).
        plant: the true robot of eq. (1) beyond the rigid body.
        sensor: what the controller measures (the default: the exact state).
        simulation: time, step, control mode, start, engine, seed.
    """

    robot: RobotSpec = field(default_factory=RobotSpec)
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    trajectory: Trajectory | None = field(default=None, metadata={"parse": trajectory_from_toml})
    plant: PlantSpec = field(default_factory=PlantSpec)
    sensor: Sensor = field(default_factory=Sensor)
    simulation: SimulationSpec = field(default_factory=SimulationSpec)

    # ------------------------------------------------------------------ TOML

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSpec:
        """The spec of a parsed TOML document, validated.

        Raises:
            InvalidConfig: an unknown section or key (the valid ones named), a value of the wrong type.
        """
        return schema.parse_table(cls, _document(data), "")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RunSpec:
        """Read and validate a TOML run spec (any ``config.toml`` ctc has written, or one of yours).

        Raises:
            InvalidConfig: a missing file, TOML syntax errors, unknown keys, wrong types.
        """
        return cls.from_dict(read_toml(Path(path), "config"))

    def to_dict(self) -> dict[str, Any]:
        """The spec as TOML data, by section (``[plant]`` and ``[sensor]`` without their defaults)."""
        doc: dict[str, Any] = {}
        for name in SECTIONS:
            value = getattr(self, name)
            if value is None:
                continue
            table = schema.dump(value)
            if name in ("plant", "sensor"):
                defaults = schema.dump(type(value)())
                table = {k: v for k, v in table.items() if defaults.get(k) != v}
            if table:
                doc[name] = table
        return doc

    def to_toml(self) -> str:
        """The spec as TOML text."""
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the spec as TOML to ``path`` (``ctc simulate --config PATH`` runs it again).

        Raises:
            OSError: the file cannot be written.
        """
        path = Path(path)
        path.write_text(self.to_toml())
        return path

    # ------------------------------------------------------------------ settings by dotted path

    @classmethod
    def keys(cls) -> list[str]:
        """Every dotted key a spec file may hold (a table's keys below it: ``plant.payload.mass``)."""
        from ctc.trajectories.config import trajectory_keys

        out: list[str] = []
        for section, tp in schema.field_types(cls).items():
            if section == "trajectory":
                out += [f"trajectory.{k}" for k in trajectory_keys()]
                continue
            for name, ftp in schema.field_types(tp).items():
                out.append(f"{section}.{name}")
                table = paths.table_class(ftp)
                if table is not None:
                    out += [f"{section}.{name}.{k}" for k in schema.keys_of(table)]
        return out

    def with_values(self, values: Mapping[str, Any]) -> RunSpec:
        """A copy with the values set at their dotted paths (see :mod:`ctc.spec.paths`): flags over a file.

        Args:
            values: values by dotted path (``{"controller.kp": 20.0, "plant.payload.mass": 0.5}``), TOML data
                or typed values; None means "not given" and is skipped.

        Raises:
            InvalidConfig: an unknown path, or a value the section refuses (named by the path given).
        """
        given = {k: v for k, v in values.items() if v is not None}
        if not given:
            return self
        current = {name: self._section_data(name) for name in {paths.parse_path(k, RunSpec).section for k in given}}
        changed = paths.set_values(current, given, RunSpec)
        replaced: dict[str, Any] = {}
        for name, data in changed.items():
            try:
                replaced[name] = _parsed_section(name, data)
            except InvalidConfig as err:
                raise InvalidConfig(_named(err, given), schema.reason_of(err), err.valid) from None
        return dataclasses.replace(self, **replaced)

    def _section_data(self, name: str) -> Any:
        value = getattr(self, name)
        if value is None:
            return None
        try:
            return _dumped(value)  # the same section object dumps once (a sweep's base, case after case)
        except TypeError:  # unhashable: dumped each time
            return schema.dump(value)

    def get(self, key: str) -> Any:
        """The value at a dotted path (TOML data below a field: ``spec.get("plant.payload[0].mass")``).

        A name below a list of tables reads every table's (as :meth:`with_values` sets every one): the value
        of a list of one table (``plant.payload.mass`` of one payload), else the list of the values.
        """
        path = paths.parse_path(key, RunSpec)
        value = getattr(self, path.section)
        if path.field is not None:
            value = getattr(value, path.field) if path.section != "trajectory" else schema.dump(value)[path.field]
        for item in path.rest:
            data = schema.dump(value)
            if isinstance(data, list) and isinstance(item, str):
                values = [row[item] for row in data]
                value = values[0] if len(values) == 1 else values
            else:
                value = data[item]
        return value

    # ------------------------------------------------------------------ objects

    @classmethod
    def from_objects(
        cls,
        robot: Robot,
        controller: Controller | None = None,
        trajectory: Trajectory | None = None,
        *,
        plant: Plant | None = None,
        sensor: Sensor | None = None,
        duration: float = 10.0,
        dt: float = 1e-3,
        control_period: float | None = None,
        initial_error: float = 0.0,
        allow_limits: bool = False,
        engine: EngineName = "auto",
        q0: Any = None,
        v0: Any = None,
        delay_periods: int = 0,
        seed: int | None = None,
    ) -> RunSpec:
        """The spec of a run built in Python from objects (what :func:`ctc.simulate` would run).

        Args:
            robot: a robot from :func:`ctc.load_robot` (the nominal model).
            controller: a built-in controller (:func:`ctc.make_controller`; None: computed torque with the
                paper's gains); its model the robot's, or another loaded robot with the same joints.
            trajectory: a built-in trajectory kind (None: the robot's default motion).
            plant: a plant from :func:`ctc.build_plant` on ``robot`` (None: the robot as loaded).
            sensor: what the controller measures (None: the exact state).
            duration: simulated time [s].
            dt: the RK4 step [s].
            control_period: the sampling period [s] (None: continuous control).
            initial_error: an offset [rad] added to q(0) on every joint.
            allow_limits: run a desired motion outside the joint limits.
            engine: "auto", "python", "kernel" or "generated".
            q0: the initial configuration (nq,) (None: on the trajectory).
            v0: the initial velocity (nv,) [rad/s] (None: on the trajectory).
            delay_periods: as ``controller.delay_periods``.
            seed: the run's seed (``simulation.seed``; None: the seed the plant was built with, else 0).

        Raises:
            InvalidConfig: an object the spec cannot describe, named: a robot not loaded by
                :func:`ctc.load_robot`, a controller of a user class, a custom trajectory kind, a plant of
                another robot.
        """
        from ctc.spec.describe import describe_objects, run_seed

        seed = run_seed(plant, seed)
        sections = describe_objects(
            robot, controller, trajectory, plant=plant, sensor=sensor, delay_periods=delay_periods, seed=seed
        )
        simulation = SimulationSpec(
            duration=duration, dt=dt, control_period=control_period, initial_error=initial_error,
            allow_limits=allow_limits, engine=engine, q0=_floats(q0), v0=_floats(v0), seed=seed,
        )  # fmt: skip
        return cls(**sections, simulation=simulation)


@functools.lru_cache(maxsize=64)
def _dumped(section: Any) -> Any:
    return schema.dump(section)


def _parsed_section(name: str, data: Any) -> Any:
    """Section ``name`` of TOML data, parsed; the same data (by its JSON text) parsed once.

    A sweep's cases share each axis value's section; the sections are frozen, so they can be shared.
    """
    try:
        text = json.dumps(data, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError):  # typed values given in Python, or NaN (refused by the parse, by key)
        return schema.parse_field(RunSpec, name, data, name)
    return _parsed_text(name, text)


@functools.lru_cache(maxsize=4096)
def _parsed_text(name: str, text: str) -> Any:
    return schema.parse_field(RunSpec, name, json.loads(text), name)


def _floats(x: Any) -> tuple[float, ...] | None:
    import numpy as np

    return None if x is None else tuple(float(v) for v in np.asarray(x, dtype=float).ravel())


def _document(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """A parsed document, checked to be a table of tables (the section named when not)."""
    if not isinstance(data, Mapping):
        raise InvalidConfig("config", f"expected a table of sections, got {type(data).__name__}")
    for name, content in data.items():
        if name in SECTIONS and not isinstance(content, Mapping):
            raise InvalidConfig(name, f"expected a table [{name}], got {content!r}")
    _no_none(data, "")
    return data


def _no_none(value: Any, key: str) -> None:
    """Refuse None anywhere in a document (TOML has none: a dict built in Python may), by dotted key."""
    if value is None:
        raise InvalidConfig(key, "expected a value, got None (TOML has no null: leave the key out)")
    if isinstance(value, Mapping):
        for k, v in value.items():
            _no_none(v, f"{key}.{k}" if key else str(k))
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            _no_none(v, f"{key}[{i}]")


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """A TOML file's document: the one reader of run configs, sweep specs and their base configs.

    Only a regular file is read (a FIFO, a device such as ``/dev/zero`` or a folder is refused,
    opened without waiting and never read), and at most :data:`ctc.budget.TOML_FILE_LIMIT` bytes
    of it; the text is UTF-8, as TOML requires.

    Raises:
        InvalidConfig: a missing, unreadable, non-regular or oversized file, or TOML syntax errors
            (the file named).
    """
    try:
        data = read_regular(path, what)
    except FileNotFoundError:
        raise InvalidConfig(str(path), f"no such {what} file") from None
    except OSError as err:
        raise InvalidConfig(str(path), f"cannot read it: {err}") from None
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as err:
        raise InvalidConfig(str(path), f"cannot read it: not UTF-8 text ({err})") from None
    except tomllib.TOMLDecodeError as err:
        raise InvalidConfig(str(path), f"not valid TOML: {err}") from None


def read_regular(path: Path, what: str) -> bytes:
    """The bytes of a regular file of at most :data:`~ctc.budget.TOML_FILE_LIMIT` bytes (never more are read).

    The one reader of small text files: configs, sweep specs, trajectory tables, summary.json.

    Raises:
        InvalidConfig: another kind of file, or a longer one.
        OSError: the file cannot be opened or read.
    """
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a FIFO opens at once, to be refused
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InvalidConfig(str(path), f"not a regular file (a {what} file is a TOML text file)")
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(TOML_FILE_LIMIT + 1) if info.st_size <= TOML_FILE_LIMIT else b""
    finally:
        os.close(fd)
    if info.st_size > TOML_FILE_LIMIT or len(data) > TOML_FILE_LIMIT:  # grown meanwhile: still read no further
        size, limit = max(info.st_size, len(data)), f"{TOML_FILE_LIMIT} bytes ({format_bytes(TOML_FILE_LIMIT)})"
        raise InvalidConfig(str(path), f"{size} bytes, more than the {limit} a {what} file may hold")
    return data


def _named(err: InvalidConfig, given: Mapping[str, Any]) -> str:
    """The path given that an error is about (the one whose canonical form starts the error's key)."""
    for key in given:
        dotted = paths.parse_path(key, RunSpec).dotted
        if err.key == dotted or dotted.startswith(err.key):
            return key
        if err.key.startswith(dotted):
            return key + err.key[len(dotted) :]  # the place inside the value given: controller.kd[1]
    return err.key
