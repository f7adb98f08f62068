"""The record of a closed-loop run: :class:`SimulationResult`, and its file.

A record is one table, one row per recorded instant, columns with units in brackets (``t [s]``,
``q_joint1 [rad]``, ``tau_joint2 [N m]``: :mod:`ctc.record.layout`), stored as Parquet (the default),
CSV or npz (:mod:`ctc.record.files`)::

    result.save("run.parquet")           # or run.csv, run.npz
    back = SimulationResult.load("run.parquet")   # a record file of any format, or a run folder
    pandas.read_parquet("run.parquet")   # the same table, column names included
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, cast

import numpy as np

from ctc.engines.contract import LoopStats
from ctc.exceptions import CtcError
from ctc.names import RunStatus
from ctc.record.files import (
    RECORD_FILES,
    RecordFormat,
    format_of,
    read_record_file,
    record_in,
    write_csv,
    write_record_file,
)
from ctc.record.info import RunInfo
from ctc.record.layout import FIELDS, OPTIONAL_FIELDS, UNITS, RecordLayout, dof_positions, record_columns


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
        info: facts about the run (:class:`~ctc.record.info.RunInfo`: robot, dt, control mode, engine, wall time...).
        a: the plant's acceleration q̈ [rad/s²], shape (N, nv), when recorded.
        tau_cmd: the controller's newest command [N m], shape (N, nv), when it can differ from ``tau``.
        q_meas: the measured configuration, shape (N, nq), with a sensor model.
        v_meas: the measured velocity [rad/s], shape (N, nv), with a sensor model.
        position, position_des: the actual and desired position of each degree of freedom [rad | m],
            shape (N, nv), for a robot with continuous joints (whose configuration is cos, sin): their
            angle, unwrapped along the run (:func:`~ctc.record.layout.dof_positions`); derived from q
            and q_des when not given. None for other robots (the configuration is the position).
        q_units: the unit of each configuration entry ("rad", "m", "1"), or None (all rad).
        prismatic: per degree of freedom, True for a prismatic joint (m, m/s, N), or None (none).
        phi: an adaptive controller's parameter estimates Φ̂ (the ones its newest command used), shape (N, p),
            in the order of its ``parameter_names`` (not written to the record file).
        stats: the run's figures over every step (max |q̇|, |τ|, |e|, Σe², q's range), when the engine
            gave them: a record of every r-th step (``info.record_every``) leaves steps out, they do not.
        x_des, x: a task-space run's desired and actual pose of its frame, rows (x, y, z [m], rx, ry, rz [rad]:
            the rotation vector), shape (N, 6) (None for a joint-space run).
        ex: the frame's error (p_des − p [m], log₃(R_des Rᵀ) [rad]), shape (N, 6), on every axis (the task's
            are ``info.task["axes"]``).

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
    info: RunInfo = field(default_factory=RunInfo)
    a: np.ndarray | None = None
    tau_cmd: np.ndarray | None = None
    q_meas: np.ndarray | None = None
    v_meas: np.ndarray | None = None
    position: np.ndarray | None = None
    position_des: np.ndarray | None = None
    q_units: list[str] | None = None
    prismatic: list[bool] | None = None
    phi: np.ndarray | None = None
    stats: LoopStats | None = None
    x_des: np.ndarray | None = None
    x: np.ndarray | None = None
    ex: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Derive ``position`` and ``position_des`` of a robot with continuous joints from q and q_des."""
        if self.q_units is not None and "1" in self.q_units:
            if self.position is None:
                self.position = dof_positions(self.q, self.q_units)
            if self.position_des is None:
                self.position_des = dof_positions(self.q_des, self.q_units)

    def joint_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(actual, desired) position per degree of freedom [rad | m], each (N, nv): ``position`` or q itself."""
        if self.position is not None and self.position_des is not None:
            return self.position, self.position_des
        return self.q, self.q_des

    def present_fields(self) -> tuple[tuple[str, str, str], ...]:
        """The fields of this record in file order: :data:`FIELDS`, then the optional ones it holds."""
        return FIELDS + tuple(f for f in OPTIONAL_FIELDS if getattr(self, f[0]) is not None)

    def units(self, quantity: str) -> list[str]:
        """The unit of each degree of freedom for "position", "velocity", "acceleration" or "effort"."""
        prismatic = self.prismatic or [False] * len(self.v_names)
        return [UNITS[quantity][p] for p in prismatic]

    @property
    def warnings(self) -> list[str]:
        """What a user should hear of the run, one sentence each (:attr:`RunInfo.warnings`)."""
        return self.info.warnings

    @property
    def steps(self) -> int:
        """Number of integration steps simulated (``stats``' steps − 1; without stats, rows − 1)."""
        return max((self.stats.steps if self.stats is not None else len(self.t)) - 1, 0)

    def max_abs_error(self) -> np.ndarray:
        """Largest |e| per joint [rad], shape (nv,), over every step (``stats``) or else the rows."""
        if self.stats is not None:
            return self.stats.e_max
        return np.max(np.abs(self.e), axis=0)

    def rms_error(self) -> np.ndarray:
        """Root-mean-square e per joint [rad], shape (nv,), over every step (``stats``) or else the rows.

        From the rows it is scaled by max |e|, so huge errors do not overflow.
        """
        if self.stats is not None:
            return self.stats.rms_error()
        scale = self.max_abs_error()  # (nv,)
        unit = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
        rms = unit * np.sqrt(np.mean((self.e / unit) ** 2, axis=0))
        return np.where(np.isfinite(scale), rms, scale)

    def max_abs_torque(self) -> np.ndarray:
        """Largest |τ| per joint [N m], shape (nv,), over every step (``stats``) or else the rows."""
        if self.stats is not None:
            return self.stats.tau_max
        return np.max(np.abs(self.tau), axis=0)

    def columns(self) -> list[str]:
        """The record file's column names with units (:func:`~ctc.record.layout.record_columns`)."""
        return record_columns(self.q_names, self.v_names, self.q_units, self.prismatic, self.present_fields())

    def layout(self) -> RecordLayout:
        """The layout of this record's file: names, units and the fields present."""
        return RecordLayout(
            list(self.q_names), list(self.v_names), list(self.q_units or ["rad"] * len(self.q_names)),
            list(self.prismatic or [False] * len(self.v_names)), self.present_fields(),
        )  # fmt: skip

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays of the file by field: "t" (rows,) and each present field (rows, nq) or (rows, nv)."""
        return {name: getattr(self, name) for name in ("t", *(f[0] for f in self.present_fields()))}

    def write(self, file: IO[bytes], fmt: RecordFormat = "parquet") -> None:
        """Write the record to a binary stream as Parquet (default), CSV or npz (:mod:`ctc.record.files`)."""
        from ctc.version import __version__

        write_record_file(file, fmt, self.layout(), self.arrays(), {"ctc.version": __version__, "status": self.status})

    def save(self, path: str | os.PathLike[str], fmt: RecordFormat | None = None) -> Path:
        """Write the record to ``path`` in format ``fmt`` (default: by the suffix: .parquet, .csv, .npz).

        Raises:
            CtcError: no format given and the suffix is none of those.
            OSError: the file cannot be written.
        """
        path = Path(path)
        fmt = format_of(path) if fmt is None else fmt
        with open(path, "wb") as f:
            self.write(f, fmt)
        return path

    def write_csv(self, stream: IO[str]) -> None:
        """Write the record as CSV to a text stream, a chunk of rows at a time (:func:`~ctc.record.files.write_csv`)."""
        write_csv(stream, self.layout(), self.arrays())

    def to_csv_text(self) -> str:
        """The record as CSV text (see :meth:`write_csv`)."""
        buf = io.StringIO()
        self.write_csv(buf)
        return buf.getvalue()

    @classmethod
    def from_csv(
        cls, path: str | Path, status: RunStatus = "completed", info: RunInfo | None = None
    ) -> SimulationResult:
        """Read a CSV record (whatever the file's suffix; see :meth:`load`).

        Raises:
            CtcError: the file is missing or is not a ctc record.
        """
        return cls._read(Path(path), "csv", status, info)

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], status: RunStatus = "completed", info: RunInfo | None = None
    ) -> SimulationResult:
        """Read a record file of any format (by its suffix), or the record of a run folder.

        A run folder's record is the first of ``record.parquet``, ``record.csv`` and ``record.npz`` it holds.

        Raises:
            CtcError: the file is missing or not a ctc record; the folder holds no record file.
        """
        path = Path(path)
        if path.is_dir():
            found = record_in(path)
            if found is None:
                raise CtcError(f"{path}: not a ctc result folder (no {', '.join(RECORD_FILES.values())})")
            path = found
        return cls._read(path, None, status, info)

    @classmethod
    def _read(cls, path: Path, fmt: RecordFormat | None, status: RunStatus, info: RunInfo | None) -> SimulationResult:
        layout, arrays, _ = read_record_file(path, fmt)
        return cls(
            **cast(dict[str, Any], arrays), q_names=layout.q_names, v_names=layout.v_names, status=status,
            info=info or RunInfo(), q_units=layout.q_units, prismatic=layout.prismatic,
        )  # fmt: skip

    def summary(self) -> dict:
        """The facts of ``summary.json``: run settings from ``info`` plus error and torque figures.

        ``unmodelled`` lists what the plant holds that the controller does not know (:meth:`RunInfo.unmodelled`).

        The figures are None for a record without rows (a run stopped before its first step).
        """
        empty = len(self.t) == 0
        figures = {
            "max_abs_error": None if empty else self.max_abs_error().tolist(),
            "rms_error": None if empty else self.rms_error().tolist(),
            "max_abs_torque": None if empty else self.max_abs_torque().tolist(),
        }
        out = {
            **self.info.as_dict(),
            "status": self.status,
            "steps": self.steps,
            **figures,
            "units": {"error": self.units("position"), "torque": self.units("effort")},
            "unmodelled": self.info.unmodelled(),
        }
        if not any(self.prismatic or []):  # every joint rotational: the figures under their unit-named keys too
            out.update(
                max_abs_error_rad=figures["max_abs_error"],
                rms_error_rad=figures["rms_error"],
                max_abs_torque_nm=figures["max_abs_torque"],
            )
        return out
