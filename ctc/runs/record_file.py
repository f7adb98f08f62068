"""A run folder's record: ``record.csv``, or ``record.npz`` when memory runs out while writing it.

The CSV is written a chunk of rows at a time (:meth:`~ctc.result.SimulationResult.write_csv`).
Should that still raise :class:`MemoryError`, the simulated run is not lost: the record goes to
``record.npz`` instead (NumPy's uncompressed archive of the arrays and names, read by
``numpy.load``; no pickles), and a note says so. :func:`read_record` reads either.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ctc.engines.contract import RunStatus
from ctc.exceptions import CtcError
from ctc.result import FIELDS, OPTIONAL_FIELDS, SimulationResult
from ctc.runs.atomic import open_atomic
from ctc.runs.folder import RunDir
from ctc.runs.targets import RECORD_FILE, RECORD_NPZ

_ARRAYS = ("t", *(f[0] for f in FIELDS))


def write_record(out: RunDir, result: SimulationResult) -> tuple[str, list[str]]:
    """Stage the record in ``out``: record.csv, or record.npz after a MemoryError.

    Returns:
        the file name written, and the notes (one when the fallback was taken).

    Raises:
        MemoryError: not even the binary record could be written.
        OSError: the file cannot be written (disk full ...).
    """
    try:
        with open_atomic(out.path_for(RECORD_FILE)) as f:
            result.write_csv(f)
        return RECORD_FILE, []
    except MemoryError:
        pass
    with open_atomic(out.path_for(RECORD_NPZ), "wb") as f:
        save_npz(f, result)
    return RECORD_NPZ, [
        f"not enough memory to write {RECORD_FILE}: the record is in {RECORD_NPZ} (numpy.load reads it)"
    ]


def save_npz(file, result: SimulationResult) -> None:
    """Write the record's arrays (the optional ones it has too), names and units as an ``.npz`` archive."""
    arrays = {name: getattr(result, name) for name in _ARRAYS}
    arrays.update({f[0]: getattr(result, f[0]) for f in OPTIONAL_FIELDS if getattr(result, f[0]) is not None})
    names = {"q_names": np.array(result.q_names, dtype=str), "v_names": np.array(result.v_names, dtype=str)}
    units = {
        "q_units": np.array(result.q_units or ["rad"] * len(result.q_names), dtype=str),
        "prismatic": np.array(result.prismatic or [False] * len(result.v_names), dtype=bool),
    }
    np.savez(file, **{**arrays, **names, **units})


def load_npz(path: Path, status: RunStatus = "completed") -> SimulationResult:
    """Read a record written by :func:`save_npz`.

    Raises:
        CtcError: the file is missing or is not such an archive.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            a = {name: np.array(data[name], dtype=float) for name in _ARRAYS}
            optional = {f[0]: np.array(data[f[0]], dtype=float) for f in OPTIONAL_FIELDS if f[0] in data.files}
            q_names, v_names = ([str(n) for n in data[k]] for k in ("q_names", "v_names"))
            q_units = [str(u) for u in data["q_units"]] if "q_units" in data.files else None
            prismatic = [bool(p) for p in data["prismatic"]] if "prismatic" in data.files else None
    except (OSError, KeyError, ValueError) as err:
        raise CtcError(f"{path}: not a readable ctc record ({err})") from err
    return SimulationResult(
        t=a["t"], q=a["q"], v=a["v"], q_des=a["q_des"], v_des=a["v_des"], a_des=a["a_des"], tau=a["tau"],
        e=a["e"], e_dot=a["e_dot"], q_names=q_names, v_names=v_names, status=status, q_units=q_units,
        prismatic=prismatic, a=optional.get("a"), tau_cmd=optional.get("tau_cmd"), q_meas=optional.get("q_meas"),
        v_meas=optional.get("v_meas"),
    )  # fmt: skip


def read_record(folder: Path, status: RunStatus = "completed") -> SimulationResult:
    """The record of a run folder: record.csv, else record.npz.

    Raises:
        CtcError: the folder holds neither (it is not a ctc result folder), or the file is no record.
    """
    if (folder / RECORD_FILE).is_file():
        return SimulationResult.from_csv(folder / RECORD_FILE, status=status)
    if (folder / RECORD_NPZ).is_file():
        return load_npz(folder / RECORD_NPZ, status=status)
    raise CtcError(f"{folder}: not a ctc result folder (no {RECORD_FILE})")
