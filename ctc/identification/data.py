r"""Identification data: joint positions, velocities, accelerations and torques over time.

Sources, all turned into one :class:`IdentificationData`:

- a ctc run folder (its ``record.parquet``, ``record.csv`` or ``record.npz``) or such a file
  itself (:mod:`ctc.record.files`): columns ``t [s]``,
  ``q_<joint> [rad]``, ``v_<joint>``, ``tau_<joint>`` and, in newer records, the plant's
  acceleration ``a_<joint>`` (from the forward dynamics the simulator computes, so identification
  needs no differentiation and can be exact);
- any CSV with a header line: a time column (``t``, ``time``, ``timestamp`` or ``time_s``) and, per
  joint of the robot (its ``dof_names``), position and torque columns named ``q_<joint>``,
  ``pos_<joint>``, ``position_<joint>``, ``<joint>_pos`` or ``<joint>_position``, and
  ``tau_<joint>``, ``torque_<joint>``, ``effort_<joint>``, ``<joint>_torque`` or ``<joint>_effort``
  (velocities ``v_``/``vel_``/``velocity_``/``dq_``/``qd_`` and accelerations
  ``a_``/``acc_``/``acceleration_``/``ddq_``/``qdd_`` likewise, both optional). A unit in
  brackets after a blank (``q_joint1 [rad]``, ``time (s)``) is ignored; brackets that follow the
  name directly are part of it (``q_joint1[0] [1]`` is entry ``q_joint1[0]``, the cosine of a
  continuous joint, as ctc records it). Other names are mapped with ``columns``:
  ``{"q": "enc_{}", "tau": "cur_{}"}`` (``{}`` is the joint name) or ``{"q_joint1": "pos_a"}``;
  on the command line ``--columns q=enc_{},tau=cur_{}``;
- arrays (:meth:`IdentificationData.from_arrays`, or a mapping with ``t``, ``q``, ``tau`` whose
  missing ``v``, ``a`` are estimated).

Missing velocities and accelerations are estimated from the positions by a zero-phase low-pass
and central differences (:mod:`ctc.identification.filtering`: the same filter is later applied
to every regressor column and to the torques — parallel filtering — and every n_d-th row is
fitted); four cut-off periods are dropped at each end (the filter's edge transient). The default
cut-off is 10× the motion's bandwidth, at most 0.4× the sampling rate. A torque logged by a
sampled controller (held over [t_k, t_{k+1})) is shifted half a step with ``torque_timing="held"``.
"""

from __future__ import annotations

import os
import re
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.exceptions import CtcError, InvalidData
from ctc.identification.filtering import (
    DEFAULT_TORQUE_TIMING,
    FILTER_ORDER,
    LowPass,
    TorqueTiming,
    align_torque,
    check_torque_timing,
)
from ctc.record.files import RECORD_FILES, read_record_file, record_in
from ctc.record.layout import record_columns
from ctc.regressor import FloatArray
from ctc.robot import Robot

#: Name patterns tried per quantity ({} is the joint or configuration entry name).
COLUMN_PATTERNS: dict[str, tuple[str, ...]] = {
    "q": ("q_{}", "pos_{}", "position_{}", "{}_pos", "{}_position"),
    "v": ("v_{}", "vel_{}", "velocity_{}", "dq_{}", "qd_{}", "{}_vel", "{}_velocity"),
    "a": ("a_{}", "acc_{}", "acceleration_{}", "ddq_{}", "qdd_{}", "{}_acc", "{}_acceleration"),
    "tau": ("tau_{}", "torque_{}", "effort_{}", "{}_torque", "{}_effort"),
}
#: Names of the time column.
TIME_NAMES = ("t", "time", "timestamp", "time_s")
#: A unit: brackets or parentheses after a blank, at the end of a header cell.
_UNIT = re.compile(r"\s+[\[(][^\[\]()]*[\])]\s*$")

#: What :func:`as_data` accepts: a path, IdentificationData, a mapping of arrays, a SimulationResult.
DataSource = str | os.PathLike | Any


