"""One case of a sweep, run again on its own: its full record, and its run folder if asked for.

The case's spec (the base with its overrides and seed) goes through
:func:`~ctc.runs.run.build_run` and :meth:`~ctc.runs.run.Run.simulate`, the path of ``ctc simulate``;
its figures (:func:`~ctc.sweeps.metrics.metrics_of_result`) equal the sweep's row bit for bit (on the
engine the row ran: a sweep's "auto" chooses by the sweep's rule, :mod:`ctc.sweeps.engine`), and the
run folder (:func:`~ctc.runs.saved.simulate_to_folder`: record, config, summary, figures) repeats it
with ``ctc simulate --config DIR/config.toml``.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping
from typing import Any, NamedTuple

from ctc.exceptions import CtcError, SimulationDiverged
from ctc.record.result import SimulationResult
from ctc.runs.run import Run, build_run
from ctc.runs.saved import WrittenRun, simulate_to_folder
from ctc.sweeps.cases import Case, CaseSet
from ctc.sweeps.metrics import metrics_of_result
from ctc.sweeps.spec import SweepSpec, as_spec

__all__ = ["Replay", "replay"]


class Replay(NamedTuple):
    """A replayed case.

    Attributes:
        case: the case (index, id, seed, axis values).
        result: its record (partial when it diverged).
        metrics: its figures, as in the sweep's row.
        written: what was written, when a folder was given.
        diverged: the divergence that stopped it, or None.
    """

    case: Case
    result: SimulationResult
    metrics: dict[str, Any]
    written: WrittenRun | None
    diverged: SimulationDiverged | None


def replay(
    spec: SweepSpec | str | os.PathLike[str] | Mapping[str, Any],
    case: str | int,
    out: str | os.PathLike[str] | None = None,
    *,
    figures: bool = True,
    force: bool = False,
    engine: str | None = None,
) -> Replay:
    """Run one case of a sweep again, with its full record.

    Args:
        spec: the sweep's spec (a file, a parsed dict or a :class:`~ctc.sweeps.spec.SweepSpec`).
        case: its id, a unique prefix of 4+ digits, or its index.
        out: write its run folder here (None: only return the record).
        figures: the run folder's figures.
        force: write into a folder of files ctc did not write.
        engine: the engine its row names (its ``engine`` column); None: the one the sweep's rule gives it.

    Raises:
        CtcError: no such case, or what building the case's run raises (a failed case's error).
    """
    spec = as_spec(spec)
    try:
        chosen = CaseSet(spec).find(case)
    except KeyError as err:
        raise CtcError(f"replay: {err.args[0]}") from None
    case_spec = chosen.spec(spec.base)
    run = build_run(case_spec)
    if case_spec.simulation.engine == "auto":  # a sweep's "auto" chooses by the sweep's rule: replay the row's engine
        if engine is None:
            engine = _sweep_engine(spec, run)
        run = build_run(case_spec.with_values({"simulation.engine": engine}))
    written, diverged = None, None
    if out is not None:
        done = simulate_to_folder(run, out, figures=figures, force=force)
        result, written, diverged = done.result, done.written, done.diverged
    else:
        try:
            result = run.simulate()
        except SimulationDiverged as err:
            result, diverged = err.result, err
    return Replay(chosen, result, metrics_of_result(result), written, diverged)


def _sweep_engine(spec: SweepSpec, run: Run) -> str:
    """The engine a sweep's "auto" takes for a case's run (the rule of :mod:`ctc.sweeps.engine`)."""
    from ctc.engines.kernel import engine_choice
    from ctc.sweeps.check import check_cases

    with warnings.catch_warnings():  # the sweep warned when it ran
        warnings.simplefilter("ignore")
        rule = check_cases(spec, CaseSet(spec))
    engine, _ = engine_choice("auto", run.controller, run.plant.robot.model, generated=rule.generated, steps=rule.steps)
    return engine
