"""Trajectories from plain dicts (a TOML config's ``[trajectory]`` table)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from numbers import Real
from typing import TYPE_CHECKING, Any

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.names import TRAJECTORY_KINDS
from ctc.trajectories.base import Trajectory
from ctc.trajectories.data import DataTrajectory
from ctc.trajectories.fourier import Fourier
from ctc.trajectories.quintic import Quintic
from ctc.trajectories.sinusoid import Sinusoid, paper_trajectory
from ctc.trajectories.spline import INTERPOLATIONS, WaypointSpline
from ctc.trajectories.task import TASK_TRAJECTORIES, TaskTrajectory
from ctc.trajectories.timing import LIMIT_KEYS, TIMINGS, Timing
from ctc.trajectories.trapezoid import Trapezoid
from ctc.trajectories.waypoints import Waypoints

if TYPE_CHECKING:
    from ctc.robot import Robot

# What each kind's keys hold: "number", "joint" (a number or n numbers), "times" (K numbers),
# "rows" (K rows, each a number or n numbers), "text" (a string), "limit" ("urdf", a number or n numbers).
# Task kinds: "pose" (3 or 6 numbers), "start" ("current" or a pose), "poses" (a list of poses).
# Required keys first, then (after "?") optional ones.
_TIMING_KEYS = {"timing?": "text", **{f"{key}?": "limit" for key in LIMIT_KEYS}}
_SCHEMAS: dict[str, dict[str, str]] = {
    "quintic": {"q_start": "joint", "q_end": "joint", "duration": "number", "t_start?": "number"},
    "trapezoid": {"q_start": "joint", "q_end": "joint", "v_max": "joint", "a_max": "joint", "t_start?": "number"},
    "sinusoid": {"amplitude": "joint", "frequency_hz": "joint", "phase?": "joint", "offset?": "joint"},
    "waypoints": {
        "positions": "rows", "times?": "times", "interpolation?": "text", "velocities?": "rows", **_TIMING_KEYS,
    },
    "data": {
        "file?": "text", "sha256?": "text", "t?": "times", "q?": "rows", "v?": "rows", "a?": "rows",
        "smoothing?": "number", **_TIMING_KEYS,
    },
    "fourier": {"period": "number", "sine": "rows", "cosine": "rows", "offset?": "joint"},
    "paper": {},
    # task space (ctc.trajectories.task): poses [x, y, z(, rx, ry, rz)], start "current" or a pose
    "task_line": {"end": "pose", "duration": "number", "start?": "start", "t_start?": "number"},
    "task_circle": {
        "center": "pose", "normal": "pose", "radius": "number", "duration": "number", "turns?": "number",
        "start?": "start", "t_start?": "number",
    },
    "task_waypoints": {"poses": "poses", "times": "times", "start?": "start"},
    "task_data": {"file?": "text", "t?": "times", "poses?": "poses"},
}  # fmt: skip


def _timing(kind: str | None, limits: dict[str, Any]) -> Timing | None:
    """The timing of a table's ``timing`` and limit keys (limits without a timing refused by key)."""
    if kind is None:
        for key, value in limits.items():
            if value is not None:
                raise InvalidConfig(f"trajectory.{key}", "a limit times a path: give timing too", valid=TIMINGS)
        return None
    if kind not in TIMINGS:
        raise InvalidConfig("trajectory.timing", f"unknown timing {kind!r}", valid=TIMINGS)
    return Timing.of(kind, **limits)


def _waypoints(
    positions: Any,
    times: Any = None,
    interpolation: str | None = None,
    velocities: Any = None,
    timing: str | None = None,
    **limits: Any,
) -> Trajectory:
    """Waypoints: the C² spline by default; the quintic pieces by name, or for a table with velocities.

    A table ctc wrote before ``interpolation`` existed always holds ``velocities`` (it saved the quintic pieces'
    knot velocities): it keeps meaning the quintic pieces.
    """
    if interpolation is None:
        interpolation = "quintic_pieces" if velocities is not None else INTERPOLATIONS[0]
    if interpolation not in INTERPOLATIONS:
        raise InvalidConfig(
            "trajectory.interpolation", f"unknown interpolation {interpolation!r}", valid=INTERPOLATIONS
        )
    if interpolation == "quintic_pieces":
        if timing is not None:
            raise InvalidConfig("trajectory.timing", "the quintic pieces stop at every waypoint; a timing takes "
                                "interpolation 'spline' (the default)")  # fmt: skip
        _timing(None, limits)
        if times is None:
            raise InvalidConfig("trajectory.times", "missing, required for the quintic pieces")
        return Waypoints(times, positions, velocities)
    if velocities is not None:
        raise InvalidConfig("trajectory.velocities", f"waypoint velocities are the quintic pieces' (interpolation "
                            f"'quintic_pieces'); the {interpolation} chooses its own")  # fmt: skip
    return WaypointSpline(times, positions, interpolation, _timing(timing, limits))


