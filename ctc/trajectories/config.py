"""Trajectories from plain dicts (a TOML config's ``[trajectory]`` table)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from numbers import Real
from typing import Any

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.trajectories.base import Trajectory
from ctc.trajectories.fourier import Fourier
from ctc.trajectories.quintic import Quintic
from ctc.trajectories.sinusoid import Sinusoid, paper_trajectory
from ctc.trajectories.trapezoid import Trapezoid
from ctc.trajectories.waypoints import Waypoints

# What each kind's keys hold: "number", "joint" (a number or n numbers), "times" (K numbers),
# "rows" (K rows, each a number or n numbers). Required keys first, then (after "?") optional ones.
_SCHEMAS: dict[str, dict[str, str]] = {
    "quintic": {"q_start": "joint", "q_end": "joint", "duration": "number", "t_start?": "number"},
    "trapezoid": {"q_start": "joint", "q_end": "joint", "v_max": "joint", "a_max": "joint", "t_start?": "number"},
    "sinusoid": {"amplitude": "joint", "frequency_hz": "joint", "phase?": "joint", "offset?": "joint"},
    "waypoints": {"times": "times", "positions": "rows", "velocities?": "rows"},
    "fourier": {"period": "number", "sine": "rows", "cosine": "rows", "offset?": "joint"},
    "paper": {},
}
_BUILDERS: dict[str, Callable[..., Trajectory]] = {
    "quintic": Quintic,
    "trapezoid": Trapezoid,
    "sinusoid": Sinusoid,
    "waypoints": Waypoints,
    "fourier": Fourier,
}

#: The accepted values of the "kind" key.
TRAJECTORY_KINDS = tuple(_SCHEMAS)


def _is_number(x: Any) -> bool:
    return isinstance(x, Real) and not isinstance(x, bool)


def _float(key: str, x: Any) -> float:
    """A TOML number as a float (an integer beyond the float range refused by key)."""
    try:
        return float(x)
    except OverflowError:
        digits = len(str(abs(int(x))))
        raise InvalidConfig(
            key, f"expected a number within the float range, got an integer of {digits} digits"
        ) from None


def _number(key: str, x: Any) -> float:
    if not _is_number(x):
        raise InvalidConfig(key, f"expected a number, got {type(x).__name__} {x!r}")
    return _float(key, x)


def _joint(key: str, x: Any, n: int | None) -> float | list[float]:
    if _is_number(x):
        return _float(key, x) if n is None else [_float(key, x)] * n
    if not isinstance(x, list | tuple) or not all(_is_number(e) for e in x):
        raise InvalidConfig(key, f"expected a number or a list of {n} numbers (one per joint), got {x!r}")
    if n is not None and len(x) != n:
        raise InvalidConfig(key, f"expected {n} values (one per joint), got {len(x)}")
    return [_float(key, e) for e in x]


def _times(key: str, x: Any) -> list[float]:
    if not isinstance(x, list | tuple) or not all(_is_number(e) for e in x):
        raise InvalidConfig(key, f"expected a list of waypoint times [s], got {x!r}")
    return [_float(key, e) for e in x]


def _rows(key: str, x: Any, n: int | None) -> list[list[float]]:
    if not isinstance(x, list | tuple):
        raise InvalidConfig(key, f"expected a list of waypoint rows (each a number or {n or 'n'} numbers), got {x!r}")
    rows = [_joint(f"{key}[{k}]", row, n) for k, row in enumerate(x)]
    return [row if isinstance(row, list) else [row] for row in rows]  # n None: a number is a row of one joint


def _read(key: str, kind: str, x: Any, n: int | None) -> Any:
    if kind == "number":
        return _number(key, x)
    if kind == "joint":
        return _joint(key, x, n)
    if kind == "times":
        return _times(key, x)
    return _rows(key, x, n)


def trajectory_from_toml(value: Any, key: str = "trajectory") -> Trajectory:
    """The trajectory of a ``[trajectory]`` table (its kind and the kind's keys), a typed one kept as it is.

    One number for every joint stays one number: the trajectory then has one joint, spread over a robot's
    joints when a run is built (:func:`trajectory_for`).

    Raises:
        InvalidConfig: not a table, an unknown kind or key, a value of the wrong type.
        InvalidTrajectory: values the kind refuses.
    """
    if isinstance(value, Trajectory):
        return value
    try:
        return trajectory_from_dict(value, None, key)
    except InvalidTrajectory as err:
        raise InvalidTrajectory(f"config {key!r}: {err}") from err


def trajectory_from_dict(d: Mapping[str, Any], n: int | None, key: str = "trajectory") -> Trajectory:
    """Build a trajectory from plain parameters, as written by ``Trajectory.to_dict`` or in a TOML table.

    ``d["kind"]`` is one of ``quintic``, ``trapezoid``, ``sinusoid``, ``waypoints``, ``fourier`` (the
    keys are the constructor's arguments) or ``paper`` (:func:`paper_trajectory`, no other key,
    n = 2). A per-joint value is a number (broadcast to the n joints) or a list of n numbers;
    waypoint ``positions`` and ``velocities``, and Fourier ``sine`` and ``cosine`` (one row per
    harmonic), are lists of such rows.

    Args:
        d: the parameters.
        n: number of joints of the robot (its nv); None: as many as the values give (one number for every
            joint makes a trajectory of one joint, which :func:`trajectory_for` spreads over a robot's joints).
        key: the dotted path of ``d`` in the config, used in messages.

    Returns:
        the trajectory; ``trajectory_from_dict(t.to_dict(), t.n) == t`` for every trajectory t.

    Raises:
        InvalidConfig: not a table, unknown or missing kind, unknown key (the valid keys are
            listed), missing required key, wrong type, or a list not of length n.
        InvalidTrajectory: values of the right types that the kind refuses (non-finite,
            non-positive duration or limit, times not increasing ...).
    """
    if not isinstance(d, Mapping):
        raise InvalidConfig(key, f"expected a table of trajectory parameters, got {type(d).__name__}")
    if "kind" not in d:
        raise InvalidConfig(f"{key}.kind", "missing: say which trajectory", valid=TRAJECTORY_KINDS)
    kind = d["kind"]
    if not isinstance(kind, str):
        raise InvalidConfig(f"{key}.kind", f"expected a trajectory name, got {type(kind).__name__} {kind!r}")
    if kind not in _SCHEMAS:
        raise InvalidConfig(f"{key}.kind", f"unknown trajectory kind {kind!r}", valid=TRAJECTORY_KINDS)
    schema = {name.rstrip("?"): (typ, name.endswith("?")) for name, typ in _SCHEMAS[kind].items()}
    valid = ["kind", *schema]
    for name in d:
        if name not in schema and name != "kind":
            raise InvalidConfig(f"{key}.{name}", f"unknown key for a {kind} trajectory", valid=valid)
    if kind == "paper":
        if n is not None and n != 2:
            raise InvalidConfig(
                f"{key}.kind", f"the paper trajectory is for the two-link arm: expected n = 2 joints, got {n}"
            )
        return paper_trajectory()
    args = {}
    for name, (typ, optional) in schema.items():
        if name not in d:
            if optional:
                continue
            raise InvalidConfig(f"{key}.{name}", f"missing, required for a {kind} trajectory", valid=valid)
        args[name] = _read(f"{key}.{name}", typ, d[name], n)
    if kind == "sinusoid":
        args["n"] = n
    return _BUILDERS[kind](**args)


def trajectory_keys() -> tuple[str, ...]:
    """Every key a ``[trajectory]`` table may hold, of any kind ("kind" first)."""
    keys = {name.rstrip("?"): None for schema in _SCHEMAS.values() for name in schema}
    return ("kind", *keys)


def _squeeze(kind: str, table: dict[str, Any]) -> dict[str, Any]:
    """A one-joint trajectory's table with each per-joint value as one number (for every joint)."""
    out = dict(table)
    for name, typ in _SCHEMAS[kind].items():
        key = name.rstrip("?")
        if key not in out:
            continue
        if typ == "joint":
            out[key] = out[key][0]
        elif typ == "rows":
            out[key] = [row[0] for row in out[key]]
    return out


def trajectory_for(trajectory: Trajectory, nv: int) -> Trajectory:
    """The trajectory for a robot of nv joints: itself, or a one-joint trajectory's values on every joint.

    Raises:
        InvalidSimulation: a trajectory of another number of joints.
    """
    from ctc.exceptions import InvalidSimulation

    if trajectory.n == nv:
        return trajectory
    if trajectory.n == 1 and trajectory.kind in _BUILDERS:
        return trajectory_from_dict(_squeeze(trajectory.kind, trajectory.to_dict()), nv)
    if trajectory.kind in _BUILDERS:
        trajectory_from_dict(trajectory.to_dict(), nv)  # names the first per-joint key of another length
    raise InvalidSimulation(f"trajectory has {trajectory.n} joints, the robot has nv = {nv}")
