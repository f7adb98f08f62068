"""The record of a closed-loop run: :class:`SimulationResult`, and its data file.

The data file is CSV (``record.csv``): one row per recorded instant, a header
line of column names with units in brackets, e.g. ``t [s]``, ``q_joint1 [rad]``,
``tau_joint2 [N m]``. Columns, in order: ``t``; ``q_*`` (nq configuration
entries); ``v_*``, then ``q_des_*`` (nq), ``v_des_*``, ``a_des_*``, ``tau_*``,
``e_*``, ``e_dot_*`` (nv each); then, when the run has them, ``a_*`` (the plant's
acceleration), ``tau_cmd_*`` (the controller's command, where limits, a lag or a delay
make it differ from the applied ``tau_*``), ``q_meas_*`` and ``v_meas_*`` (what a sensor
model measured). Units follow each joint: rad, rad/s, rad/s^2, N m for revolute and
continuous joints; m, m/s, m/s^2, N for prismatic ones; a continuous joint's two
configuration entries (``cos``, ``sin``: ``q_name[0]``, ``q_name[1]``) are unitless
(``[1]``). Any spreadsheet or ``numpy.loadtxt(path, delimiter=",", skiprows=1)`` reads it.

The header follows RFC 4180: a name holding a comma, a double quote or a line break is
quoted (``"q_a,b [rad]"``, quotes doubled), other names are written as they are. A name with a
line break makes the header span lines (read it with :mod:`csv`, as :meth:`SimulationResult.from_csv`
does). The reader takes the joint names from the header's ``q_*`` and ``v_*`` blocks and then
requires every column to be exactly the one the writer makes, so a joint named ``des_k`` or
``a,b`` reads back as it was written.
"""

from __future__ import annotations

import csv
import io
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from ctc.engines.contract import RunStatus
from ctc.exceptions import CtcError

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
)

#: The unit of each quantity for a revolute (or continuous) and a prismatic degree of freedom.
UNITS: dict[str, tuple[str, str]] = {
    "position": ("rad", "m"),
    "velocity": ("rad/s", "m/s"),
    "acceleration": ("rad/s^2", "m/s^2"),
    "effort": ("N m", "N"),
}
#: Rows formatted per call when the record is written (bounds the text held in memory).
CSV_CHUNK_ROWS = 4096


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
        if dim == "q":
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
        nv, rest = divmod(len(header) - 1 - n_q_fields * nq, len(fields) - n_q_fields)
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


