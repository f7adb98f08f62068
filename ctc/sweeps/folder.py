"""The folder of a sweep: its spec, its finished chunks, and the final results; resumable.

::

    DIR/spec.json          the canonical spec the folder was started with (and ctc's version)
    DIR/parts/*.arrow      the finished cases' rows (Arrow IPC files, read back memory-mapped, no copy),
                           the first as soon as a chunk is done, then one every second or so, each
                           written atomically
    DIR/quarantine/        parts that could not be read when the sweep resumed (moved here, their cases run again)
    DIR/results.parquet    every case, sorted by id (written when all are done)
    DIR/summary.json       counts, quantiles, the best case (:mod:`ctc.sweeps.summary`)
    DIR/*.png              the figures (:mod:`ctc.sweeps.figures`)

A chunk's file appears whole or not at all (written to a temporary file, flushed and renamed), so
a sweep killed at any moment (``kill -9`` included) loses only the chunks in flight: the same
command skips the cases of the files there and runs the rest, and the final table is the one an
uninterrupted sweep writes.

What a resumed sweep reads, it reads as untrusted: only regular files are opened (``lstat``, then
``O_NOFOLLOW | O_NONBLOCK``, so a FIFO, a device or a link is never waited on or followed), and a
part that is empty, truncated, not Arrow, of another layout or not a regular file is moved to
``quarantine/`` with a warning; its cases run again. Rows whose ids are not the spec's cases are
left out of the table. ``parts/`` and ``quarantine/`` must be folders of their own, not links.

A folder started by another spec is refused with the keys that differ
(:func:`~ctc.sweeps.spec.spec_diff`), unless ``force``, which starts it anew (removing only what a
sweep writes). A folder of files that no sweep wrote is refused too, unless ``force``; even then,
a sweep never writes over such files: one that holds a file of a sweep's names (:data:`SWEEP_NAMES`:
a run folder's ``summary.json``) is refused.
"""

from __future__ import annotations

import json
import mmap
import os
import shutil
import stat
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ctc.atomic import open_atomic, write_atomic
from ctc.exceptions import OutputDirError
from ctc.runs import strict_json
from ctc.sweeps.figures import CDF, HEATMAP, SCATTER
from ctc.sweeps.spec import spec_diff
from ctc.sweeps.table import id_numbers, pyarrow_module, sorted_by_id, write_parquet
from ctc.version import __version__

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = ["PARTS", "QUARANTINE", "RESULTS", "SPEC_FILE", "SUMMARY", "SWEEP_NAMES", "SweepFolder"]

SPEC_FILE, PARTS, RESULTS, SUMMARY = "spec.json", "parts", "results.parquet", "summary.json"
QUARANTINE = "quarantine"
FIGURES = (HEATMAP, CDF, SCATTER)
#: Every name a sweep writes in its folder.
SWEEP_NAMES = (SPEC_FILE, PARTS, QUARANTINE, RESULTS, SUMMARY, *FIGURES)
#: The largest ``spec.json`` read back [bytes] (a spec of 10⁶ listed values is ~20 MB).
MAX_SPEC_BYTES = 256 * 2**20


