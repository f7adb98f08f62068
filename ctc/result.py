"""The record of a closed-loop run: :class:`SimulationResult`, and its data file.

The data file is CSV (``record.csv``): one row per recorded instant, a header
line of column names with units in brackets, e.g. ``t [s]``, ``q_joint1 [rad]``,
``tau_joint2 [N m]``. Columns, in order: ``t``; ``q_*`` (nq configuration
entries); ``v_*``, then ``q_des_*`` (nq), ``v_des_*``, ``a_des_*``, ``tau_*``,
``e_*``, ``e_dot_*`` (nv each). Continuous joints have two configuration entries
(``cos``, ``sin``: ``q_name[0]``, ``q_name[1]``). Any spreadsheet or
``numpy.loadtxt(path, delimiter=",", skiprows=1)`` reads it.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ctc.engines.contract import RunStatus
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

#: Fields a record holds when the run has them, after :data:`FIELDS` in the file: the plant's acceleration,
#: the controller's command (when limits, a lag or a delay make it differ from the applied torque ``tau``)
#: and the measured signals (with a sensor model).
OPTIONAL_FIELDS: tuple[tuple[str, str, str], ...] = (
    ("a", "v", "rad/s^2"),
    ("tau_cmd", "v", "N m"),
    ("q_meas", "q", "rad"),
    ("v_meas", "v", "rad/s"),
)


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
        phi: an adaptive controller's parameter estimates Φ̂ (the ones its newest command used), shape (N, p),
            in the order of its ``parameter_names`` (not written to the CSV file).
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
    phi: np.ndarray | None = None

    def present_fields(self) -> tuple[tuple[str, str, str], ...]:
        """The fields of this record in file order: :data:`FIELDS`, then the optional ones it holds."""
        return FIELDS + tuple(f for f in OPTIONAL_FIELDS if getattr(self, f[0]) is not None)

    @property
    def steps(self) -> int:
        """Number of integration steps recorded (rows − 1)."""
        return max(len(self.t) - 1, 0)

    def max_abs_error(self) -> np.ndarray:
        """Largest |e| per joint [rad], shape (nv,)."""
        return np.max(np.abs(self.e), axis=0)

    def rms_error(self) -> np.ndarray:
        """Root-mean-square e per joint [rad], shape (nv,)."""
        return np.sqrt(np.mean(self.e**2, axis=0))

    def max_abs_torque(self) -> np.ndarray:
        """Largest |τ| per joint [N m], shape (nv,)."""
        return np.max(np.abs(self.tau), axis=0)

    def truncated(self, rows: int, status: RunStatus) -> SimulationResult:
        """The first ``rows`` rows, with a new status (a run that stopped early)."""
        arrays = {name: getattr(self, name)[:rows] for name in ("t", *(f[0] for f in self.present_fields()))}
        return SimulationResult(
            **arrays,
            q_names=self.q_names,
            v_names=self.v_names,
            status=status,
            info=dict(self.info),
            phi=None if self.phi is None else self.phi[:rows],
        )

    def columns(self) -> list[str]:
        """CSV column names with units."""
        cols = ["t [s]"]
        for name, dim, unit in self.present_fields():
            names = self.q_names if dim == "q" else self.v_names
            cols += [f"{name}_{n} [{unit}]" for n in names]
        return cols

    def to_csv_text(self) -> str:
        """The record as CSV text (header of names with units, full float precision)."""
        table = np.column_stack([self.t, *(getattr(self, f[0]) for f in self.present_fields())])
        buf = io.StringIO()
        np.savetxt(buf, table, delimiter=",", header=",".join(self.columns()), comments="", fmt="%.17g")
        return buf.getvalue()

    @classmethod
    def from_csv(cls, path: str | Path, status: RunStatus = "completed", info: dict | None = None) -> SimulationResult:
        """Read a record written by :meth:`to_csv_text`.

        Raises:
            CtcError: the file is missing or is not a ctc record.
        """
        path = Path(path)
        try:
            header = path.read_text().splitlines()[0].split(",")
            table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        except (OSError, IndexError, ValueError) as err:
            raise CtcError(f"{path}: not a readable ctc record ({err})") from err
        nq = next((i for i, c in enumerate(header[1:]) if c.startswith("v_")), len(header) - 1)
        nv = next((i for i, c in enumerate(header[1 + nq :]) if c.startswith("q_des_")), len(header) - 1 - nq)
        q_names = [c[len("q_") : c.rfind(" [")] for c in header[1 : 1 + nq]]
        v_names = [c[len("v_") : c.rfind(" [")] for c in header[1 + nq : 1 + nq + nv]]
        widths = {"q": nq, "v": nv}
        arrays, col = {"t": table[:, 0]}, 1
        for name, dim, _ in FIELDS:
            arrays[name] = table[:, col : col + widths[dim]]
            col += widths[dim]
        for name, dim, _ in OPTIONAL_FIELDS:
            if col < len(header) and header[col].startswith(f"{name}_"):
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
