"""Run configuration: a TOML file that fully describes one simulation run.

Sections and keys (every key optional; CLI flags override the file, see :meth:`RunConfig.override`)::

    [robot]
    source = "two_link"          # URDF path, "two_link" or an example-robot-data name
    gravity = 9.8                # [m/s²] along −z; default 9.8 for two_link, else 9.81
    lock = ["panda_finger_joint1", "panda_finger_joint2"]
    package_dirs = ["/path/to/meshes"]

    [controller]
    kind = "ctc"                 # "ctc", "pd" or "pd_gravity"
    kp = 40.0                    # [1/s²]: one number, one per joint, or an nv×nv matrix
    kd = 12.6                    # [1/s]
    # or, instead of kp/kd, the specs of eq. (6): wn = 6.3246 [rad/s], zeta = 1.0

    [trajectory]
    kind = "paper"               # see ctc.trajectories: paper, quintic, trapezoid, sinusoid, waypoints

    [simulation]
    duration = 10.0              # [s]
    dt = 0.001                   # RK4 step [s]
    control_period = 0.001       # [s]: sampled (zero-order hold); omit for continuous
    initial_error = 0.0          # [rad] on every joint
    allow_limits = false         # run a desired motion outside the joint limits (warn only)
    engine = "auto"              # "kernel" (compiled), "generated", "python" (reference) or "auto"
    q0 = [0.0, 0.0]              # initial configuration (default: on the trajectory)
    v0 = [0.0, 0.0]

A relative URDF path or package folder is taken from the working folder of the run.
The resolved configuration (every default filled in, gains as K_p/K_d,
the trajectory with all its parameters, the URDF file and the package folders as
absolute paths) is written as ``config.toml`` next to the results, so
``ctc simulate --config OUT/config.toml`` repeats the run from any folder.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from ctc.exceptions import InvalidConfig
from ctc.names import ENGINES

_NUMBER = (int, float)
#: What the values inside a list may be: "str", "number", "numbers" (a number or a list of numbers).
_ITEMS = {
    "lock": "str",
    "package_dirs": "str",
    "q0": "number",
    "v0": "number",
    "kp": "numbers",
    "kd": "numbers",
    "wn": "number",
    "zeta": "number",
}
_SCHEMA: dict[str, dict[str, tuple[type | tuple[type, ...], str]]] = {
    "robot": {
        "source": (str, "a URDF path or robot name"),
        "gravity": (_NUMBER, "a number [m/s^2]"),
        "lock": (list, "a list of joint names"),
        "package_dirs": (list, "a list of folders"),
        "balance_inertia": (bool, "true or false"),
    },
    "controller": {
        "kind": (str, "a controller name"),
        "kp": ((*_NUMBER, list), "a number, a list per joint or a matrix [1/s^2]"),
        "kd": ((*_NUMBER, list), "a number, a list per joint or a matrix [1/s]"),
        "wn": ((*_NUMBER, list), "a number or a list per joint [rad/s]"),
        "zeta": ((*_NUMBER, list), "a number or a list per joint"),
        "model": (str, '"nominal", a URDF path or a robot name'),
        "friction_compensation": (str, '"model", "desired" or "none"'),
        "delay_periods": (int, "a whole number of control periods"),
    },
    "trajectory": {},  # validated by ctc.trajectories.trajectory_from_dict
    "plant": {},  # validated by ctc.runs.plant_config.check_plant_table
    "sensor": {},  # validated by ctc.runs.plant_config.check_sensor_table
    "simulation": {
        "duration": (_NUMBER, "a number of seconds"),
        "dt": (_NUMBER, "a number of seconds"),
        "control_period": (_NUMBER, "a number of seconds"),
        "initial_error": (_NUMBER, "a number of radians"),
        "allow_limits": (bool, "true or false"),
        "engine": (str, " or ".join(f'"{e}"' for e in ENGINES)),
        "q0": (list, "a list of numbers"),
        "v0": (list, "a list of numbers"),
        "seed": (int, "an integer >= 0"),
    },
}

#: The sections that hold a whole table (checked by their own code), and the RunConfig field of each.
_TABLES = ("trajectory", "plant", "sensor")


#: The two ways to give the PD gains: K_p, K_d themselves, or eq. (6)'s natural frequency and damping.
GAIN_KEYS, SPEC_KEYS = ("kp", "kd"), ("wn", "zeta")


def check_one_gain_kind(values: Mapping[str, Any]) -> None:
    """Refuse kp/kd together with wn/zeta in one source (a file, or the values of one override).

    Raises:
        InvalidConfig: both kinds given; the keys given are named.
    """
    given = [k for k in (*GAIN_KEYS, *SPEC_KEYS) if values.get(k) is not None]
    if set(given) & set(GAIN_KEYS) and set(given) & set(SPEC_KEYS):
        raise InvalidConfig("controller", f"give either kp/kd or wn/zeta, not both (got {', '.join(given)})")


@dataclass
class RunConfig:
    """Everything that defines a run; ``None`` means "the default for this robot".

    Raises:
        InvalidConfig: kp or kd given together with wn or zeta (the keys are named).
    """

    source: str = "two_link"
    gravity: float | None = None
    lock: list[str] = field(default_factory=list)
    package_dirs: list[str] = field(default_factory=list)
    balance_inertia: bool = False
    kind: str = "ctc"
    kp: Any = None
    kd: Any = None
    wn: Any = None
    zeta: Any = None
    trajectory: dict | None = None
    duration: float = 10.0
    dt: float = 1e-3
    control_period: float | None = None
    initial_error: float = 0.0
    allow_limits: bool = False
    engine: str = "auto"
    q0: list[float] | None = None
    v0: list[float] | None = None
    plant: dict | None = None
    sensor: dict | None = None
    model: str | None = None
    friction_compensation: str | None = None
    delay_periods: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        """Refuse both kinds of gains at once, a negative seed or delay."""
        check_one_gain_kind(vars(self))
        for key, value in (("simulation.seed", self.seed), ("controller.delay_periods", self.delay_periods)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise InvalidConfig(key, f"expected a whole number >= 0, got {value!r}")

    def override(self, **values: Any) -> RunConfig:
        """A copy with the values given (not None) over this configuration: CLI flags over a file.

        A value given replaces the same setting. The gains come one kind at a time: any of
        kp/kd given drops this configuration's wn/zeta, any of wn/zeta drops its kp/kd; the
        other half of the kind given comes from this configuration (else kp 40, kd 12.6;
        wn and zeta must then be both there).

        Args:
            **values: settings by field name; None means "not given".

        Raises:
            InvalidConfig: an unknown setting, or kp/kd given together with wn/zeta.
        """
        known = {f.name for f in fields(self)}
        for key in values:
            if key not in known:
                raise InvalidConfig(key, "unknown setting", valid=sorted(known))
        given = {k: v for k, v in values.items() if v is not None}
        check_one_gain_kind(given)
        merged = {f.name: getattr(self, f.name) for f in fields(self)}
        for kind, other in ((GAIN_KEYS, SPEC_KEYS), (SPEC_KEYS, GAIN_KEYS)):
            if given.keys() & set(kind):
                merged.update(dict.fromkeys(other))
        merged.update(given)
        return RunConfig(**merged)


def _is_number(value: Any) -> bool:
    return isinstance(value, _NUMBER) and not isinstance(value, bool)


def check_finite_numbers(path: str, value: Any, *, floats: bool = True) -> None:
    """Refuse a number anywhere in ``value`` (nested lists and tables) that is not a finite float.

    Integers beyond the float range (TOML allows them) count as not finite.

    Args:
        path: the dotted key path of ``value``.
        value: the parsed value.
        floats: also refuse NaN and infinite floats (False: only integers too large for a float,
            where the next layer names non-finite floats itself).

    Raises:
        InvalidConfig: the dotted key path (with list indices) of the first such number.
    """
    if isinstance(value, dict):
        for key, item in value.items():
            check_finite_numbers(f"{path}.{key}", item, floats=floats)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            check_finite_numbers(f"{path}[{i}]", item, floats=floats)
    elif isinstance(value, int) and not isinstance(value, bool):
        try:
            float(value)
        except OverflowError:
            digits = len(str(abs(value)))
            raise InvalidConfig(
                path, f"expected a number within the float range, got an integer of {digits} digits"
            ) from None
    elif floats and isinstance(value, float) and not math.isfinite(value):
        raise InvalidConfig(path, f"expected a finite number, got {value!r}")


def _check_items(path: str, value: list, items: str) -> None:
    """The values inside a list: all strings, all numbers, or numbers and lists of numbers (matrix rows)."""
    for i, item in enumerate(value):
        ok = (
            isinstance(item, str)
            if items == "str"
            else _is_number(item) or (items == "numbers" and isinstance(item, list) and all(map(_is_number, item)))
        )
        if not ok:
            what = {"str": "a string", "number": "a number", "numbers": "a number or a list of numbers"}[items]
            raise InvalidConfig(f"{path}[{i}]", f"expected {what}, got {type(item).__name__} {item!r}")


def _check_type(path: str, value: Any, types, what: str) -> None:
    if (isinstance(value, bool) and types is not bool) or not isinstance(value, types):
        raise InvalidConfig(path, f"expected {what}, got {type(value).__name__} {value!r}")
    key = path.rsplit(".", 1)[-1]
    if isinstance(value, list) and key in _ITEMS:
        _check_items(path, value, _ITEMS[key])
    check_finite_numbers(path, value)


def config_from_dict(data: dict) -> RunConfig:
    """Validate a parsed TOML document and build the :class:`RunConfig`.

    Raises:
        InvalidConfig: an unknown section or key (the key path and valid keys are
            named), or a value of the wrong type.
    """
    values: dict[str, Any] = {}
    for section, content in data.items():
        if section not in _SCHEMA:
            raise InvalidConfig(section, "unknown section", valid=sorted(_SCHEMA))
        if not isinstance(content, dict):
            raise InvalidConfig(section, f"expected a table [{section}], got {content!r}")
        if section == "trajectory":
            if "kind" in content and not isinstance(content["kind"], str):
                kind = content["kind"]
                raise InvalidConfig(
                    "trajectory.kind", f"expected a trajectory name, got {type(kind).__name__} {kind!r}"
                )
            check_finite_numbers("trajectory", content, floats=False)
            values["trajectory"] = dict(content)
            continue
        if section in ("plant", "sensor"):
            from ctc.runs.plant_config import check_plant_table, check_sensor_table

            check_finite_numbers(section, content)
            values[section] = (check_plant_table if section == "plant" else check_sensor_table)(content)
            continue
        for key, value in content.items():
            path = f"{section}.{key}"
            if key not in _SCHEMA[section]:
                raise InvalidConfig(path, "unknown key", valid=[f"{section}.{k}" for k in _SCHEMA[section]])
            types, what = _SCHEMA[section][key]
            _check_type(path, value, types, what)
            values[key] = value
    return RunConfig(**values)


def load_config(path: str | Path) -> RunConfig:
    """Read and validate a TOML run configuration.

    Raises:
        InvalidConfig: missing file, TOML syntax error, unknown keys, wrong types.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InvalidConfig(str(path), "no such config file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidConfig(str(path), f"cannot read it: {err}") from None
    except tomllib.TOMLDecodeError as err:
        raise InvalidConfig(str(path), f"not valid TOML: {err}") from None
    return config_from_dict(data)


def config_to_toml(cfg: RunConfig) -> str:
    """The configuration as TOML text (keys whose value is None are left out)."""
    import tomli_w

    doc: dict[str, dict] = {}
    for section, keys in _SCHEMA.items():
        if section in _TABLES:
            table = getattr(cfg, section)
            if table:
                doc[section] = table
            continue
        table = {k: getattr(cfg, k) for k in keys if getattr(cfg, k) is not None}
        if table:
            doc[section] = table
    return tomli_w.dumps(doc)