class SweepFolder:
    """The output folder of one sweep, opened for writing (resumed when started by the same spec).

    Args:
        path: the folder (made if missing).
        spec: the canonical spec (:meth:`~ctc.sweeps.spec.SweepSpec.canonical`).
        schema: the results table's schema (:func:`~ctc.sweeps.table.schema`): a part of another is unreadable.
        force: start anew a folder of another spec; write beside files that no sweep wrote.

    Raises:
        OutputDirError: the folder was started by another spec (the differing keys named), or holds
            files that no sweep wrote (without ``force``; with it, files of a sweep's names), or its
            ``parts``/``quarantine`` is a link or not a folder, or it cannot be written.
    """

    def __init__(
        self, path: str | os.PathLike[str], spec: dict[str, Any], schema: pa.Schema, *, force: bool = False
    ) -> None:
        self.path = Path(path).expanduser().resolve()
        self.parts = self.path / PARTS
        self.quarantine = self.path / QUARANTINE
        self.schema = schema
        if self.path.exists() and not self.path.is_dir():
            raise OutputDirError(f"{self.path} is a file, not a folder")
        for own in (self.parts, self.quarantine):
            _refuse_link(own)
        recorded = self._recorded_spec()
        if recorded is None:
            self._refuse_foreign(force)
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
        _refuse_link(self.parts)  # made by another process meanwhile
        for stale in self.parts.glob(".*.tmp"):  # a chunk being written when the last run was killed
            if _is_regular(stale):
                stale.unlink(missing_ok=True)
        self._readable: list[Path] = []

    def _refuse_foreign(self, force: bool) -> None:
        """Refuse a folder of files that no sweep wrote, unless ``force``; never write over files of a sweep's names."""
        foreign = sorted(p.name for p in self.path.iterdir()) if self.path.is_dir() else []
        if foreign and not force:
            raise OutputDirError(
                f"{self.path} holds files that no sweep wrote ({', '.join(foreign[:5])}): give another "
                "folder, or --force to write beside them"
            )
        taken = [name for name in foreign if name in SWEEP_NAMES]
        if taken:
            raise OutputDirError(
                f"{self.path} holds {', '.join(taken)} that no sweep wrote: --force writes a sweep beside "
                "foreign files, never over them: give another folder"
            )

    def _recorded_spec(self) -> dict[str, Any] | None:
        raw = _read_regular(self.path / SPEC_FILE, MAX_SPEC_BYTES)
        if raw is None:
            return None
        try:
            recorded = json.loads(raw)["spec"]
        except (ValueError, KeyError, TypeError, RecursionError):
            return None
        return current_form(recorded)

    def _clear(self) -> None:
        """Remove what the previous sweep wrote (its parts, quarantine, results, summary and figures)."""
        for own in (self.parts, self.quarantine):
            _refuse_link(own)
            shutil.rmtree(own, ignore_errors=True)
        for name in (RESULTS, SUMMARY, SPEC_FILE, *FIGURES):
            path = self.path / name
            if not path.is_dir() or path.is_symlink():
                path.unlink(missing_ok=True)

    def part_files(self) -> list[Path]:
        """The finished chunks' files, by name."""
        return sorted(self.parts.glob("part-*.arrow"))

    def done_ids(self) -> np.ndarray:
        """The ids of the cases already finished, as sorted unique 64-bit numbers (:func:`~ctc.sweeps.cases.id_number`).

        Every part is read and checked here; those that cannot be read are moved to ``quarantine/``
        with one warning naming them (their cases are not done, so they run again).
        """
        tables = self._read_parts(self.part_files())
        numbers = [id_numbers(t.column("id")) for t in tables]
        done = [n[ok] for n, ok in numbers]
        return np.unique(np.concatenate(done)) if done else np.zeros(0, dtype=np.uint64)

    def _read_parts(self, paths: Iterable[Path]) -> list[pa.Table]:
        """The tables of these parts; unreadable ones quarantined with a warning."""
        tables, bad = [], []
        for path in paths:
            try:
                tables.append(read_part(path, self.schema))
                self._readable.append(path)
            except PartUnreadable as err:
                bad.append((path, str(err)))
        if bad:
            moved = self._quarantine([p for p, _ in bad])
            first, why = bad[0]
            more = f" and {len(bad) - 1} more" if len(bad) > 1 else ""
            warnings.warn(
                f"{len(bad)} part(s) of the sweep could not be read ({first.name}: {why}{more}); moved to "
                f"{moved}: their cases run again",
                stacklevel=3,
            )
        return tables

    def _quarantine(self, paths: list[Path]) -> Path:
        """Move these parts to ``quarantine/`` (inside the folder; a name taken gets a suffix)."""
        try:
            self.quarantine.mkdir(exist_ok=True)
        except OSError as err:
            raise OutputDirError(f"cannot set the unreadable parts aside in {self.quarantine}: {err}") from err
        _refuse_link(self.quarantine)
        for path in paths:
            target, k = self.quarantine / path.name, 0
            while os.path.lexists(target):
                k += 1
                target = self.quarantine / f"{path.name}.{k}"
            try:
                os.rename(path, target)  # moves a link or a FIFO itself, never what it points to
            except OSError as err:
                raise OutputDirError(f"cannot set the unreadable part {path} aside: {err}") from err
        return self.quarantine

    def write_part(self, table: pa.Table) -> Path:
        """Write finished rows as one part (named by its first case id and size; atomic)."""
        first = min(table.column("id").to_pylist())
        path = self.parts / f"part-{first}-{table.num_rows}.arrow"
        ipc = pyarrow_module().ipc
        with open_atomic(path, "wb") as f, ipc.new_file(f, table.schema) as writer:
            writer.write_table(table)
        self._readable.append(path)
        return path

    def results(self, known: np.ndarray | None = None) -> pa.Table:
        """Every finished case, sorted by id: the parts read when the sweep started and those written since.

        Args:
            known: each case's id number by index (:func:`~ctc.sweeps.cases.id_number`), shape (n,); rows
                whose (index, id) are not a case of it are left out. None keeps every row.
        """
        pa = pyarrow_module()
        paths, self._readable = sorted(set(self._readable)), []
        tables = self._read_parts(paths)  # memory-mapped: no copy
        table = pa.concat_tables([self.schema.empty_table(), *tables])
        return sorted_by_id(table if known is None else only_cases(table, known))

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


