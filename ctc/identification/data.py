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
  ``a_``/``acc_``/``acceleration_``/``ddq_``/``qdd_`` likewise, both optional). Units in brackets
  after a name (``q_joint1 [rad]``) are ignored. Other names are mapped with ``columns``:
  ``{"q": "enc_{}", "tau": "cur_{}"}`` (``{}`` is the joint name) or ``{"q_joint1": "pos_a"}``;
  on the command line ``--columns q=enc_{},tau=cur_{}``;
- arrays (:meth:`IdentificationData.from_arrays`).

Missing velocities and accelerations are estimated from the positions by zero-phase low-pass
filtering (Butterworth of order 4, forward and backward: ``scipy.signal.sosfiltfilt``) and central
differences; the torques pass through the same filter (parallel filtering, so measured and
predicted torques see the same attenuation). The signals are padded by odd extension over four
cut-off periods before filtering, and four cut-off periods are dropped at each end after it (the
filter's edge transient; on a noise-free 1 kHz record this leaves errors of ~10⁻⁵ in the base
parameters, against ~10⁻² when one period is dropped). The default cut-off is 10× the motion's
bandwidth (the frequency below which 99.9 % of the positions' power lies, mean removed, Hann
window), at most 0.4× the sampling rate.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.exceptions import CtcError, InvalidData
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
#: Order of the Butterworth filter.
FILTER_ORDER = 4
#: Default cut-off = this × the motion's bandwidth.
CUTOFF_FACTOR = 10.0
#: The cut-off is at most this fraction of the sampling rate (Nyquist = 0.5).
MAX_CUTOFF_FRACTION = 0.4
#: Cut-off periods of odd padding before filtering, and dropped at each end after it (edge transients).
EDGE_PERIODS = 4.0
_UNIT = re.compile(r"\s*[\[(].*[\])]\s*$")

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
        tau: joint torques [N m], shape (N, nv).
        source: where they came from (a file path, or "arrays").
        derivatives: "recorded" (all columns were in the source) or how v and a were estimated.
        cutoff_hz: the low-pass cut-off [Hz] when v or a were estimated, else None.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    a: FloatArray
    tau: FloatArray
    source: str = "arrays"
    derivatives: str = "recorded"
    cutoff_hz: float | None = None

    @property
    def n(self) -> int:
        """Number of samples N."""
        return len(self.t)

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
        out: dict[str, FloatArray] = {}
        for name, (value, width) in arrays.items():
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
            out[name] = arr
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
    """A header cell without its unit: ``"q_joint1 [rad]"`` → ``"q_joint1"``."""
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


def motion_bandwidth(x: FloatArray, fs: float, fraction: float = 0.999) -> float:
    """The frequency [Hz] below which ``fraction`` of the power of each column of x lies (mean removed, Hann window)."""
    n = len(x)
    window = np.hanning(n)[:, None]
    power = np.abs(np.fft.rfft((x - x.mean(axis=0)) * window, axis=0)) ** 2  # (n//2 + 1, nv)
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    total = power.sum(axis=0)
    band = 0.0
    for j in range(x.shape[1]):
        if total[j] <= 0:
            continue
        k = int(np.searchsorted(np.cumsum(power[:, j]) / total[j], fraction))
        band = max(band, float(freqs[min(k, len(freqs) - 1)]))
    return band


def choose_cutoff(x: FloatArray, fs: float) -> float:
    """The default cut-off [Hz]: 10× the bandwidth of x, within (0, 0.4·fs]."""
    band = motion_bandwidth(x, fs)
    cap = MAX_CUTOFF_FRACTION * fs
    return cap if band <= 0 else min(CUTOFF_FACTOR * band, cap)


def lowpass(x: FloatArray, fs: float, cutoff_hz: float) -> FloatArray:
    """Zero-phase Butterworth low-pass (order 4, forward and backward) of each column of x, shape kept."""
    from scipy.signal import butter, sosfiltfilt

    sos = butter(FILTER_ORDER, cutoff_hz, btype="low", fs=fs, output="sos")
    pad = min(round(EDGE_PERIODS * fs / cutoff_hz), len(x) - 1)  # odd extension over several cut-off periods
    return sosfiltfilt(sos, x, axis=0, padlen=pad)


def estimate_derivatives(
    t: FloatArray, x: FloatArray, v: FloatArray | None, cutoff_hz: float | None
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """Filtered positions, velocities and accelerations from positions x (N, nv) (and v if measured).

    Returns:
        x_f, v, a (each (N, nv)) and the cut-off used [Hz].
    """
    fs = 1.0 / float(np.median(np.diff(t)))
    cutoff = choose_cutoff(x, fs) if cutoff_hz is None else float(cutoff_hz)
    if not (math.isfinite(cutoff) and 0 < cutoff < fs / 2):
        raise InvalidData(f"cut-off {cutoff_hz!r} Hz: expected a frequency in (0, {fs / 2:g}) Hz (Nyquist)")
    x_f = lowpass(x, fs, cutoff)
    v_f = np.gradient(x_f, t, axis=0) if v is None else lowpass(v, fs, cutoff)
    return x_f, v_f, np.gradient(v_f, t, axis=0), cutoff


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
) -> IdentificationData:
    """Read a run folder or any CSV of a motion of ``robot`` (module docstring).

    Args:
        source: a ctc run folder or a CSV file.
        robot: the robot the columns are named after (its ``dof_names``).
        columns: name mapping, ``{"q": "enc_{}"}`` or ``{"q_joint1": "pos_a"}`` (keys t, q, v, a, tau).
        cutoff_hz: low-pass cut-off [Hz] for estimated derivatives; default 10× the motion's bandwidth.

    Raises:
        InvalidData: the file is missing or not a table; no time, position or torque column for a
            joint (the column tried and the joint are named); time not increasing or not uniform.
    """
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
    return _assemble(robot, t, x, v, a, tau, where, cutoff_hz)


