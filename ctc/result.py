"""The record of a closed-loop run: :class:`SimulationResult`, and its data file.

The data file is CSV (``record.csv``): one row per recorded instant, a header
line of column names with units in brackets, e.g. ``t [s]``, ``q_joint1 [rad]``,
``tau_joint2 [N m]``. Columns, in order: ``t``; ``q_*`` (nq configuration
entries); ``v_*``, then ``q_des_*`` (nq), ``v_des_*``, ``a_des_*``, ``tau_*``,
``e_*``, ``e_dot_*`` (nv each). Continuous joints have two configuration entries
(``cos``, ``sin``: ``q_name[0]``, ``q_name[1]``). Any spreadsheet or
``numpy.loadtxt(path, delimiter=",", skiprows=1)`` reads it.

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

from ctc.exceptions import CtcError

#: Record fields in file order, with their dimension ("q" = nq, "v" = nv) and unit.
FIELDS: tuple[tuple[str, str, str], ...] = (
    ("q", "q", "rad"),
    ("v", "v", "rad/s"),
    ("q_des", "q", "rad"),
    ("v_des", "v", "rad/s"),
    ("a_des", "v", "rad/s^2"),
    ("tau", "v", "N m"),
    ("e", "v", "rad"),
    ("e_dot", "v", "rad/s"),
)
#: Rows formatted per call when the record is written (bounds the text held in memory).
CSV_CHUNK_ROWS = 4096


def record_columns(q_names: Sequence[str], v_names: Sequence[str]) -> list[str]:
    """The CSV column names with units, in file order, for these configuration and velocity names."""
    cols = ["t [s]"]
    for name, dim, unit in FIELDS:
        names = q_names if dim == "q" else v_names
        cols += [f"{name}_{n} [{unit}]" for n in names]
    return cols


def names_from_header(header: Sequence[str]) -> tuple[list[str], list[str]]:
    """The configuration and velocity names of a record's header (the inverse of :func:`record_columns`).

    The ``q_* [rad]`` block right after ``t [s]`` gives nq and the names; its length fixes
    where the ``v_* [rad/s]`` block ends (1 + 2 nq + 6 nv columns in all). The header must
    then be exactly ``record_columns(q_names, v_names)``.

    Raises:
        ValueError: the header is not one :func:`record_columns` makes (the first column that
            differs is named).
    """
    if not header or header[0] != "t [s]":
        raise ValueError(f"expected the first column 't [s]', got {header[0] if header else 'none'!r}")
    nq = 0
    while 1 + nq < len(header) and header[1 + nq].startswith("q_") and header[1 + nq].endswith(" [rad]"):
        nq += 1
    nv, rest = divmod(len(header) - 1 - 2 * nq, 6)
    if nq == 0 or nv <= 0 or rest:
        raise ValueError(f"{len(header)} columns with nq = {nq} leading 'q_* [rad]' columns is no ctc record")
    q_names = [c[len("q_") : -len(" [rad]")] for c in header[1 : 1 + nq]]
    v_names = [c[len("v_") : -len(" [rad/s]")] for c in header[1 + nq : 1 + nq + nv]]
    expected = record_columns(q_names, v_names)
    for k, (got, want) in enumerate(zip(header, expected, strict=True)):
        if got != want:
            raise ValueError(f"column {k + 1} is {got!r}, expected {want!r}")
    return q_names, v_names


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
        tau: commanded joint torques [N m], shape (N, nv) (in sampled mode, the torque held
            over the step that starts at that row).
        e: position error q_des ⊖ q [rad], shape (N, nv).
        e_dot: velocity error q̇_des − q̇ [rad/s], shape (N, nv).
        q_names: names of the configuration entries, length nq.
        v_names: names of the degrees of freedom, length nv.
        status: "completed", "diverged" or "interrupted".
        info: facts about the run (robot, dt, control mode, engine, wall time...).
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
    status: str = "completed"
    info: dict = field(default_factory=dict)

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

    def truncated(self, rows: int, status: str) -> SimulationResult:
        """The first ``rows`` rows, with a new status (a run that stopped early)."""
        arrays = {name: getattr(self, name)[:rows] for name in ("t", *(f[0] for f in FIELDS))}
        return SimulationResult(
            **arrays, q_names=self.q_names, v_names=self.v_names, status=status, info=dict(self.info)
        )

    def columns(self) -> list[str]:
        """CSV column names with units (:func:`record_columns`)."""
        return record_columns(self.q_names, self.v_names)

    def write_csv(self, stream: IO[str]) -> None:
        """Write the record as CSV to a text stream, a chunk of rows at a time.

        The header is one RFC 4180 record (names quoted where needed); the numbers keep full
        float precision (``%.17g``). At most :data:`CSV_CHUNK_ROWS` rows are formatted at once,
        so a long record is not held twice in memory as text.
        """
        header = io.StringIO()
        csv.writer(header, lineterminator="\r\n").writerow(self.columns())  # CR or LF in a name: quoted
        stream.write(header.getvalue()[: -len("\r\n")] + "\n")
        arrays = [self.t[:, None], *(getattr(self, f[0]) for f in FIELDS)]
        for start in range(0, len(self.t), CSV_CHUNK_ROWS):
            chunk = np.hstack([a[start : start + CSV_CHUNK_ROWS] for a in arrays])  # (rows, columns)
            np.savetxt(stream, chunk, delimiter=",", fmt="%.17g")

    def to_csv_text(self) -> str:
        """The record as CSV text (see :meth:`write_csv`)."""
        buf = io.StringIO()
        self.write_csv(buf)
        return buf.getvalue()

    @classmethod
    def from_csv(cls, path: str | Path, status: str = "completed", info: dict | None = None) -> SimulationResult:
        """Read a record written by :meth:`to_csv_text`.

        Raises:
            CtcError: the file is missing or is not a ctc record.
        """
        path = Path(path)
        try:
            with open(path, newline="", encoding="utf-8") as f:
                q_names, v_names = names_from_header(next(csv.reader(f), []))
                with warnings.catch_warnings():
                    warnings.filterwarnings("ignore", "loadtxt: input contained no data", UserWarning)
                    table = np.loadtxt(f, delimiter=",", ndmin=2)
        except (OSError, UnicodeDecodeError, csv.Error, ValueError) as err:
            raise CtcError(f"{path}: not a readable ctc record ({err})") from err
        nq, nv = len(q_names), len(v_names)
        if table.size == 0:
            table = np.empty((0, 1 + 2 * nq + 6 * nv))
        widths = {"q": nq, "v": nv}
        arrays, col = {"t": table[:, 0]}, 1
        for name, dim, _ in FIELDS:
            arrays[name] = table[:, col : col + widths[dim]]
            col += widths[dim]
        if col != table.shape[1]:
            raise CtcError(f"{path}: expected {col} columns for nq={nq}, nv={nv}, got {table.shape[1]}")
        return cls(**arrays, q_names=q_names, v_names=v_names, status=status, info=dict(info or {}))

    def summary(self) -> dict:
        """The facts of ``summary.json``: run settings from ``info`` plus error and torque figures.

        The figures are None for a record without rows (a run stopped before its first step).
        """
        empty = len(self.t) == 0
        return {
            **self.info,
            "status": self.status,
            "steps": self.steps,
            "max_abs_error_rad": None if empty else self.max_abs_error().tolist(),
            "rms_error_rad": None if empty else self.rms_error().tolist(),
            "max_abs_torque_nm": None if empty else self.max_abs_torque().tolist(),
        }