def _data(
    file: str | None = None,
    sha256: str | None = None,
    t: Any = None,
    q: Any = None,
    v: Any = None,
    a: Any = None,
    smoothing: float | None = None,
    timing: str | None = None,
    **limits: Any,
) -> Trajectory:
    """Data: a table file (``file``, ``sha256``) or inline samples (``t``, ``q``, ``v``, ``a``)."""
    if (file is None) == (q is None):
        raise InvalidConfig("trajectory.file", "give a table file, or the samples t and q (not both)")
    if file is not None:
        for key, value in (("t", t), ("v", v), ("a", a)):
            if value is not None:
                raise InvalidConfig(f"trajectory.{key}", "samples come from the file: leave this key out")
    elif sha256 is not None:
        raise InvalidConfig("trajectory.sha256", "the hash of a table file: give file too")
    return DataTrajectory(t, q, v, a, smoothing=smoothing, timing=_timing(timing, limits), file=file, sha256=sha256)


_BUILDERS: dict[str, Callable[..., Trajectory]] = {
    "quintic": Quintic,
    "trapezoid": Trapezoid,
    "sinusoid": Sinusoid,
    "waypoints": _waypoints,
    "data": _data,
    "fourier": Fourier,
    **TASK_TRAJECTORIES,
}

if tuple(_SCHEMAS) != TRAJECTORY_KINDS:  # the vocabulary (ctc.names, read by the CLI's help) and the readers agree
    raise RuntimeError(f"ctc.names.TRAJECTORY_KINDS {TRAJECTORY_KINDS} differs from the readers {tuple(_SCHEMAS)}")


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


def _text(key: str, x: Any) -> str:
    if not isinstance(x, str):
        raise InvalidConfig(key, f"expected a string, got {type(x).__name__} {x!r}")
    return x


def _limit(key: str, x: Any, n: int | None) -> str | float | list[float]:
    if isinstance(x, str):
        return x  # "urdf", or refused by name (Timing)
    return _joint(key, x, None if n is None or _is_number(x) else n)


def _pose(key: str, x: Any) -> list[float]:
    if not isinstance(x, list | tuple) or not all(_is_number(e) for e in x):
        raise InvalidConfig(key, f"expected a pose [x, y, z] or [x, y, z, rx, ry, rz] ([m], [rad]), got {x!r}")
    return [_float(key, e) for e in x]


def _read(key: str, kind: str, x: Any, n: int | None) -> Any:
    if kind == "pose":
        return _pose(key, x)
    if kind == "start":
        return x if isinstance(x, str) else _pose(key, x)
    if kind == "poses":
        if not isinstance(x, list | tuple):
            raise InvalidConfig(key, f"expected a list of poses, got {x!r}")
        return [_pose(f"{key}[{k}]", row) for k, row in enumerate(x)]
    if kind == "number":
        return _number(key, x)
    if kind == "joint":
        return _joint(key, x, n)
    if kind == "times":
        return _times(key, x)
    if kind == "text":
        return _text(key, x)
    if kind == "limit":
        return _limit(key, x, n)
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

    ``d["kind"]`` is one of ``quintic``, ``trapezoid``, ``sinusoid``, ``fourier`` (the keys are the
    constructor's arguments), ``waypoints`` (:class:`~ctc.trajectories.spline.WaypointSpline` by default,
    :class:`~ctc.trajectories.waypoints.Waypoints` for ``interpolation = "quintic_pieces"`` or a table with
    ``velocities``), ``data`` (:class:`~ctc.trajectories.data.DataTrajectory`: a ``file`` or samples ``t``,
    ``q``) or ``paper`` (:func:`paper_trajectory`, no other key, n = 2). A per-joint value is a number
    (broadcast to the n joints) or a list of n numbers; waypoint ``positions`` and ``velocities``, and
    Fourier ``sine`` and ``cosine`` (one row per harmonic), are lists of such rows. ``timing`` and the
    ``*_limit`` keys time a waypoint or data path (:class:`~ctc.trajectories.timing.Timing`).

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
        if typ == "joint" or (typ == "limit" and isinstance(out[key], list)):
            out[key] = out[key][0]
        elif typ == "rows":
            out[key] = [row[0] for row in out[key]]
    return out


def _spread(trajectory: Trajectory, nv: int) -> Trajectory:
    """Itself, or a one-joint trajectory's values on every joint (a data table's joints are its own)."""
    from ctc.exceptions import InvalidSimulation

    if trajectory.kind == "data" or trajectory.n == nv or isinstance(trajectory, TaskTrajectory):
        return trajectory
    if trajectory.n == 1 and trajectory.kind in _BUILDERS:
        return trajectory_from_dict(_squeeze(trajectory.kind, trajectory.to_dict()), nv)
    if trajectory.kind in _BUILDERS:
        trajectory_from_dict(trajectory.to_dict(), nv)  # names the first per-joint key of another length
    raise InvalidSimulation(f"trajectory has {trajectory.n} joints, the robot has nv = {nv}")


def trajectory_for(trajectory: Trajectory, robot: Robot) -> Trajectory:
    """The trajectory for ``robot``: a one-joint trajectory's values on every joint, then built for the robot.

    Building (:meth:`Trajectory.for_robot`) matches a data table's columns to the robot's joints and times a path
    for its limits; the other kinds are themselves.

    Raises:
        InvalidSimulation: a trajectory of another number of joints.
        InvalidData: a data table whose columns do not fit the robot (file and column named).
        InvalidTrajectory: limits a timed path cannot keep.
    """
    from ctc.exceptions import InvalidSimulation

    built = _spread(trajectory, robot.nv).for_robot(robot)
    if built.n != robot.nv:
        raise InvalidSimulation(f"trajectory has {built.n} joints, the robot has nv = {robot.nv}")
    return built
