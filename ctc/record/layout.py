"""The layout of a record file: its fields in order, their units, and the column names that carry both.

Every record file (``record.parquet``, ``record.csv``, ``record.npz``: :mod:`ctc.record.result`) has the
same columns: ``t [s]``; ``q_*`` (nq configuration entries); ``v_*``, then ``q_des_*`` (nq),
``v_des_*``, ``a_des_*``, ``tau_*``, ``e_*``, ``e_dot_*`` (nv each); then, when the run has them,
``a_*`` (the plant's acceleration), ``tau_cmd_*`` (the controller's command, where limits, a lag or
a delay make it differ from the applied ``tau_*``), ``q_meas_*`` and ``v_meas_*`` (what a sensor
model measured); for a robot with continuous joints, ``position_*`` and ``position_des_*``
(one position per degree of freedom, a continuous joint's the angle atan2(sin, cos) unwrapped
along the run: :func:`dof_positions`); and for a task-space run the frame's desired and actual pose
and its error, ``x_des_*``, ``x_*``, ``ex_*`` (x, y, z [m]; rx, ry, rz [rad]: :data:`POSE_AXES`).
Units follow each joint: rad, rad/s, rad/s^2, N m for revolute and continuous joints; m, m/s, m/s^2,
N for prismatic ones; a continuous joint's two configuration entries (``cos``, ``sin``: ``q_name[0]``,
``q_name[1]``) are unitless (``[1]``).

:func:`layout_from_header` takes the joint names from a header's ``q_*`` and ``v_*`` blocks and
then requires every column to be exactly the one :func:`record_columns` makes, so a joint named
``des_k`` or ``a,b`` reads back as it was written.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Record fields in file order, with their dimension ("q" = nq, "v" = nv) and quantity (which sets the unit).
FIELDS: tuple[tuple[str, str, str], ...] = (
    ("q", "q", "config"),
    ("v", "v", "velocity"),
    ("q_des", "q", "config"),
    ("v_des", "v", "velocity"),
    ("a_des", "v", "acceleration"),
    ("tau", "v", "effort"),
    ("e", "v", "position"),
    ("e_dot", "v", "velocity"),
)

#: Fields a record holds when the run has them, after :data:`FIELDS` in the file: the plant's acceleration,
#: the controller's command (when limits, a lag or a delay make it differ from the applied torque ``tau``)
#: and the measured signals (with a sensor model).
OPTIONAL_FIELDS: tuple[tuple[str, str, str], ...] = (
    ("a", "v", "acceleration"),
    ("tau_cmd", "v", "effort"),
    ("q_meas", "q", "config"),
    ("v_meas", "v", "velocity"),
    ("position", "v", "position"),
    ("position_des", "v", "position"),
    ("x_des", "x", "pose"),
    ("x", "x", "pose"),
    ("ex", "x", "pose"),
)

#: The columns of a frame's pose (a task-space run's ``x_des_*``, ``x_*``, ``ex_*``): position [m], rotation
#: vector [rad] (the error ``ex``: p_des − p and log₃(R_des Rᵀ), world frame).
POSE_AXES: tuple[tuple[str, str], ...] = (
    ("x", "m"),
    ("y", "m"),
    ("z", "m"),
    ("rx", "rad"),
    ("ry", "rad"),
    ("rz", "rad"),
)

#: The unit of each quantity for a revolute (or continuous) and a prismatic degree of freedom.
UNITS: dict[str, tuple[str, str]] = {
    "position": ("rad", "m"),
    "velocity": ("rad/s", "m/s"),
    "acceleration": ("rad/s^2", "m/s^2"),
    "effort": ("N m", "N"),
}


def record_columns(
    q_names: Sequence[str],
    v_names: Sequence[str],
    q_units: Sequence[str] | None = None,
    prismatic: Sequence[bool] | None = None,
    fields: Sequence[tuple[str, str, str]] = FIELDS,
) -> list[str]:
    """The CSV column names with units, in file order.

    Args:
        q_names: configuration entry names (nq).
        v_names: degree-of-freedom names (nv).
        q_units: the unit of each configuration entry ("rad", "m", "1"); default all "rad".
        prismatic: per degree of freedom, True for a prismatic joint (m, m/s, N); default none.
        fields: the fields present, in file order.
    """
    q_units = list(q_units) if q_units is not None else ["rad"] * len(q_names)
    prismatic = list(prismatic) if prismatic is not None else [False] * len(v_names)
    cols = ["t [s]"]
    for name, dim, quantity in fields:
        if dim == "x":
            cols += [f"{name}_{axis} [{unit}]" for axis, unit in POSE_AXES]
        elif dim == "q":
            cols += [f"{name}_{n} [{u}]" for n, u in zip(q_names, q_units, strict=True)]
        else:
            cols += [f"{name}_{n} [{UNITS[quantity][p]}]" for n, p in zip(v_names, prismatic, strict=True)]
    return cols


def _unit_of(column: str) -> tuple[str, str]:
    """(name without the unit, unit) of ``"<name> [<unit>]"``."""
    if not column.endswith("]") or " [" not in column:
        raise ValueError(f"column {column!r} has no unit in brackets")
    cut = column.rindex(" [")
    return column[:cut], column[cut + 2 : -1]


@dataclass(frozen=True)
class RecordLayout:
    """What a record's header says: the entry names, their units and the fields present, in order."""

    q_names: list[str]
    v_names: list[str]
    q_units: list[str]
    prismatic: list[bool]
    fields: tuple[tuple[str, str, str], ...]


