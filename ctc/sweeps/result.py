"""The result of a sweep: its table of figures, its summary, where it was written, and replays."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ctc.exceptions import CtcError
from ctc.sweeps.cases import CaseSet
from ctc.sweeps.replay import Replay, replay
from ctc.sweeps.spec import SweepSpec

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

__all__ = ["SweepResult"]


@dataclass(frozen=True)
class SweepResult:
    """What :func:`ctc.sweep` returns.

    Attributes:
        spec: the sweep's spec.
        table: one row per case, sorted by id (the columns of :mod:`ctc.sweeps.metrics`), a pyarrow Table.
        summary: the facts of ``summary.json`` (:func:`ctc.sweeps.summary.sweep_summary`).
        folder: the sweep's folder, or None for a sweep kept in memory.
        files: the files written (results, summary, figures).
    """

    spec: SweepSpec
    table: pa.Table
    summary: dict[str, Any]
    folder: Path | None = None
    files: list[Path] = field(default_factory=list)

    def to_pandas(self) -> pd.DataFrame:
        """The table as a pandas DataFrame (per-joint figures as arrays in their cells).

        Raises:
            CtcError: pandas is not installed.
        """
        try:
            import pandas  # noqa: F401 - pyarrow converts with it
        except ImportError:
            raise CtcError("SweepResult.to_pandas needs pandas: pip install pandas") from None
        return self.table.to_pandas()

    @property
    def counts(self) -> dict[str, int]:
        """Cases by status: completed, diverged, failed."""
        return dict(self.summary["counts"])

    @property
    def best(self) -> dict[str, Any] | None:
        """The best case's row by the spec's criterion (``summary["criterion"]``), or None."""
        return self.summary["best"]

    def row(self, case_id: str) -> dict[str, Any]:
        """The row of a case, by its id.

        Raises:
            KeyError: no case has this id.
        """
        import pyarrow.compute as pc

        rows = self.table.filter(pc.equal(self.table.column("id"), case_id)).to_pylist()
        if not rows:
            raise KeyError(f"no case has the id {case_id!r}")
        return rows[0]

    def replay(self, case: str | int, out: str | os.PathLike[str] | None = None, *, figures: bool = True) -> Replay:
        """Run one case again with its full record, its run folder in ``out`` if given (:func:`~ctc.sweeps.replay`).

        It runs on the engine its row names.
        """
        try:
            engine = self.row(CaseSet(self.spec).find(case).id).get("engine")
        except KeyError:  # no such case (replay says so) or no row: the sweep's rule
            engine = None
        return replay(self.spec, case, out, figures=figures, engine=engine)