@dataclass
class SimulationResult:
    """A closed-loop record, one row per step (N = steps + 1 rows, or fewer if the run stopped).

    Attributes:
        t: time [s], shape (N,).
        q: configuration [rad], shape (N, nq).
        v: velocity [rad/s], shape (N, nv).
        q_des: desired configuration [rad], shape (N, nq).
        v_des: desired velocity [rad/s], shape (N, nv).
        a_des: desired acceleration [rad/s²], shape (N, nv).
        tau: the joint torques applied to the plant [N m], shape (N, nv) (in sampled mode, the
            torque held over the step that starts at that row; after the torque limit and the
            actuator's lag).
        e: position error q_des ⊖ q [rad], shape (N, nv).
        e_dot: velocity error q̇_des − q̇ [rad/s], shape (N, nv).
        q_names: names of the configuration entries, length nq.
        v_names: names of the degrees of freedom, length nv.
        status: "completed", "diverged" or "interrupted".
        info: facts about the run (robot, dt, control mode, engine, wall time...).
        a: the plant's acceleration q̈ [rad/s²], shape (N, nv), when recorded.
        tau_cmd: the controller's newest command [N m], shape (N, nv), when it can differ from ``tau``.
        q_meas: the measured configuration, shape (N, nq), with a sensor model.
        v_meas: the measured velocity [rad/s], shape (N, nv), with a sensor model.
        q_units: the unit of each configuration entry ("rad", "m", "1"), or None (all rad).
        prismatic: per degree of freedom, True for a prismatic joint (m, m/s, N), or None (none).
        phi: an adaptive controller's parameter estimates Φ̂ (the ones its newest command used), shape (N, p),
            in the order of its ``parameter_names`` (not written to the CSV file).

    Units are those of revolute joints; a prismatic joint's are m, m/s, m/s², N.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    a_des: np.ndarray
    tau: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    q_names: list[str]
    v_names: list[str]
    status: RunStatus = "completed"
    info: dict = field(default_factory=dict)
    a: np.ndarray | None = None
    tau_cmd: np.ndarray | None = None
    q_meas: np.ndarray | None = None
    v_meas: np.ndarray | None = None
    q_units: list[str] | None = None
    prismatic: list[bool] | None = None
    phi: np.ndarray | None = None

    def present_fields(self) -> tuple[tuple[str, str, str], ...]:
        """The fields of this record in file order: :data:`FIELDS`, then the optional ones it holds."""
        return FIELDS + tuple(f for f in OPTIONAL_FIELDS if getattr(self, f[0]) is not None)

    def units(self, quantity: str) -> list[str]:
        """The unit of each degree of freedom for "position", "velocity", "acceleration" or "effort"."""
        prismatic = self.prismatic or [False] * len(self.v_names)
        return [UNITS[quantity][p] for p in prismatic]

    @property
    def steps(self) -> int:
        """Number of integration steps recorded (rows − 1)."""
        return max(len(self.t) - 1, 0)

    def max_abs_error(self) -> np.ndarray:
        """Largest |e| per joint [rad], shape (nv,)."""
        return np.max(np.abs(self.e), axis=0)

    def rms_error(self) -> np.ndarray:
        """Root-mean-square e per joint [rad], shape (nv,); scaled by max |e|, so huge errors do not overflow."""
        scale = self.max_abs_error()  # (nv,)
        unit = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
        rms = unit * np.sqrt(np.mean((self.e / unit) ** 2, axis=0))
        return np.where(np.isfinite(scale), rms, scale)

    def max_abs_torque(self) -> np.ndarray:
        """Largest |τ| per joint [N m], shape (nv,)."""
        return np.max(np.abs(self.tau), axis=0)

    def truncated(self, rows: int, status: RunStatus) -> SimulationResult:
        """The first ``rows`` rows, with a new status (a run that stopped early)."""
        arrays = {name: getattr(self, name)[:rows] for name in ("t", *(f[0] for f in self.present_fields()))}
        return SimulationResult(
            **arrays, q_names=self.q_names, v_names=self.v_names, status=status, info=dict(self.info),
            q_units=self.q_units, prismatic=self.prismatic, phi=None if self.phi is None else self.phi[:rows],
        )  # fmt: skip

    def columns(self) -> list[str]:
        """CSV column names with units (:func:`record_columns`)."""
        return record_columns(self.q_names, self.v_names, self.q_units, self.prismatic, self.present_fields())

    def write_csv(self, stream: IO[str]) -> None:
        """Write the record as CSV to a text stream, a chunk of rows at a time.

        The header is one RFC 4180 record (names quoted where needed); the numbers keep full
        float precision (``%.17g``). At most :data:`CSV_CHUNK_ROWS` rows are formatted at once,
        so a long record is not held twice in memory as text.
        """
        header = io.StringIO()
        csv.writer(header, lineterminator="\r\n").writerow(self.columns())  # CR or LF in a name: quoted
        stream.write(header.getvalue()[: -len("\r\n")] + "\n")
        arrays = [self.t[:, None], *(getattr(self, f[0]) for f in self.present_fields())]
        for start in range(0, len(self.t), CSV_CHUNK_ROWS):
            chunk = np.hstack([a[start : start + CSV_CHUNK_ROWS] for a in arrays])  # (rows, columns)
            np.savetxt(stream, chunk, delimiter=",", fmt="%.17g")

    def to_csv_text(self) -> str:
        """The record as CSV text (see :meth:`write_csv`)."""
        buf = io.StringIO()
        self.write_csv(buf)
        return buf.getvalue()

    @classmethod
    def from_csv(cls, path: str | Path, status: RunStatus = "completed", info: dict | None = None) -> SimulationResult:
        """Read a record written by :meth:`to_csv_text`.

        Raises:
            CtcError: the file is missing or is not a ctc record.
        """
        path = Path(path)
        try:
            with open(path, newline="", encoding="utf-8") as f:
                layout = layout_from_header(next(csv.reader(f), []))
                with warnings.catch_warnings():
                    warnings.filterwarnings("ignore", "loadtxt: input contained no data", UserWarning)
                    table = np.loadtxt(f, delimiter=",", ndmin=2)
        except (OSError, UnicodeDecodeError, csv.Error, ValueError) as err:
            raise CtcError(f"{path}: not a readable ctc record ({err})") from err
        nq, nv = len(layout.q_names), len(layout.v_names)
        widths = {"q": nq, "v": nv}
        if table.size == 0:
            table = np.empty((0, 1 + sum(widths[dim] for _, dim, _ in layout.fields)))
        arrays, col = {"t": table[:, 0]}, 1
        for name, dim, _ in layout.fields:
            arrays[name] = table[:, col : col + widths[dim]]
            col += widths[dim]
        if col != table.shape[1]:
            raise CtcError(f"{path}: expected {col} columns for nq={nq}, nv={nv}, got {table.shape[1]}")
        return cls(
            **arrays, q_names=layout.q_names, v_names=layout.v_names, status=status, info=dict(info or {}),
            q_units=layout.q_units, prismatic=layout.prismatic,
        )  # fmt: skip

    def summary(self) -> dict:
        """The facts of ``summary.json``: run settings from ``info`` plus error and torque figures.

        The figures are None for a record without rows (a run stopped before its first step).
        """
        empty = len(self.t) == 0
        figures = {
            "max_abs_error": None if empty else self.max_abs_error().tolist(),
            "rms_error": None if empty else self.rms_error().tolist(),
            "max_abs_torque": None if empty else self.max_abs_torque().tolist(),
        }
        out = {
            **self.info,
            "status": self.status,
            "steps": self.steps,
            **figures,
            "units": {"error": self.units("position"), "torque": self.units("effort")},
        }
        if not any(self.prismatic or []):  # every joint rotational: the figures under their unit-named keys too
            out.update(
                max_abs_error_rad=figures["max_abs_error"],
                rms_error_rad=figures["rms_error"],
                max_abs_torque_nm=figures["max_abs_torque"],
            )
        return out