def layout_from_header(header: Sequence[str]) -> RecordLayout:
    """The layout of a record's header (the inverse of :func:`record_columns`).

    The ``q_*`` block right after ``t [s]`` (its units rad, m or 1) gives nq and the names; then
    every choice of optional fields that fits the column count is tried, and the header must be
    exactly the one :func:`record_columns` makes for it.

    Raises:
        ValueError: the header is not one :func:`record_columns` makes (the first column that
            differs is named).
    """
    if not header or header[0] != "t [s]":
        raise ValueError(f"expected the first column 't [s]', got {header[0] if header else 'none'!r}")
    nq = 0
    while 1 + nq < len(header) and header[1 + nq].startswith("q_") and header[1 + nq].endswith(("[rad]", "[m]", "[1]")):
        nq += 1
    if nq == 0:
        raise ValueError("no 'q_* [rad]' columns after 't [s]': no ctc record")
    q_parts = [_unit_of(c) for c in header[1 : 1 + nq]]
    q_names, q_units = [n[len("q_") :] for n, _ in q_parts], [u for _, u in q_parts]
    first_error = "no choice of fields fits"
    for mask in range(1 << len(OPTIONAL_FIELDS)):
        fields = FIELDS + tuple(f for i, f in enumerate(OPTIONAL_FIELDS) if mask >> i & 1)
        n_q_fields = sum(1 for f in fields if f[1] == "q")
        n_x_fields = sum(1 for f in fields if f[1] == "x")
        columns = len(header) - 1 - n_q_fields * nq - n_x_fields * len(POSE_AXES)
        nv, rest = divmod(columns, len(fields) - n_q_fields - n_x_fields)
        if rest or nv <= 0:
            continue
        try:
            v_parts = [_unit_of(c) for c in header[1 + nq : 1 + nq + nv]]
        except ValueError as err:
            first_error = str(err)
            continue
        v_names = [n[len("v_") :] for n, _ in v_parts]
        prismatic = [u == "m/s" for _, u in v_parts]
        expected = record_columns(q_names, v_names, q_units, prismatic, fields)
        differs = next(((k, got, want) for k, (got, want) in enumerate(zip(header, expected, strict=True))
                        if got != want), None)  # fmt: skip
        if differs is None:
            return RecordLayout(q_names, v_names, q_units, prismatic, fields)
        k, got, want = differs
        first_error = f"column {k + 1} is {got!r}, expected {want!r}"
    raise ValueError(f"{len(header)} columns with nq = {nq}: {first_error}")


def names_from_header(header: Sequence[str]) -> tuple[list[str], list[str]]:
    """The configuration and velocity names of a record's header (see :func:`layout_from_header`)."""
    layout = layout_from_header(header)
    return layout.q_names, layout.v_names


def dof_positions(q: np.ndarray, q_units: Sequence[str]) -> np.ndarray:
    """One position per degree of freedom [rad | m], shape (N, nv), from configurations q, shape (N, nq).

    A continuous joint's two entries (cos, sin; unit "1") become its angle atan2(sin, cos), unwrapped
    along the rows (so a wheel turning on reads 4π, not 0); every other entry is its own position.
    Entries are in Pinocchio's order, a continuous joint's pair next to each other.
    """
    q = np.asarray(q, dtype=float)
    columns, k = [], 0
    while k < len(q_units):
        if q_units[k] == "1":
            columns.append(np.unwrap(np.arctan2(q[:, k + 1], q[:, k])) if len(q) else q[:, k])
            k += 2
        else:
            columns.append(q[:, k])
            k += 1
    return np.stack(columns, axis=1) if columns else np.zeros((len(q), 0))