class PartUnreadable(Exception):
    """A part that is not a regular file, or not an Arrow file of the sweep's layout (the reason as message)."""


def read_part(path: Path, schema: pa.Schema) -> pa.Table:
    """A part's rows, memory-mapped (the table's buffers are the file's pages), checked.

    Raises:
        PartUnreadable: not a regular file (a link, a folder, a FIFO ...), empty, not a whole Arrow
            file, buffers that do not check out, or another schema than ``schema``.
    """
    pa = pyarrow_module()
    try:
        data = _map_regular(path)
    except OSError as err:
        raise PartUnreadable(err.strerror or str(err)) from None
    if isinstance(data, str):
        raise PartUnreadable(data)
    try:
        table = pa.ipc.open_file(pa.py_buffer(data)).read_all()
        table.validate(full=True)
    except Exception as err:  # a damaged file: whatever Arrow says of it
        raise PartUnreadable(f"not a whole Arrow file ({type(err).__name__}: {str(err)[:120]})") from None
    table = _with_added_columns(table, schema)
    if not table.schema.equals(schema):
        raise PartUnreadable(f"another layout (columns {', '.join(table.schema.names[:6])}...)")
    return table


#: Columns later versions added to the results table: a part written before them reads with them empty (null),
#: so a sweep folder of the older version resumes without running its cases again.
ADDED_COLUMNS = ("stable_predicted", "engine")


def _with_added_columns(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """``table`` with the :data:`ADDED_COLUMNS` it lacks inserted as nulls where ``schema`` has them."""
    pa = pyarrow_module()
    missing = [f for f in schema if f.name not in table.schema.names]
    if not missing or any(f.name not in ADDED_COLUMNS for f in missing):
        return table
    for f in missing:
        table = table.add_column(schema.get_field_index(f.name), f, pa.nulls(table.num_rows, f.type))
    return table


def only_cases(table: pa.Table, known: np.ndarray) -> pa.Table:
    """The rows whose index is a case's and whose id is that case's id number (``known[index]``)."""
    pa = pyarrow_module()
    numbers, ok = id_numbers(table.column("id"))
    index = table.column("index").combine_chunks().to_numpy(zero_copy_only=False)
    index = np.where(np.isnan(index), -1, index) if index.dtype.kind == "f" else index  # nulls
    inside = ok & (index >= 0) & (index < len(known))
    keep = inside & (known[np.where(inside, index, 0).astype(np.int64)] == numbers)
    return table if keep.all() else table.filter(pa.array(keep))


def _refuse_link(path: Path) -> None:
    """Refuse a folder of the sweep that is a link or not a folder (what it points to is outside the sweep's)."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    if stat.S_ISLNK(mode):
        raise OutputDirError(f"{path} is a link: a sweep keeps its {path.name} in its own folder; remove the link")
    if not stat.S_ISDIR(mode):
        raise OutputDirError(f"{path} is not a folder: a sweep keeps its {path.name} there; move it away")


def _is_regular(path: Path) -> bool:
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def _open_regular(path: Path) -> int | str:
    """A read-only descriptor of a regular file (never following a link, never waiting on a FIFO), or why not."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return "gone"
    if not stat.S_ISREG(mode):
        return "a link" if stat.S_ISLNK(mode) else "not a regular file"
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    if not stat.S_ISREG(os.fstat(fd).st_mode):  # swapped since the lstat
        os.close(fd)
        return "not a regular file"
    return fd


def _map_regular(path: Path) -> mmap.mmap | str:
    """A regular file's bytes, memory-mapped read-only, or why it cannot be."""
    fd = _open_regular(path)
    if isinstance(fd, str):
        return fd
    try:
        if os.fstat(fd).st_size == 0:
            return "empty"
        return mmap.mmap(fd, 0, access=mmap.ACCESS_READ)
    finally:
        os.close(fd)


def _read_regular(path: Path, limit: int) -> bytes | None:
    """The bytes of a regular file of at most ``limit`` bytes; None for anything else (missing, a link, a FIFO ...)."""
    try:
        fd = _open_regular(path)
    except OSError:
        return None
    if isinstance(fd, str):
        return None
    with os.fdopen(fd, "rb") as f:
        if os.fstat(f.fileno()).st_size > limit:
            return None
        data = f.read(limit + 1)
    return data if len(data) <= limit else None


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
