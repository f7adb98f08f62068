"""The folder of a sweep: its spec, its finished chunks, and the final results; resumable.

::

    DIR/spec.json          the canonical spec the folder was started with (and ctc's version)
    DIR/parts/*.arrow      the finished cases' rows (Arrow IPC files, read back memory-mapped, no copy),
                           a file every second or so, each written atomically
    DIR/results.parquet    every case, sorted by id (written when all are done)
    DIR/summary.json       counts, quantiles, the best case (:mod:`ctc.sweeps.summary`)
    DIR/*.png              the figures (:mod:`ctc.sweeps.figures`)

A chunk's file appears whole or not at all (written to a temporary file, flushed and renamed), so
a sweep killed at any moment (``kill -9`` included) loses only the chunks in flight: the same
command skips the cases of the files there and runs the rest, and the final table is the one an
uninterrupted sweep writes. A folder started by another spec is refused with the keys that differ
(:func:`~ctc.sweeps.spec.spec_diff`), unless ``force``, which starts it anew; a folder of files
that no sweep wrote is refused too, unless ``force`` (its files are left alone).
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ctc.atomic import open_atomic, write_atomic
from ctc.exceptions import OutputDirError
from ctc.runs import strict_json
from ctc.sweeps.spec import spec_diff
from ctc.sweeps.table import pyarrow_module, sorted_by_id, write_parquet
from ctc.version import __version__

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = ["PARTS", "RESULTS", "SPEC_FILE", "SUMMARY", "SweepFolder"]

SPEC_FILE, PARTS, RESULTS, SUMMARY = "spec.json", "parts", "results.parquet", "summary.json"
FIGURE_SUFFIX = ".png"


class SweepFolder:
    """The output folder of one sweep, opened for writing (resumed when started by the same spec).

    Args:
        path: the folder (made if missing).
        spec: the canonical spec (:meth:`~ctc.sweeps.spec.SweepSpec.canonical`).
        force: start anew a folder of another spec; write into a folder that holds other files.

    Raises:
        OutputDirError: the folder was started by another spec (the differing keys named), or holds
            files that no sweep wrote, or cannot be written.
    """

    def __init__(self, path: str | os.PathLike[str], spec: dict[str, Any], *, force: bool = False) -> None:
        self.path = Path(path).expanduser().resolve()
        self.parts = self.path / PARTS
        if self.path.exists() and not self.path.is_dir():
            raise OutputDirError(f"{self.path} is a file, not a folder")
        recorded = self._recorded_spec()
        if recorded is None:
            foreign = sorted(p.name for p in self.path.iterdir()) if self.path.is_dir() else []
            if foreign and not force:
                raise OutputDirError(
                    f"{self.path} holds files that no sweep wrote ({', '.join(foreign[:5])}): give another "
                    "folder, or --force to write beside them"
                )
        elif recorded != spec:
            differ = spec_diff(recorded, spec)
            if not force:
                raise OutputDirError(
                    f"{self.path} was started by another spec; it differs in {', '.join(differ) or 'its layout'}: "
                    "give another folder, or --force to start it anew"
                )
            self._clear()
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
            if recorded != spec:
                text = strict_json.dumps({"ctc_version": __version__, "spec": spec}, indent=2)
                write_atomic(self.path / SPEC_FILE, text + "\n")
        except OSError as err:
            raise OutputDirError(f"cannot write the sweep in {self.path}: {err}") from err
        for stale in self.parts.glob(".*.tmp"):  # a chunk being written when the last run was killed
            stale.unlink(missing_ok=True)

    def _recorded_spec(self) -> dict[str, Any] | None:
        try:
            recorded = json.loads((self.path / SPEC_FILE).read_text())["spec"]
        except (OSError, ValueError, KeyError, TypeError):
            return None
        return current_form(recorded)

    def _clear(self) -> None:
        """Remove what the previous sweep wrote (its parts, results, summary and figures)."""
        shutil.rmtree(self.parts, ignore_errors=True)
        for name in (RESULTS, SUMMARY, SPEC_FILE):
            (self.path / name).unlink(missing_ok=True)
        for figure in self.path.glob(f"*{FIGURE_SUFFIX}"):
            figure.unlink(missing_ok=True)

    def part_files(self) -> list[Path]:
        """The finished chunks' files, by name."""
        return sorted(self.parts.glob("part-*.arrow"))

    def done_ids(self) -> set[str]:
        """The ids of the cases already finished."""
        done: set[str] = set()
        for part in self.part_files():
            done.update(_read_part(part).column("id").to_pylist())
        return done

    def write_part(self, table: pa.Table) -> Path:
        """Write finished rows as one part (named by its first case id and size; atomic)."""
        first = min(table.column("id").to_pylist())
        path = self.parts / f"part-{first}-{table.num_rows}.arrow"
        ipc = pyarrow_module().ipc
        with open_atomic(path, "wb") as f, ipc.new_file(f, table.schema) as writer:
            writer.write_table(table)
        return path

    def results(self, schema: pa.Schema) -> pa.Table:
        """Every finished case, sorted by id."""
        pa = pyarrow_module()
        tables = [_read_part(part) for part in self.part_files()]  # memory-mapped: no copy
        for t in tables:
            if t.schema != schema:
                raise OutputDirError(f"{self.path}: a part has another layout ({t.schema.names}): start anew, --force")
        return sorted_by_id(pa.concat_tables([schema.empty_table(), *tables]))

    def write_results(self, table: pa.Table) -> Path:
        """Write ``results.parquet`` (atomic)."""
        path = self.path / RESULTS
        write_parquet(table, path)
        return path

    def write_text(self, name: str, text: str) -> Path:
        """Write a file of the folder atomically."""
        path = self.path / name
        write_atomic(path, text)
        return path

    def files(self, names: Iterable[str]) -> list[Path]:
        """The paths of the folder's files of these names."""
        return [self.path / n for n in names]


def current_form(recorded: Any) -> Any:
    """A recorded canonical spec in this version's words: its base read and written again.

    An older ctc wrote the same settings in other forms (a payload as one table, no ``robot.mimic``); read
    through :class:`~ctc.spec.run_spec.RunSpec`, a folder it started resumes as the same spec. A base that no
    longer reads is kept as it was (it then differs, by key).
    """
    from ctc.exceptions import CtcError
    from ctc.spec.run_spec import RunSpec

    if not isinstance(recorded, dict) or not isinstance(recorded.get("base"), dict):
        return recorded
    try:
        return {**recorded, "base": RunSpec.from_dict(recorded["base"]).to_dict()}
    except CtcError:
        return recorded


def _read_part(path: Path) -> pa.Table:
    """A part's rows, memory-mapped (the table's buffers are the file's pages)."""
    pa = pyarrow_module()
    with pa.memory_map(str(path)) as source:
        return pa.ipc.open_file(source).read_all()
