"""The file of ``--trajectory FILE``: a TOML ``[trajectory]`` table, or a data table (CSV, Parquet, a ctc record)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ctc.exceptions import InvalidConfig
from ctc.trajectories.base import Trajectory
from ctc.trajectories.config import trajectory_from_toml
from ctc.trajectories.data import DataTrajectory
from ctc.trajectories.table import TABLE_SUFFIXES

__all__ = ["trajectory_file"]


def trajectory_file(path: str | None) -> Trajectory | None:
    """The trajectory of a file (None: no file given).

    - ``*.toml``: a ``[trajectory]`` table (or a document that is one: ``kind = ...`` at its top); a relative
      ``file`` in it is taken from the TOML file's folder;
    - ``*.csv``, ``*.parquet``, ``*.npz``: ``kind = "data"`` of that file (:mod:`ctc.trajectories.table`).

    Raises:
        InvalidConfig: another suffix, a missing or malformed TOML file, a document without a trajectory table.
        InvalidData: a data file that cannot be read (named).
    """
    if path is None:
        return None
    file = Path(path).expanduser()
    suffix = file.suffix.lower()
    if suffix in TABLE_SUFFIXES:
        return DataTrajectory(file=str(file))
    if suffix != ".toml":
        raise InvalidConfig("--trajectory", f"expected a .toml [trajectory] table or a data file "
                            f"({', '.join(TABLE_SUFFIXES)}), got {path!r}")  # fmt: skip
    table = _table(file)
    given = table.get("file")
    if isinstance(given, str) and not Path(given).expanduser().is_absolute():
        table = {**table, "file": str(file.parent / Path(given).expanduser())}
    return trajectory_from_toml(table, "trajectory")


def _table(file: Path) -> dict[str, Any]:
    from ctc.spec.run_spec import read_toml

    doc = read_toml(file, "trajectory")  # a regular file of at most 8 MiB
    table = doc.get("trajectory", doc)
    if not isinstance(table, dict) or "kind" not in table:
        raise InvalidConfig(str(file), "expected a [trajectory] table with its kind (or kind = ... at the top)")
    return table
