"""Motion tables: a CSV or Parquet file of times and joint columns, read, hashed and matched to a robot's joints.

A table holds a time column ``t`` (or ``t [s]``) and, per joint of the robot, its position under one of the
names ctc's own records use (``q_<joint> [rad]``; a continuous joint's ``q_<joint>[0] [1]``,
``q_<joint>[1] [1]``, its cosine and sine) or the bare joint name (``<joint>``), and optionally its velocity
``v_<joint>`` and acceleration ``a_<joint>``. A unit in brackets after a blank is checked: [s]; [rad], [rad/s],
[rad/s^2] for revolute and continuous joints, [m], [m/s], [m/s^2] for prismatic ones; without one these units
are meant. A ctc record (``record.parquet``, ``record.csv``, ``record.npz``) is a table: its ``q``, ``v`` and
plant's ``a`` columns are the motion, its other columns (``q_des``, ``tau``, ``e`` ...) are left aside.

:func:`read_motion_table` reads and hashes a file (no robot needed); :func:`joint_columns` matches its columns
to a robot's joints, in the robot's order, continuous joints unwrapped. Every refusal is an
:class:`~ctc.exceptions.InvalidData` naming the file and the column, row or joint.
"""

from __future__ import annotations

import csv
import hashlib
import io
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ctc.exceptions import CtcError, InvalidData

if TYPE_CHECKING:
    from ctc.robot import Robot

__all__ = ["TABLE_SUFFIXES", "JointColumns", "MotionTable", "joint_columns", "read_motion_table", "sha256_of"]

#: The file suffixes a motion table may have.
TABLE_SUFFIXES = (".csv", ".parquet", ".npz")
#: Units accepted per quantity, for a revolute (or continuous) and a prismatic joint.
_UNITS = {
    "q": (("rad",), ("m",)),
    "v": (("rad/s",), ("m/s",)),
    "a": (("rad/s^2", "rad/s²", "rad/s2"), ("m/s^2", "m/s²", "m/s2")),
}


@dataclass(frozen=True, eq=False)
class MotionTable:
    """A table as read from its file.

    Attributes:
        path: the file, absolute.
        sha256: the SHA-256 of its bytes (hex).
        names: the column names as written (with their units), shape (C,).
        columns: the columns, C arrays of shape (N,) (float64).
        record_fields: for a ctc record, the fields of its layout (``q``, ``v``, ``a`` ...); else None.
    """

    path: str
    sha256: str
    names: tuple[str, ...]
    columns: tuple[np.ndarray, ...]
    record_fields: tuple[str, ...] | None = None

    @property
    def rows(self) -> int:
        """Number of rows N."""
        return len(self.columns[0]) if self.columns else 0


