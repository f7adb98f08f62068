"""Running a sweep: check every case, run the chunks on an executor, keep the figures, write the folder.

::

    result = ctc.sweep("sweep.toml", out="sweeps/payload")          # threads on every usable core
    result = ctc.sweep(spec, executor="dask", scheduler="tcp://head:8786")
    result.table            # pyarrow Table, one row per case; result.to_pandas()
    result.replay(result.best["id"], out="best_run")

The order of work: the spec is checked and resolved (:mod:`ctc.sweeps.spec`: every listed value and
bound has a JSON form, whole numbers within int64); the executor's settings are checked (a scheduler's
address by its form); the sweep's memory is estimated and refused beyond the budget
(:mod:`ctc.sweeps.memory`); a random design is drawn and its values checked finite; every axis value
is built into a case's input, and the trajectory of every case (up to :data:`TRAJECTORY_CHECKS`
distinct ones), before anything runs (a refused value names its axis and value); the folder is opened
(resumed when the same spec started it; unreadable parts set aside); then the cases are made as the
executor asks for chunks — ordered so that cases on the same models are neighbours, those already
done skipped — so the first chunk runs at once, whatever the number of cases. The first chunk's rows
are written to ``parts/`` as soon as they come, the next within a second (a part every
:data:`PART_ROWS` rows or :data:`PART_SECONDS`); when all are done the table is assembled (rows of
ids that are not the spec's cases left out), sorted by id, and the summary and figures are written.

Memory stays bounded: only a chunk's records exist at a time per worker (dropped once its figures are
taken), at most ``2 workers + 1`` chunks are in flight, and finished rows are on disk. Measured here
(:func:`ctc.bench.sweep.sweep_memory`): a 100 000-case sweep of 1-s two-link runs peaks at the RSS
named in the README's "Sweeps" section.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import resource
import time
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from ctc.exceptions import CtcError
from ctc.memo import Memo
from ctc.runs import strict_json
from ctc.spec.run_spec import RunSpec
from ctc.sweeps.cases import Case, CaseSet, id_number
from ctc.sweeps.check import check_cases, spec_digest
from ctc.sweeps.chunk import CHUNK_BYTES, MAX_CHUNK, ChunkTask, context_for, run_chunk
from ctc.sweeps.engine import KERNEL_ONLY, AutoRule
from ctc.sweeps.executors import Executor, check_executor, make_executor
from ctc.sweeps.folder import RESULTS, SUMMARY, SweepFolder
from ctc.sweeps.memory import check_sweep_size
from ctc.sweeps.prepare import prepare
from ctc.sweeps.progress import SweepProgress
from ctc.sweeps.result import SweepResult
from ctc.sweeps.spec import SweepSpec, as_spec
from ctc.sweeps.summary import sweep_summary
from ctc.sweeps.table import pyarrow_module, rows_to_table, schema, sorted_by_id

__all__ = ["CaseStream", "chunk_size_for", "sweep"]

#: Finished rows are written as a part once this many have come, or this long [s] after the last part
#: (the first chunk's rows at once).
PART_ROWS, PART_SECONDS = 2048, 1.0


def chunk_size_for(spec: SweepSpec, todo: int, workers: int) -> int:
    """Cases per chunk: about 16 chunks per worker, at most :data:`MAX_CHUNK` and :data:`CHUNK_BYTES` of records."""
    steps = max(1, round(spec.base.simulation.duration / spec.base.simulation.dt)) + 1
    per_case = steps * 8 * 8 * 8  # rows x up to 8 arrays x up to 8 columns x 8 bytes: a generous estimate
    by_memory = max(1, CHUNK_BYTES // per_case)
    return max(1, min(MAX_CHUNK, by_memory, math.ceil(todo / (16 * workers))))


class CaseStream:
    """The chunks of a sweep's cases not yet done, made as they are asked for, in batch order.

    Each case's id is computed as its chunk is made; those in ``done`` are skipped. Meanwhile every
    case's id number is recorded in :attr:`known` by index (what the final table is checked against).

    Args:
        spec: the spec.
        cases: its cases.
        done: the id numbers of the cases already finished, sorted (:meth:`SweepFolder.done_ids`).
        on_skip: called with the number of cases found done, as they are found.
        auto: how the cases' engine "auto" chooses (:func:`check_cases`).
    """

    def __init__(
        self,
        spec: SweepSpec,
        cases: CaseSet,
        done: np.ndarray,
        on_skip: Callable[[int], None] | None = None,
        auto: AutoRule = KERNEL_ONLY,
    ) -> None:
        self.spec, self.cases, self.done, self.on_skip, self.auto = spec, cases, done, on_skip, auto
        self.known = np.zeros(len(cases), dtype=np.uint64)
        self.handed = self.skipped = 0

    def tasks(self, size: int) -> Iterator[ChunkTask]:
        """Chunks of at most ``size`` cases, each made when the executor asks for it."""
        digest, base = spec_digest(self.spec), self.spec.canonical()["base"]
        order = iter(self.cases.batch_order())
        chunk: list[Case] = []
        while block := [int(i) for i in itertools.islice(order, size)]:
            made = self.cases.cases_at(block)
            numbers = np.fromiter((id_number(c.id) for c in made), dtype=np.uint64, count=len(made))
            self.known[block] = numbers
            fresh = ~np.isin(numbers, self.done) if self.done.size else np.ones(len(made), dtype=bool)
            skipped = len(made) - int(fresh.sum())
            self.skipped += skipped
            if skipped and self.on_skip is not None:
                self.on_skip(skipped)
            for case, new in zip(made, fresh, strict=True):
                if new:
                    chunk.append(case)
                if len(chunk) == size:
                    self.handed += size
                    yield ChunkTask(digest, base, tuple(chunk), auto=self.auto)
                    chunk = []
        if chunk:
            self.handed += len(chunk)
            yield ChunkTask(digest, base, tuple(chunk), auto=self.auto)


def _cpu_seconds() -> float:
    me, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + children.ru_utime + children.ru_stime


def sweep(
    spec: SweepSpec | str | os.PathLike[str] | Mapping[str, Any],
    out: str | os.PathLike[str] | None = None,
    executor: str | Executor = "threads",
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = False,
    figures: bool = True,
    chunk_size: int | None = None,
) -> SweepResult:
    """Run every case of a sweep and return its table (and write its folder, when ``out`` is given).

    Args:
        spec: a spec file, a parsed spec (``base`` relative to the working folder) or a
            :class:`~ctc.sweeps.spec.SweepSpec`.
        out: the sweep's folder (:mod:`ctc.sweeps.folder`: resumed when the same spec started it);
            None keeps the results in memory only.
        executor: "threads" (default), "processes", "dask", or an :class:`~ctc.sweeps.executors.base.Executor`.
        workers: threads, processes or LocalCluster workers (default: the cores this process may use).
        scheduler: a dask scheduler's address, ``tcp://HOST:PORT`` (dask only; None: a LocalCluster).
        force: start anew a folder started by another spec; write beside files no sweep wrote (never over
            files of a sweep's names: :data:`~ctc.sweeps.folder.SWEEP_NAMES`).
        progress: show the progress on stderr (:class:`~ctc.sweeps.progress.SweepProgress`).
        figures: draw the figures into the folder (:mod:`ctc.sweeps.figures`).
        chunk_size: cases per chunk (default: :func:`chunk_size_for`); the results do not depend on it.

    Raises:
        InvalidConfig: a bad spec, axis key or value, a scheduler address not of the form tcp://HOST:PORT,
            or a sweep whose memory estimate exceeds the budget (:mod:`ctc.sweeps.memory`), before anything runs.
        OutputDirError: a folder of another spec (the differing keys named) or of foreign files (with
            ``force``, foreign files of a sweep's names), or a link for ``parts/``.
        CtcError: pyarrow (or matplotlib, for figures) missing; an executor that cannot start (a scheduler
            that does not answer as one within :data:`~ctc.sweeps.executors.dask.CONNECT_TIMEOUT`).
        KeyboardInterrupt: Ctrl-C; the finished chunks are in the folder, and the same call resumes.
    """
    spec = as_spec(spec)
    pyarrow_module()
    if figures and out is not None:
        from ctc.runs.targets import require

        require("figures", "leave them out (figures=False, --no-figures)")
    if isinstance(executor, str):
        check_executor(executor, workers=workers, scheduler=scheduler)
    base, memo = context_for(spec_digest(spec), spec.canonical()["base"])
    check_sweep_size(spec, _robot_nv(base, memo), _workers(executor, workers))
    cases = CaseSet(spec)
    auto = check_cases(spec, cases)
    if auto.generated:  # the cases' one model built here, once (a library in the cache: loaded), not by each worker
        with contextlib.suppress(Exception):  # a first case refused at run time fails in its row
            prepare(cases[0].spec(base), memo, auto)
    folder = None if out is None else SweepFolder(out, spec.canonical(), schema(spec), force=force)
    done = folder.done_ids() if folder is not None else np.zeros(0, dtype=np.uint64)
    bar = SweepProgress(len(cases), 0, enabled=progress)
    stream = CaseStream(spec, cases, done, on_skip=bar.resumed, auto=auto)
    start_wall, start_cpu = time.perf_counter(), _cpu_seconds()
    owned = isinstance(executor, str)
    runner: Executor | None = None
    tables: list = []
    pending: list = []  # rows not yet in a part
    last_part = -math.inf  # the first chunk's rows are a part at once
    try:
        runner = (
            make_executor(executor, workers=workers, scheduler=scheduler) if isinstance(executor, str) else executor
        )
        size = chunk_size or chunk_size_for(spec, max(1, len(cases) - len(done)), runner.workers)
        for rows in runner.run(run_chunk, stream.tasks(size)):
            pending += rows
            bar.update(len(rows), sum(r["status"] == "diverged" for r in rows))
            if folder is None or len(pending) >= PART_ROWS or time.perf_counter() - last_part >= PART_SECONDS:
                _flush(spec, folder, pending, tables)
                last_part = time.perf_counter()
    finally:
        bar.close()
        if owned and runner is not None:
            runner.close()
        _flush(spec, folder, pending, tables)  # what finished before an interrupt is kept
    facts = {
        "executor": executor if isinstance(executor, str) else type(executor).__name__,
        "workers": runner.workers,
        "cases_run": stream.handed,
        "cases_resumed": len(cases) - stream.handed,
        "wall_time_s": time.perf_counter() - start_wall,
        "cpu_time_s": _cpu_seconds() - start_cpu,
    }
    return _finish(spec, folder, tables, figures, facts, stream.known)


#: The velocities the memory estimate takes when the base's robot does not load alone (its axes complete it).
_FALLBACK_NV = 7


def _robot_nv(base: RunSpec, memo: Memo) -> int:
    """The velocities of the base's robot (loaded once: the cases' memo keeps it, as ``build_run`` does)."""
    try:
        return int(memo.get("robot", base.robot, base.robot.load).nv)
    except Exception:  # the cases' check names what is wrong, by axis
        return _FALLBACK_NV


def _workers(executor: str | Executor, workers: int | None) -> int:
    if not isinstance(executor, str):
        return max(1, int(getattr(executor, "workers", 1)))
    from ctc.engines.kernel import usable_cores

    return workers or usable_cores()


def _flush(spec: SweepSpec, folder: SweepFolder | None, pending: list, tables: list) -> None:
    """The pending rows as a table: a part of the folder (atomic), or kept in memory; ``pending`` emptied."""
    if not pending:
        return
    table = rows_to_table(spec, pending)
    pending.clear()
    if folder is not None:
        folder.write_part(table)
    else:
        tables.append(table)


def _finish(
    spec: SweepSpec, folder: SweepFolder | None, tables: list, figures: bool, facts: dict[str, Any], known: np.ndarray
) -> SweepResult:
    """Assemble the table (only the spec's cases: ``known``, each case's id number); write results, summary, figures."""
    pa = pyarrow_module()
    sch = schema(spec)
    if folder is not None:
        table = folder.results(known)
    else:
        table = sorted_by_id(pa.concat_tables(tables) if tables else sch.empty_table())
    if table.num_rows != spec.n:
        raise CtcError(f"the sweep has {table.num_rows} of its {spec.n} cases: run it again to finish it")
    summary = sweep_summary(table, spec, **facts)
    if folder is None:
        return SweepResult(spec, table, summary)
    files = [folder.write_results(table)]
    if figures:
        from ctc.sweeps.figures import save_figures

        files += folder.files(save_figures(table, spec, lambda name: folder.path / name))
    summary["files"] = [p.name for p in [*files, folder.path / SUMMARY]]
    files.append(folder.write_text(SUMMARY, strict_json.dumps(summary, indent=2) + "\n"))
    assert files[0].name == RESULTS
    return SweepResult(spec, table, summary, folder.path, files)