@dataclass(frozen=True, eq=False)
class IdentificationData:
    """Samples of one motion.

    Attributes:
        t: times [s], shape (N,).
        q: configurations [rad], shape (N, nq).
        v: velocities [rad/s], shape (N, nv).
        a: accelerations [rad/s²], shape (N, nv).
        tau: joint torques [N m], shape (N, nv), as measured (not low-passed: the fit filters them
            with the regressor; a held torque is already aligned with the states, see ``torque_timing``).
        source: where they came from (a file path, or "arrays").
        derivatives: "recorded" (all columns were in the source) or how v and a were estimated.
        lowpass: the filter that estimated v and a, and that the fit applies to the regressor and
            the torques (:class:`~ctc.identification.filtering.LowPass`); None when they were recorded.
        torque_timing: "sampled" (τ_k at t_k) or "held" (τ_k over [t_k, t_{k+1})).
        torque_shift_s: the delay [s] applied to the torques to align them with the states: Δt/2 for
            held torques when the accelerations were estimated, else 0.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    a: FloatArray
    tau: FloatArray
    source: str = "arrays"
    derivatives: str = "recorded"
    lowpass: LowPass | None = None
    torque_timing: TorqueTiming = DEFAULT_TORQUE_TIMING
    torque_shift_s: float = 0.0

    @property
    def n(self) -> int:
        """Number of samples N."""
        return len(self.t)

    @property
    def cutoff_hz(self) -> float | None:
        """The low-pass cut-off [Hz] when v or a were estimated, else None."""
        return None if self.lowpass is None else self.lowpass.cutoff_hz

    def fit_rows(self, w: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The rows to fit of a stacked regressor w (N·nv, r) and torques y (N·nv,) of these samples.

        Recorded derivatives: w and y as they are. Estimated ones: both through the same low-pass,
        then every n_d-th sample (:meth:`~ctc.identification.filtering.LowPass.parallel`).
        """
        return (w, y) if self.lowpass is None else self.lowpass.parallel(w, y, self.tau.shape[1])

    @property
    def fitted_samples(self) -> int:
        """The samples that :meth:`fit_rows` keeps: N, or ⌈N / n_d⌉ after the parallel filter."""
        return self.n if self.lowpass is None else len(range(0, self.n, self.lowpass.decimation))

    def to_dict(self) -> dict[str, Any]:
        """Plain facts, for JSON: source, samples, how the derivatives came, the filter, the torque timing."""
        return {
            "source": self.source,
            "samples": self.n,
            "fitted_samples": self.fitted_samples,
            "derivatives": self.derivatives,
            "cutoff_hz": self.cutoff_hz,
            "filter": None if self.lowpass is None else self.lowpass.to_dict(),
            "torque_timing": self.torque_timing,
            "torque_shift_s": self.torque_shift_s,
        }

    @classmethod
    def from_arrays(
        cls,
        robot: Robot,
        q: Any,
        v: Any,
        a: Any,
        tau: Any,
        t: Any = None,
        source: str = "arrays",
    ) -> IdentificationData:
        """Checked arrays of one motion (t defaults to 0, 1, 2 ... [s]).

        Raises:
            InvalidData: wrong shapes for the robot, different lengths, or values that are not finite
                (the array and joint are named).
        """
        arrays = {"q": (q, robot.nq), "v": (v, robot.nv), "a": (a, robot.nv), "tau": (tau, robot.nv)}
        out = {name: checked_array(robot, name, value, width) for name, (value, width) in arrays.items()}
        lengths = {k: len(x) for k, x in out.items()}
        if len(set(lengths.values())) != 1:
            raise InvalidData(f"q, v, a, tau: expected the same number of rows, got {lengths}")
        n = lengths["q"]
        times = np.arange(n, dtype=float) if t is None else np.asarray(t, dtype=float).reshape(-1)
        if times.shape != (n,) or not np.all(np.isfinite(times)):
            raise InvalidData(f"t: expected {n} finite times [s], got shape {times.shape}")
        return cls(times, out["q"], out["v"], out["a"], out["tau"], source=source)

    def rows(self, index: Any) -> IdentificationData:
        """The samples ``index`` (a slice or an index array) only."""
        return replace(self, t=self.t[index], q=self.q[index], v=self.v[index], a=self.a[index], tau=self.tau[index])


