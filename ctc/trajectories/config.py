"""Trajectories from plain dicts (a TOML config's ``[trajectory]`` table)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from numbers import Real
from typing import Any

from ctc.exceptions import InvalidConfig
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


def _number(key: str, x: Any) -> float:
    if not _is_number(x):
        raise InvalidConfig(key, f"expected a number, got {type(x).__name__} {x!r}")
    return float(x)


def _joint(key: str, x: Any, n: int) -> list[float]:
    if _is_number(x):
        return [float(x)] * n
    if not isinstance(x, list | tuple) or not all(_is_number(e) for e in x):
        raise InvalidConfig(key, f"expected a number or a list of {n} numbers (one per joint), got {x!r}")
    if len(x) != n:
        raise InvalidConfig(key, f"expected {n} values (one per joint), got {len(x)}")
    return [float(e) for e in x]


def _times(key: str, x: Any) -> list[float]:
    if not isinstance(x, list | tuple) or not all(_is_number(e) for e in x):
        raise InvalidConfig(key, f"expected a list of waypoint times [s], got {x!r}")
    return [float(e) for e in x]


def _rows(key: str, x: Any, n: int) -> list[list[float]]:
    if not isinstance(x, list | tuple):
        raise InvalidConfig(key, f"expected a list of waypoint rows (each a number or {n} numbers), got {x!r}")
    return [_joint(f"{key}[{k}]", row, n) for k, row in enumerate(x)]


def _read(key: str, kind: str, x: Any, n: int) -> Any:
    if kind == "number":
        return _number(key, x)
    if kind == "joint":
        return _joint(key, x, n)
    if kind == "times":
        return _times(key, x)
    return _rows(key, x, n)


def trajectory_from_dict(d: Mapping[str, Any], n: int, key: str = "trajectory") -> Trajectory:
    """Build a trajectory from plain parameters, as written by ``Trajectory.to_dict`` or in a TOML table.

    ``d["kind"]`` is one of ``quintic``, ``trapezoid``, ``sinusoid``, ``waypoints``, ``fourier`` (the
    keys are the constructor's arguments) or ``paper`` (:func:`paper_trajectory`, no other key,
    n = 2). A per-joint value is a number (broadcast to the n joints) or a list of n numbers;
    waypoint ``positions`` and ``velocities``, and Fourier ``sine`` and ``cosine`` (one row per
    harmonic), are lists of such rows.

    Args:
        d: the parameters.
        n: number of joints of the robot (its nv).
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
    if kind not in _SCHEMAS:
        raise InvalidConfig(f"{key}.kind", f"unknown trajectory kind {kind!r}", valid=TRAJECTORY_KINDS)
    schema = {name.rstrip("?"): (typ, name.endswith("?")) for name, typ in _SCHEMAS[kind].items()}
    valid = ["kind", *schema]
    for name in d:
        if name not in schema and name != "kind":
            raise InvalidConfig(f"{key}.{name}", f"unknown key for a {kind} trajectory", valid=valid)
    if kind == "paper":
        if n != 2:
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