def data_from_result(robot: Robot, result: Any, cutoff_hz: float | None = None) -> IdentificationData:
    """Identification data from a :class:`~ctc.record.result.SimulationResult` (its ``a`` when it records one)."""
    x = to_coordinates(robot, result.q)
    if robot.has_continuous_joints:
        x = np.unwrap(x, axis=0)
    a = getattr(result, "a", None)
    return _assemble(robot, result.t, x, result.v, a, result.tau, "record", cutoff_hz)


def _assemble(
    robot: Robot,
    t: FloatArray,
    x: FloatArray,
    v: FloatArray | None,
    a: FloatArray | None,
    tau: FloatArray,
    where: str,
    cutoff_hz: float | None = None,
) -> IdentificationData:
    """Positions, measured v, a if any, torques → data (derivatives estimated where missing)."""
    cutoff = None
    how = "recorded"
    if v is None or a is None:
        if len(t) < 20:
            raise InvalidData(f"{len(t)} rows are too few to estimate velocities and accelerations", path=where)
        x, v, a, cutoff = estimate_derivatives(t, x, v, cutoff_hz)
        fs = 1.0 / float(np.median(np.diff(t)))
        tau = lowpass(tau, fs, cutoff)
        trim = math.ceil(EDGE_PERIODS * fs / cutoff)
        if len(t) <= 2 * trim + 10:
            raise InvalidData(f"{len(t)} rows are too few for a cut-off of {cutoff:.3g} Hz", path=where)
        keep = slice(trim, len(t) - trim)
        t, x, v, a, tau = t[keep], x[keep], v[keep], a[keep], tau[keep]
        how = f"filtered: Butterworth order {FILTER_ORDER}, zero-phase, cut-off {cutoff:.4g} Hz, central differences"
    q = to_configurations(robot, x)
    data = IdentificationData.from_arrays(robot, q, v, a, tau, t=t, source=where)
    return replace(data, derivatives=how, cutoff_hz=cutoff)


def as_data(
    source: DataSource,
    robot: Robot,
    *,
    columns: Mapping[str, str] | None = None,
    cutoff_hz: float | None = None,
) -> IdentificationData:
    """Any accepted data source as :class:`IdentificationData`.

    Args:
        source: IdentificationData; a path (run folder or CSV); a ``SimulationResult``; a mapping
            with arrays ``q``, ``v``, ``a``, ``tau`` (and optionally ``t``); or a tuple
            ``(q, v, a, tau)`` or ``(t, q, v, a, tau)``.
        robot: the robot.
        columns: CSV column mapping (:func:`~ctc.identification.data.read_data`).
        cutoff_hz: low-pass cut-off for estimated derivatives [Hz].
    """
    if isinstance(source, IdentificationData):
        return source
    if isinstance(source, str | os.PathLike):
        return read_data(source, robot, columns=columns, cutoff_hz=cutoff_hz)
    if isinstance(source, tuple | list) and len(source) in (4, 5):  # (q, v, a, tau) or (t, q, v, a, tau)
        t, q, v, a, tau = source if len(source) == 5 else (None, *source)
        return IdentificationData.from_arrays(robot, q, v, a, tau, t=t)
    if isinstance(source, Mapping):
        missing = [k for k in ("q", "v", "a", "tau") if k not in source]
        if missing:
            raise InvalidData(f"arrays {', '.join(missing)} missing (expected q, v, a, tau and optionally t)")
        return IdentificationData.from_arrays(
            robot, source["q"], source["v"], source["a"], source["tau"], t=source.get("t")
        )
    if hasattr(source, "tau") and hasattr(source, "q"):
        return data_from_result(robot, source, cutoff_hz)
    raise InvalidData(f"expected a path, a SimulationResult, arrays or IdentificationData, got {type(source).__name__}")


def recorded_smoothing(source: DataSource) -> float | None:
    """The plant's Coulomb smoothing ε of a ctc run (``config.toml`` ``[plant] coulomb_smoothing``), if any."""
    if not isinstance(source, str | os.PathLike):
        return None
    try:
        folder = record_path(source).parent
        doc = tomllib.loads((folder / "config.toml").read_text())
    except (OSError, ValueError, tomllib.TOMLDecodeError):
        return None
    value = doc.get("plant", {}).get("coulomb_smoothing") if isinstance(doc.get("plant"), dict) else None
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None
