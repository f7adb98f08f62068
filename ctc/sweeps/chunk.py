"""A chunk of cases: the unit of work an executor runs, as plain data in and rows out.

A :class:`ChunkTask` holds the spec's base as a config document (plain TOML data) and the chunk's
cases (index, id, seed, axis values): it pickles to a few kilobytes and carries no C++ object, so a
process or a machine of a cluster runs it with nothing but ctc installed. :func:`run_chunk` builds
each case's input (:func:`~ctc.sweeps.prepare.prepare` on a :class:`~ctc.memo.Memo`, one per spec and process, so the
robot is loaded once per worker), runs the cases that share a plant and a controller model as one
kernel batch (:func:`ctc.engines.kernel.run_batch`; the cases the kernel cannot run in the Python
loop), and returns one row of figures per case (:mod:`ctc.sweeps.metrics`); the records are dropped.

A case is computed alone (the kernel runs each input on one thread from its own start), so its
row is the same bit for bit in a batch of 1 or 500, on a thread, a process or a cluster's worker.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctc.engines.contract import LoopOutput
from ctc.exceptions import CtcError
from ctc.memo import Memo
from ctc.spec.run_spec import RunSpec
from ctc.sweeps.cases import Case
from ctc.sweeps.metrics import CaseStatus, failed_row, metrics_of_output
from ctc.sweeps.prepare import PreparedCase, prepare

__all__ = ["CHUNK_BYTES", "MAX_CHUNK", "ChunkTask", "context_for", "run_chunk", "stable_predicted"]

#: The most cases in one chunk, and the record memory one chunk may take [bytes].
MAX_CHUNK, CHUNK_BYTES = 128, 64 * 2**20


@dataclass(frozen=True)
class ChunkTask:
    """The cases of one chunk and what builds them.

    Attributes:
        digest: the spec's digest (the worker's memo is kept per digest).
        base: the spec's base as a config document (``{"robot": {...}, "controller": {...}, ...}``).
        cases: the chunk's cases.
        threads: the kernel's threads for the chunk's batches (1: the executor runs chunks in parallel).
        auto: how the cases' engine "auto" chooses (:class:`ctc.sweeps.engine.AutoRule`, as a plain pair).
    """

    digest: str
    base: dict[str, Any]
    cases: tuple[Case, ...]
    threads: int = 1
    auto: tuple[bool, int | None] = (False, None)


_lock = threading.Lock()
_contexts: dict[str, tuple[RunSpec, Memo]] = {}
#: Specs whose memos a worker keeps (a long-lived cluster worker serves one sweep after another).
_KEEP = 4


def context_for(digest: str, base: dict[str, Any]) -> tuple[RunSpec, Memo]:
    """This process's base spec and memo of a sweep spec (made on first use, kept per digest)."""
    with _lock:
        if digest not in _contexts:
            if len(_contexts) >= _KEEP:
                _contexts.pop(next(iter(_contexts)))
            _contexts[digest] = (RunSpec.from_dict(base), Memo())
        return _contexts[digest]


def _row(
    case: Case, status: CaseStatus, message: str | None, figures: dict[str, Any], engine: str | None = None
) -> dict[str, Any]:
    return {
        "id": case.id,
        "index": case.index,
        "seed": case.seed,
        "values": case.values,
        "status": status,
        "message": message,
        "engine": engine,
        "diverged_at_s": None,
        "stable_predicted": None,
        **figures,
        "wall_time_s": None,
    }


def _failure(err: Exception) -> str:
    return str(err) if isinstance(err, CtcError) else f"{type(err).__name__}: {err}"