def checked_array(robot: Robot, name: str, value: Any, width: int) -> FloatArray:
    """``value`` as a finite (N, width) array (a 1-D one when width = 1), or InvalidData naming the array and joint."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and width == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InvalidData(f"{name}: expected shape (N, {width}) for robot {robot.name!r}, got {arr.shape}")
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        names = robot.config_names if name == "q" else robot.dof_names
        row, col = (int(x) for x in bad[0])
        raise InvalidData(f"{name}: not finite at row {row} ({names[col]})", column=name, joint=names[col])
    return arr


def _finite_rows(robot: Robot, name: str, arr: FloatArray, where: str) -> None:
    """Refuse a non-finite entry of a per-joint array (N, nv), naming the array, its first bad row and joint."""
    bad = np.argwhere(~np.isfinite(arr.reshape(len(arr), -1)))
    if bad.size:
        row, col = (int(x) for x in bad[0])
        joint = robot.dof_names[col] if col < robot.nv else str(col)
        raise InvalidData(f"{name}: not finite at row {row} ({joint})", path=where, column=name, joint=joint)


def to_coordinates(robot: Robot, q: FloatArray) -> FloatArray:
    """Trajectory coordinates x = q ⊖ neutral of configurations (N, nq) → (N, nv) (angles of continuous joints)."""
    neutral = pin.neutral(robot.model)
    if not robot.has_continuous_joints:
        return np.asarray(q, dtype=float) - neutral
    return np.array([pin.difference(robot.model, neutral, row) for row in q]).reshape(len(q), robot.nv)


def to_configurations(robot: Robot, x: FloatArray) -> FloatArray:
    """Configurations neutral ⊕ x of trajectory coordinates (N, nv) → (N, nq)."""
    neutral = pin.neutral(robot.model)
    if not robot.has_continuous_joints:
        return np.asarray(x, dtype=float) + neutral
    return np.array([pin.integrate(robot.model, neutral, row) for row in x]).reshape(len(x), robot.nq)


def bare_name(header: str) -> str:
    """A header cell without its unit: ``"q_joint1 [rad]"`` → ``"q_joint1"``, ``"q_joint1[0] [1]"`` → ``"q_joint1[0]"``.

    Only brackets (or parentheses) after a blank at the end are a unit; ``"q_joint1[0]"`` stays.
    """
    return _UNIT.sub("", header.strip()).strip()


def parse_columns(text: str) -> dict[str, str]:
    """The CLI form ``q=enc_{},tau=cur_{}`` (or ``q_joint1=pos_a,...``) as a mapping.

    Raises:
        InvalidData: an item that is not ``key=name``.
    """
    out: dict[str, str] = {}
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        key, eq, value = item.partition("=")
        if not eq or not key.strip() or not value.strip():
            raise InvalidData(f"--columns: expected items KEY=NAME (e.g. q=enc_{{}},tau=cur_{{}}), got {item!r}")
        out[key.strip()] = value.strip()
    return out


def read_table(path: Path) -> tuple[list[str], FloatArray]:
    """The header (bare names) and the numbers of a CSV file (comma-separated, ``#`` comments skipped).

    Raises:
        InvalidData: the file is missing, empty, has no header or a cell that is not a number.
    """
    try:
        lines = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip() and not ln.startswith("#")]
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidData(f"cannot read it: {err}", path=str(path)) from None
    if len(lines) < 2:
        raise InvalidData("expected a header line and at least one row of numbers", path=str(path))
    header = [bare_name(c) for c in lines[0].split(",")]
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != len(header):
            raise InvalidData(
                f"line {k}: expected {len(header)} cells (as the header), got {len(cells)}", path=str(path)
            )
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise InvalidData(f"line {k}: a cell is not a number: {line[:80]!r}", path=str(path)) from None
    return header, np.array(rows, dtype=float)


def _find(header: Sequence[str], candidates: Sequence[str]) -> int | None:
    for name in candidates:
        if name in header:
            return header.index(name)
    lower = [h.lower() for h in header]
    for name in candidates:
        if name.lower() in lower:
            return lower.index(name.lower())
    return None


def _candidates(kind: str, entry: str, columns: Mapping[str, str]) -> list[str]:
    exact = columns.get(f"{kind}_{entry}")
    if exact is not None:
        return [exact]
    template = columns.get(kind)
    if template is not None:
        return [template.replace("{}", entry)]
    return [p.replace("{}", entry) for p in COLUMN_PATTERNS[kind]]


def _column_block(
    header: Sequence[str], table: FloatArray, kind: str, entries: Sequence[str], columns: Mapping[str, str]
) -> tuple[FloatArray | None, list[str]]:
    """The columns of one quantity for the given entries, or None and the names not found."""
    idx, missing = [], []
    for entry in entries:
        i = _find(header, _candidates(kind, entry, columns))
        (missing.append(entry) if i is None else idx.append(i))
    if missing:
        return None, missing
    return table[:, idx], []


def _positions(
    robot: Robot, header: Sequence[str], table: FloatArray, columns: Mapping[str, str], path: str
) -> FloatArray:
    """Positions as trajectory coordinates x (N, nv): configuration columns, or angles for continuous joints."""
    block, _ = _column_block(header, table, "q", robot.config_names, columns)
    if block is not None:
        x = to_coordinates(robot, block)
        return np.unwrap(x, axis=0) if robot.has_continuous_joints else x
    angles, missing = _column_block(header, table, "q", robot.dof_names, columns)
    if angles is None:
        tried = ", ".join(_candidates("q", missing[0], columns))
        raise InvalidData(
            f"no position column for joint {missing[0]!r} (tried {tried}; the file has: {', '.join(header[:12])}"
            f"{' ...' if len(header) > 12 else ''}); map names with columns / --columns q=NAME_{{}}",
            path=path,
            column=f"q_{missing[0]}",
            joint=missing[0],
        )
    return angles


def _time(header: Sequence[str], table: FloatArray, columns: Mapping[str, str], path: str) -> FloatArray:
    i = _find(header, [columns["t"]] if "t" in columns else TIME_NAMES)
    if i is None:
        raise InvalidData(
            f"no time column (tried {', '.join(TIME_NAMES)}); name it with columns / --columns t=NAME",
            path=path,
            column="t",
        )
    t = table[:, i]
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise InvalidData(f"time column {header[i]!r}: not finite at row {int(bad[0])} ({t[bad[0]]})", path=path,
                          column=header[i])  # fmt: skip
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise InvalidData(f"time does not increase at row {k + 1} ({t[k]:.9g} → {t[k + 1]:.9g} s)", path=path)
    if steps.size and np.max(np.abs(steps - np.median(steps))) > 0.1 * np.median(steps):
        raise InvalidData(
            f"sampling is not uniform (steps from {steps.min():.3g} to {steps.max():.3g} s): resample it first",
            path=path,
            column="t",
        )
    return t


def record_path(source: str | os.PathLike) -> Path:
    """The table of a source: a run folder's record file (:func:`~ctc.record.files.record_in`), or the file itself.

    Raises:
        InvalidData: neither a file nor a folder with a record file.
    """
    path = Path(source).expanduser()
    if path.is_dir():
        path = record_in(path) or path / RECORD_FILES["parquet"]
    if not path.is_file():
        raise InvalidData(
            f"no such file (expected a CSV or a ctc run folder with {', '.join(RECORD_FILES.values())})", path=str(path)
        )
    return path


def record_table(path: Path) -> tuple[list[str], FloatArray]:
    """The header (bare names) and numbers of a ctc record file in binary form (``.parquet``, ``.npz``).

    Raises:
        InvalidData: not a ctc record.
    """
    try:
        layout, arrays, _ = read_record_file(path)
    except CtcError as err:
        raise InvalidData(str(err), path=str(path)) from None
    header = record_columns(layout.q_names, layout.v_names, layout.q_units, layout.prismatic, layout.fields)
    table = np.column_stack([arrays["t"], *(arrays[name] for name, _, _ in layout.fields)])
    return [bare_name(c) for c in header], table


def read_data(
    source: str | os.PathLike,
    robot: Robot,
    *,
    columns: Mapping[str, str] | None = None,
    cutoff_hz: float | None = None,
    torque_timing: str = DEFAULT_TORQUE_TIMING,
) -> IdentificationData:
    """Read a run folder or any CSV of a motion of ``robot`` (module docstring).

    Args:
        source: a ctc run folder or a CSV file.
        robot: the robot the columns are named after (its ``dof_names``).
        columns: name mapping, ``{"q": "enc_{}"}`` or ``{"q_joint1": "pos_a"}`` (keys t, q, v, a, tau).
        cutoff_hz: low-pass cut-off [Hz] for estimated derivatives; default 10× the motion's bandwidth.
        torque_timing: "sampled" (τ_k at t_k) or "held" (τ_k over [t_k, t_{k+1}): shifted half a
            step when the accelerations are estimated); see :mod:`ctc.identification.filtering`.

    Raises:
        InvalidData: the file is missing or not a table; no time, position or torque column for a
            joint (the column tried and the joint are named); time not increasing or not uniform.
        InvalidConfig: an unknown torque timing.
    """
    timing = check_torque_timing(torque_timing)
    path = record_path(source)
    header, table = record_table(path) if path.suffix.lower() in (".parquet", ".npz") else read_table(path)
    cols = dict(columns or {})
    where = str(path)
    t = _time(header, table, cols, where)
    x = _positions(robot, header, table, cols, where)
    tau, missing = _column_block(header, table, "tau", robot.dof_names, cols)
    if tau is None:
        tried = ", ".join(_candidates("tau", missing[0], cols))
        raise InvalidData(
            f"no torque column for joint {missing[0]!r} (tried {tried}); "
            "map names with columns / --columns tau=NAME_{}",
            path=where,
            column=f"tau_{missing[0]}",
            joint=missing[0],
        )
    v, _ = _column_block(header, table, "v", robot.dof_names, cols)
    a, _ = _column_block(header, table, "a", robot.dof_names, cols)
    return _assemble(robot, t, x, v, a, tau, where, cutoff_hz, timing)


def data_from_result(
    robot: Robot, result: Any, cutoff_hz: float | None = None, torque_timing: str = DEFAULT_TORQUE_TIMING
) -> IdentificationData:
    """Identification data from a :class:`~ctc.record.result.SimulationResult` (its ``a`` when it records one)."""
    timing = check_torque_timing(torque_timing)
    a = getattr(result, "a", None)
    return _assemble(robot, result.t, _unwrapped(robot, result.q), result.v, a, result.tau, "record", cutoff_hz, timing)


def _unwrapped(robot: Robot, q: FloatArray) -> FloatArray:
    """Trajectory coordinates of configurations (N, nq) → (N, nv), continuous joints' angles unwrapped."""
    x = to_coordinates(robot, q)
    return np.unwrap(x, axis=0) if robot.has_continuous_joints else x


def _assemble(
    robot: Robot,
    t: FloatArray,
    x: FloatArray,
    v: FloatArray | None,
    a: FloatArray | None,
    tau: FloatArray,
    where: str,
    cutoff_hz: float | None = None,
    timing: TorqueTiming = DEFAULT_TORQUE_TIMING,
) -> IdentificationData:
    """Positions, measured v, a if any, torques → data (derivatives estimated where missing).

    Every array is checked finite first: the filter would spread one NaN over the whole record.
    """
    for name, arr in (("q", x), ("v", v), ("a", a), ("tau", tau)):
        if arr is not None:
            _finite_rows(robot, name, np.asarray(arr, dtype=float), where)
    if v is not None and a is not None:
        q = to_configurations(robot, x)
        return _recorded(IdentificationData.from_arrays(robot, q, v, a, tau, t=t, source=where), timing)
    if len(t) < 20:
        raise InvalidData(f"{len(t)} rows are too few to estimate velocities and accelerations", path=where)
    lowpass = LowPass.of(t, x, cutoff_hz)
    trim = lowpass.edge_samples
    if len(t) <= 2 * trim + 10:
        raise InvalidData(f"{len(t)} rows are too few for a cut-off of {lowpass.cutoff_hz:.3g} Hz", path=where)
    x, v, a = lowpass.derivatives(t, x, v)
    tau = align_torque(np.asarray(tau, dtype=float), timing)
    keep = slice(trim, len(t) - trim)
    data = IdentificationData.from_arrays(
        robot, to_configurations(robot, x[keep]), v[keep], a[keep], tau[keep], t=t[keep], source=where
    )
    how = (
        f"filtered: Butterworth order {FILTER_ORDER}, zero-phase, {lowpass.describe()}, central differences; "
        f"regressor and torques filtered alike, 1 sample in {lowpass.decimation} fitted"
    )
    shift = 0.5 / lowpass.fs if timing == "held" else 0.0
    return replace(data, derivatives=how, lowpass=lowpass, torque_timing=timing, torque_shift_s=shift)


def _recorded(data: IdentificationData, timing: TorqueTiming) -> IdentificationData:
    """Data with recorded accelerations: no torque shift under either timing (a warning when "held" was asked)."""
    if timing == "held":
        warnings.warn(
            f"{data.source}: torque timing 'held' makes no shift: the accelerations are recorded, and each "
            "torque is taken as the one that produced the acceleration of its row",
            UserWarning,
            stacklevel=4,
        )
    return replace(data, torque_timing=timing)


def _from_mapping(
    robot: Robot, source: Mapping[str, Any], cutoff_hz: float | None, timing: TorqueTiming
) -> IdentificationData:
    """A mapping of arrays: q, tau and v, a (t optional), or t, q, tau (v optional): v, a estimated."""
    missing = [k for k in ("q", "tau") if k not in source]
    if "v" in source and "a" in source and not missing:
        data = IdentificationData.from_arrays(
            robot, source["q"], source["v"], source["a"], source["tau"], t=source.get("t")
        )
        return _recorded(data, timing)
    if "t" not in source:
        missing.append("t")
    if missing:
        raise InvalidData(
            f"arrays {', '.join(missing)} missing (expected q, v, a, tau and optionally t; or t, q, tau and "
            "optionally v, with the missing derivatives estimated)"
        )
    q = checked_array(robot, "q", source["q"], robot.nq)
    tau = checked_array(robot, "tau", source["tau"], robot.nv)
    v = None if source.get("v") is None else checked_array(robot, "v", source["v"], robot.nv)
    t = np.asarray(source["t"], dtype=float).reshape(-1)
    if t.shape != (len(q),) or len(tau) != len(q) or (v is not None and len(v) != len(q)):
        raise InvalidData(f"t, q, tau: expected the same number of rows, got {len(t)}, {len(q)}, {len(tau)}")
    if not np.all(np.isfinite(t)):
        raise InvalidData("t: expected finite times [s]", column="t")
    t = _time(["t"], t[:, None], {}, "arrays")  # increasing and uniform, as a CSV's time column
    return _assemble(robot, t, _unwrapped(robot, q), v, None, tau, "arrays", cutoff_hz, timing)


def as_data(
    source: DataSource,
    robot: Robot,
    *,
    columns: Mapping[str, str] | None = None,
    cutoff_hz: float | None = None,
    torque_timing: str = DEFAULT_TORQUE_TIMING,
) -> IdentificationData:
    """Any accepted data source as :class:`IdentificationData`.

    Args:
        source: IdentificationData; a path (run folder or CSV); a ``SimulationResult``; a mapping
            with arrays ``q``, ``v``, ``a``, ``tau`` (and optionally ``t``), or ``t``, ``q``, ``tau``
            (and optionally ``v``) whose missing derivatives are estimated; or a tuple
            ``(q, v, a, tau)`` or ``(t, q, v, a, tau)``.
        robot: the robot.
        columns: CSV column mapping (:func:`~ctc.identification.data.read_data`).
        cutoff_hz: low-pass cut-off for estimated derivatives [Hz].
        torque_timing: "sampled" or "held" (:func:`read_data`); IdentificationData keeps its own.

    Raises:
        InvalidData: unreadable data, missing columns or arrays (named).
        InvalidConfig: an unknown torque timing.
    """
    timing = check_torque_timing(torque_timing)
    if isinstance(source, IdentificationData):
        return source
    if isinstance(source, str | os.PathLike):
        return read_data(source, robot, columns=columns, cutoff_hz=cutoff_hz, torque_timing=timing)
    if isinstance(source, tuple | list) and len(source) in (4, 5):  # (q, v, a, tau) or (t, q, v, a, tau)
        t, q, v, a, tau = source if len(source) == 5 else (None, *source)
        return _recorded(IdentificationData.from_arrays(robot, q, v, a, tau, t=t), timing)
    if isinstance(source, Mapping):
        return _from_mapping(robot, source, cutoff_hz, timing)
    if hasattr(source, "tau") and hasattr(source, "q"):
        return data_from_result(robot, source, cutoff_hz, timing)
    raise InvalidData(f"expected a path, a SimulationResult, arrays or IdentificationData, got {type(source).__name__}")


def recorded_plant(source: DataSource) -> dict[str, Any]:
    """The ``[plant]`` table of a ctc run's ``config.toml`` (empty when the source is not a run or has none)."""
    from ctc.spec.run_spec import read_toml

    if not isinstance(source, str | os.PathLike):
        return {}
    try:
        folder = record_path(source).parent
        doc = read_toml(folder / "config.toml", "config")  # a regular file of at most 8 MiB
    except (CtcError, OSError, ValueError, tomllib.TOMLDecodeError):
        return {}
    plant = doc.get("plant")
    return plant if isinstance(plant, dict) else {}


def recorded_smoothing(source: DataSource) -> float | None:
    """The plant's Coulomb smoothing ε of a ctc run (``config.toml`` ``[plant] coulomb_smoothing``), if any."""
    value = recorded_plant(source).get("coulomb_smoothing")
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None