class JointColumns(NamedTuple):
    """A table's motion in a robot's joint order (trajectory coordinates, continuous joints unwrapped).

    Attributes:
        t: times [s], shape (N,).
        q: positions [rad | m], shape (N, nv).
        v: velocities [rad/s | m/s], shape (N, nv), or None.
        a: accelerations [rad/s² | m/s²], shape (N, nv), or None.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray | None
    a: np.ndarray | None


def sha256_of(path: Path) -> str:
    """The SHA-256 (hex) of a file's bytes.

    Raises:
        InvalidData: the file cannot be read.
    """
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except FileNotFoundError:
        raise InvalidData("no such file (a motion table: .csv, .parquet or a ctc record)", path=str(path)) from None
    except OSError as err:
        raise InvalidData(f"cannot read it: {err}", path=str(path)) from None


def read_motion_table(path: str | Path, sha256: str | None = None) -> MotionTable:
    """Read a motion table (CSV, Parquet or a ctc record's npz) and hash it.

    Args:
        path: the file (``~`` expanded; a relative path from the working folder).
        sha256: the hash the contents must have (a saved run spec's), or None.

    Raises:
        InvalidData: a missing or unreadable file, another suffix, other contents than ``sha256`` says,
            a header without a time column, a cell that is not a number (the line named).
    """
    file = Path(path).expanduser().absolute()
    where = str(file)
    if file.suffix.lower() not in TABLE_SUFFIXES:
        raise InvalidData(f"expected a motion table ({', '.join(TABLE_SUFFIXES)}), got suffix {file.suffix!r}",
                          path=where)  # fmt: skip
    digest = sha256_of(file)
    if sha256 is not None and digest != sha256:
        raise InvalidData(
            f"its contents changed since the spec was written (sha256 {digest[:12]}…, the spec says {sha256[:12]}…): "
            "give the table it was written with, or drop the spec's sha256 to take this one",
            path=where,
        )
    suffix = file.suffix.lower()
    names, columns, fields = _read_csv(file) if suffix == ".csv" else _read_binary(file)
    if not any(_bare(n)[0] == "t" for n in names):
        raise InvalidData(f"no time column 't' or 't [s]' (the columns: {_listed(names)})", path=where, column="t")
    if fields is None:
        fields = _record_fields(names)
    return MotionTable(where, digest, tuple(names), tuple(columns), fields)


def _read_csv(path: Path) -> tuple[list[str], list[np.ndarray], None]:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidData(f"cannot read it: {err}", path=str(path)) from None
    lines = [(k, ln) for k, ln in enumerate(text.splitlines(), start=1) if ln.strip() and not ln.startswith("#")]
    if len(lines) < 2:
        raise InvalidData("expected a header line and rows of numbers", path=str(path))
    header = next(csv.reader(io.StringIO(lines[0][1])))
    rows: list[list[float]] = []
    for k, line in lines[1:]:
        cells = next(csv.reader(io.StringIO(line)))
        if len(cells) != len(header):
            raise InvalidData(f"line {k}: expected {len(header)} cells (as the header), got {len(cells)}",
                              path=str(path))  # fmt: skip
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            bad = next(i for i, c in enumerate(cells) if not _is_float(c))
            raise InvalidData(f"line {k}, column {header[bad].strip()!r}: expected a number, got {cells[bad]!r}",
                              path=str(path), column=header[bad].strip()) from None  # fmt: skip
    table = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return [h.strip() for h in header], [table[:, i].copy() for i in range(len(header))], None


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _read_binary(path: Path) -> tuple[list[str], list[np.ndarray], tuple[str, ...] | None]:
    from ctc.record.files import read_record_file
    from ctc.record.layout import record_columns
    from ctc.record.parquet import read_parquet

    try:
        if path.suffix.lower() == ".parquet":
            names, columns, _ = read_parquet(path)
            return list(names), [np.asarray(c, dtype=float) for c in columns], None
        layout, arrays, _ = read_record_file(path)
    except CtcError as err:
        raise InvalidData(str(err).removeprefix(f"{path}: "), path=str(path)) from None
    except OSError as err:
        raise InvalidData(f"cannot read it: {err}", path=str(path)) from None
    names = record_columns(layout.q_names, layout.v_names, layout.q_units, layout.prismatic, layout.fields)
    columns = [np.asarray(arrays["t"], dtype=float)]
    for name, _, _ in layout.fields:
        block = np.asarray(arrays[name], dtype=float)
        columns += [block[:, i] for i in range(block.shape[1])]
    return names, columns, tuple(f for f, _, _ in layout.fields)


def _record_fields(names: list[str]) -> tuple[str, ...] | None:
    """The fields of a ctc record's header, or None for another table."""
    from ctc.record.layout import layout_from_header

    try:
        layout = layout_from_header(names)
    except ValueError:
        return None
    return tuple(f for f, _, _ in layout.fields)


def _bare(name: str) -> tuple[str, str | None]:
    """``"q_joint1 [rad]"`` → ("q_joint1", "rad"); ``"q_joint1[0]"`` → ("q_joint1[0]", None)."""
    text = name.strip()
    if text.endswith("]") and " [" in text:
        cut = text.rindex(" [")
        return text[:cut].strip(), text[cut + 2 : -1].strip()
    return text, None


def _listed(names: tuple[str, ...] | list[str], most: int = 12) -> str:
    return ", ".join(names[:most]) + (" ..." if len(names) > most else "")


# ---------------------------------------------------------------------- columns to joints


def joint_columns(table: MotionTable, robot: Robot) -> JointColumns:
    """The table's motion for ``robot``: positions (and velocities, accelerations if given) in its joint order.

    Raises:
        InvalidData: a column that names no joint of the robot (unknown joint columns), a unit that is not
            the joint's, a joint without a position column, velocities or accelerations for some joints only,
            accelerations without velocities, non-finite values or times that do not increase strictly (the
            row and column named).
    """
    where = table.path
    slots: dict[tuple[str, int], int] = {}  # (quantity, dof) -> column; quantity "q", "cos", "sin", "v", "a"
    time_col: int | None = None
    for c, name in enumerate(table.names):
        bare, unit = _bare(name)
        if bare == "t":
            if unit not in (None, "s"):
                raise InvalidData(f"column {name!r}: expected times in [s], got [{unit}]", path=where, column=name)
            time_col = c
            continue
        slot = _slot(bare, robot, table.record_fields)
        if slot is None:
            if table.record_fields is not None:
                continue  # a record's other columns (q_des, tau, e ...)
            raise InvalidData(
                f"column {name!r} names no joint of {robot.name!r} (joints: {', '.join(robot.dof_names)}; a column "
                "is t, <joint>, q_<joint>, v_<joint> or a_<joint>)",
                path=where, column=name,
            )  # fmt: skip
        _check_unit(name, unit, slot, robot, where)
        if slot in slots:
            raise InvalidData(f"columns {table.names[slots[slot]]!r} and {name!r} give the same value of joint "
                              f"{robot.dof_names[slot[1]]!r}", path=where, column=name)  # fmt: skip
        slots[slot] = c
    assert time_col is not None  # read_motion_table requires it
    t = _times(table, time_col)
    q = _positions(table, slots, robot, t)
    v = _optional(table, slots, robot, "v", t)
    a = _optional(table, slots, robot, "a", t)
    if a is not None and v is None:
        raise InvalidData("accelerations a_<joint> need velocities v_<joint> too (or give positions alone)",
                          path=where, column=f"v_{robot.dof_names[0]}")  # fmt: skip
    return JointColumns(t, q, v, a)


def _slot(bare: str, robot: Robot, record_fields: tuple[str, ...] | None) -> tuple[str, int] | None:
    """(quantity, dof) a column name stands for, or None."""
    dofs = {name: i for i, name in enumerate(robot.dof_names)}
    continuous = _continuous_dofs(robot)
    if record_fields is None and bare in dofs:
        return ("q", dofs[bare])
    for prefix in ("q", "v", "a"):
        if record_fields is not None and prefix not in record_fields:
            continue
        if not bare.startswith(prefix + "_"):
            continue
        rest = bare[len(prefix) + 1 :]
        if rest in dofs and not (record_fields is not None and prefix == "q" and dofs[rest] in continuous):
            return (prefix, dofs[rest])
        if prefix == "q":
            for i in continuous:
                if rest in (f"{robot.dof_names[i]}[0]", f"{robot.dof_names[i]}[1]"):
                    return ("cos" if rest.endswith("[0]") else "sin", i)
    return None


def _continuous_dofs(robot: Robot) -> set[int]:
    model = robot.model
    return {
        model.joints[j].idx_v for j in range(1, model.njoints) if model.joints[j].nq == 2 and model.joints[j].nv == 1
    }


def _check_unit(name: str, unit: str | None, slot: tuple[str, int], robot: Robot, where: str) -> None:
    quantity, dof = slot
    if unit is None:
        return
    if quantity in ("cos", "sin"):
        if unit not in ("1", ""):
            raise InvalidData(f"column {name!r}: a cosine or sine has unit [1], got [{unit}]", path=where, column=name)
        return
    allowed = _UNITS[quantity][1 if robot.is_prismatic(dof) else 0]
    if unit not in allowed:
        joint = robot.dof_names[dof]
        raise InvalidData(f"column {name!r}: expected [{allowed[0]}] for joint {joint!r}, got [{unit}]",
                          path=where, column=name, joint=joint)  # fmt: skip


def _finite(table: MotionTable, c: int, t: np.ndarray | None = None) -> np.ndarray:
    values = table.columns[c]
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = int(bad[0])
        when = f" (t = {t[k]:.6g} s)" if t is not None else ""
        raise InvalidData(f"row {k + 1}{when}, column {table.names[c]!r}: expected a finite number, got {values[k]}",
                          path=table.path, column=table.names[c])  # fmt: skip
    return values


def _times(table: MotionTable, c: int) -> np.ndarray:
    t = _finite(table, c)
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise InvalidData(
            f"column {table.names[c]!r}: times must increase strictly, but row {k + 2} has t = {t[k + 1]:.9g} s "
            f"after row {k + 1} with t = {t[k]:.9g} s",
            path=table.path, column=table.names[c],
        )  # fmt: skip
    return t


def _positions(table: MotionTable, slots: dict[tuple[str, int], int], robot: Robot, t: np.ndarray) -> np.ndarray:
    q = np.empty((table.rows, robot.nv))
    continuous = _continuous_dofs(robot)
    for i, joint in enumerate(robot.dof_names):
        if ("q", i) in slots:
            q[:, i] = _finite(table, slots[("q", i)], t)
        elif ("cos", i) in slots and ("sin", i) in slots:
            q[:, i] = np.arctan2(_finite(table, slots[("sin", i)], t), _finite(table, slots[("cos", i)], t))
        else:
            names = f"'q_{joint} [{robot.dof_units('position')[i]}]', 'q_{joint}' or '{joint}'"
            if i in continuous:
                names += f" (or its cosine and sine 'q_{joint}[0]', 'q_{joint}[1]')"
            raise InvalidData(
                f"no position column for joint {joint!r} (expected {names}; the columns: {_listed(table.names)})",
                path=table.path, column=f"q_{joint}", joint=joint,
            )  # fmt: skip
        if i in continuous:
            q[:, i] = np.unwrap(q[:, i])
    return q


def _optional(
    table: MotionTable, slots: dict[tuple[str, int], int], robot: Robot, quantity: str, t: np.ndarray
) -> np.ndarray | None:
    given = [i for i in range(robot.nv) if (quantity, i) in slots]
    if not given:
        return None
    if len(given) < robot.nv:
        joint = next(j for i, j in enumerate(robot.dof_names) if i not in given)
        raise InvalidData(f"column '{quantity}_{joint}' is missing: give {quantity}_<joint> for every joint or none",
                          path=table.path, column=f"{quantity}_{joint}", joint=joint)  # fmt: skip
    return np.column_stack([_finite(table, slots[(quantity, i)], t) for i in range(robot.nv)])