def run_chunk(task: ChunkTask) -> list[dict[str, Any]]:
    """Run a chunk's cases; one row per case, in the chunk's order.

    A row holds ``id``, ``index``, ``seed``, ``values`` (the axis values), ``status``, ``message``,
    ``engine`` (the one that ran it), ``diverged_at_s``, ``stable_predicted`` (:func:`stable_predicted`), the figures of
    :mod:`ctc.sweeps.metrics` and ``wall_time_s``. A case whose
    configuration or input is refused, or whose run raises, is "failed" with the error's message.
    """
    base, memo = context_for(task.digest, task.base)
    rows: list[dict[str, Any] | None] = [None] * len(task.cases)
    batches: dict[tuple[int, int, str], list[tuple[int, PreparedCase]]] = {}
    for i, case in enumerate(task.cases):
        try:
            prepared = prepare(case.spec(base), memo, task.auto)
            batches.setdefault(prepared.batch, []).append((i, prepared))
        except Exception as err:  # a case that cannot be built fails alone
            rows[i] = _row(case, "failed", _failure(err), failed_row())
    for (_, _, engine), members in batches.items():
        for i, row in _run_batch(engine, [task.cases[i] for i, _ in members], [p for _, p in members], task.threads):
            rows[members[i][0]] = row
    return [row for row in rows if row is not None]


def _run_batch(
    engine: str, cases: Sequence[Case], prepared: Sequence[PreparedCase], threads: int
) -> list[tuple[int, dict[str, Any]]]:
    """Run cases on one plant and one controller model; (position in the batch, row) for each."""
    start = time.perf_counter()
    try:
        outputs: list[LoopOutput | Exception] = list(_outputs(engine, prepared, threads))
    except Exception:  # one input the kernel refuses (or cannot convert): run them one by one to fail that one alone
        outputs = []
        for p in prepared:
            try:
                outputs.append(_outputs(engine, [p], threads)[0])
            except Exception as err:
                outputs.append(err)
    wall = time.perf_counter() - start
    steps = sum(p.inp.n_steps for p in prepared)
    out_rows = []
    for k, (case, p, out) in enumerate(zip(cases, prepared, outputs, strict=True)):
        if isinstance(out, Exception):
            out_rows.append((k, _row(case, "failed", _failure(out), failed_row())))
            continue
        row = _row(case, "completed", None, metrics_of_output(p, out), p.engine)
        row["stable_predicted"] = stable_predicted(p)
        if out.status != "completed" and out.divergence is not None:
            d, inp = out.divergence, p.inp
            row.update(
                status="diverged",
                message=f"diverged at t = {d.step * inp.dt:.4g} s (step {d.step} of {inp.n_steps}): {d.message}",
                diverged_at_s=d.step * inp.dt,
            )
        row["wall_time_s"] = wall * p.inp.n_steps / steps
        out_rows.append((k, row))
    return out_rows


def stable_predicted(case: PreparedCase) -> bool | None:
    """Whether the exact sampled loop (:mod:`ctc.analysis.loop`) predicts the case stable.

    Its joints coupled by the gravity stiffness at the desired start, as the pre-run warning of ``ctc simulate``
    sees them.

    None under continuous control, for a controller that is not computed torque (``kind`` "ctc"), or for a
    loop it cannot analyse (a delay of thousands of periods, a singular M); it never raises.
    """
    inp = case.inp
    if not inp.hold or case.gains is None or getattr(inp.controller, "kind", None) != "ctc":
        return None
    from ctc.analysis.loop import MAX_STATES, CoupledLoop, Sampling, gravity_stiffness

    terms, sensor = inp.plant_terms, inp.sensor_terms
    try:
        sampling = Sampling(
            inp.hold * inp.dt, inp.delay, terms.actuator_time_constant, sensor.velocity, sensor.filter_gain
        )
        if sampling.states(inp.plant.nv) > MAX_STATES:
            return None
        stiffness = gravity_stiffness(inp.plant, inp.grid.q[0])
        return CoupledLoop(np.diag(case.gains.kp), np.diag(case.gains.kd), stiffness, sampling).stable
    except (ValueError, np.linalg.LinAlgError):  # a model or gains the analysis cannot take: no prediction
        return None


def _outputs(engine: str, prepared: Sequence[PreparedCase], threads: int) -> list[LoopOutput]:
    """The loop outputs of the inputs: one kernel batch, or the Python loop one by one."""
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging run overflows: caught as "diverged"
        if engine in ("kernel", "generated"):
            from ctc.engines import kernel

            return kernel.run_batch([p.inp for p in prepared], threads=threads)
        from ctc.engines import python_loop

        return [python_loop.run_loop(p.inp) for p in prepared]
