"""A run folder's record: ``record.parquet`` (the default), ``record.csv`` or ``record.npz``.

The format is chosen per run (``ctc simulate --record csv``; :mod:`ctc.record.files` says what each
is for). Should writing the CSV raise :class:`MemoryError`, the simulated run is not lost: the
record goes to ``record.npz`` instead (NumPy's uncompressed archive, no pickles), and a note says
so. :func:`read_record` reads whichever the folder holds.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ctc.atomic import open_atomic
from ctc.names import RunStatus
from ctc.record.files import RECORD_FILES, RecordFormat
from ctc.record.result import SimulationResult

__all__ = ["read_record", "write_record"]


def write_record(
    path_for: Callable[[str], Path], result: SimulationResult, fmt: RecordFormat = "parquet"
) -> tuple[str, list[str]]:
    """Write the record in format ``fmt`` at ``path_for(name)`` (a run folder's staging); npz after a MemoryError.

    Returns:
        the file name written, and the notes (one when the fallback was taken).

    Raises:
        MemoryError: not even the binary record could be written.
        OSError: the file cannot be written (disk full ...).
    """
    name = RECORD_FILES[fmt]
    try:
        with open_atomic(path_for(name), "wb") as f:
            result.write(f, fmt)
        return name, []
    except MemoryError:
        if fmt == "npz":
            raise
    fallback = RECORD_FILES["npz"]
    with open_atomic(path_for(fallback), "wb") as f:
        result.write(f, "npz")
    return fallback, [f"not enough memory to write {name}: the record is in {fallback} (numpy.load reads it)"]


def read_record(folder: Path, status: RunStatus = "completed") -> SimulationResult:
    """The record of a run folder, whichever format it holds (:meth:`SimulationResult.load`).

    Raises:
        CtcError: the folder holds no record file (it is not a ctc result folder), or the file is no record.
    """
    return SimulationResult.load(folder, status=status)
