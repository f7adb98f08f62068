r"""``ctc export --check``: a run's record replayed through the compiled ``ctc_law_step``, the worst difference.

At each control instant of the record (row k with k a multiple of the steps per period m; every row
under continuous control) the step is fed what the controller measured there — ``q_meas``,
``v_meas`` when the run had a sensor model, else ``q``, ``v`` — and the desired sample of the row; its
output at period p must equal the record's command of period p − d (``tau_cmd``, or ``tau`` where the
record has no separate command: no delay, limit or lag), the delay line starting full of the first
command, as in the simulator (:mod:`ctc.engines.python_loop`).

A task-space law's step (``ctc_law_task_step``) is also fed the frame's target x_des of the instant:
the run's own task trajectory on the engines' grid (:func:`task_at_steps`: the rows the loop reads at
step k, :attr:`ctc.engines.contract.DesiredGrid.task`), not the record's rounded x_des columns.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ctc.engines.contract import TaskGrid
from ctc.exceptions import InvalidConfig
from ctc.export.build import CompiledLaw, compile_export, write_export
from ctc.export.c_task import x_des_vector
from ctc.export.law import ExportedLaw, check_kind, law_of_run
from ctc.record.result import SimulationResult

if TYPE_CHECKING:
    from ctc.runs.run import Run

__all__ = ["REPLAY_RTOL", "ReplayCheck", "check_run", "replay_record", "task_at_steps"]

#: The replay passes when the worst difference is at most this fraction of the record's largest |τ|.
REPLAY_RTOL = 1e-12


@dataclass(frozen=True)
class ReplayCheck:
    """What a replay found.

    Attributes:
        periods: control periods replayed.
        worst_abs: the largest |τ_step − τ_record| over periods and joints [N m | N].
        worst_rel: ``worst_abs`` over the record's largest |τ| (1 N m when it is smaller).
        worst_period: the period of the worst difference.
        worst_joint: the joint (degree-of-freedom name) of the worst difference.
        compared: what was compared: "tau_cmd" or "tau".
        fed: what was fed: "q_meas, v_meas" or "q, v".
        export: the export folder that was compiled (None: a temporary one, removed).
        function: the step replayed: "ctc_law_step", or "ctc_law_task_step" (a task-space law, x_des fed too).
    """

    periods: int
    worst_abs: float
    worst_rel: float
    worst_period: int
    worst_joint: str
    compared: str
    fed: str
    export: Path | None = None
    function: str = "ctc_law_step"

    @property
    def passed(self) -> bool:
        """True when the worst relative difference is at most :data:`REPLAY_RTOL`."""
        return bool(self.worst_rel <= REPLAY_RTOL)

    def line(self) -> str:
        """One line for the CLI."""
        verdict = "equal" if self.passed else "DIFFERENT"
        return (
            f"replayed {self.periods} control periods through {self.function} ({self.fed} in, "
            f"{self.compared} compared): "
            f"worst difference {self.worst_abs:.3e} ({self.worst_rel:.3e} of the largest |tau|) at period "
            f"{self.worst_period}, joint {self.worst_joint}: {verdict} to {REPLAY_RTOL:g}"
        )


def _control_rows(result: SimulationResult, dt: float, hold: int) -> np.ndarray:
    """The record's rows at the control instants, in order (every control instant must be there)."""
    k = np.rint(result.t / dt).astype(np.int64)  # the step of each row
    if hold == 0:
        return np.arange(len(k))
    rows = np.flatnonzero(k % hold == 0)
    expected = np.arange(0, int(k[-1]) + 1, hold) if len(k) else np.zeros(0, dtype=np.int64)
    if len(rows) != len(expected) or np.any(k[rows] != expected):
        raise InvalidConfig(
            "record_every",
            "the record leaves out control instants (recorded every few steps): simulate it again with "
            "--record-every 1 (or a divisor of the steps per control period) to check it",
        )
    return rows


def task_at_steps(run: Run) -> TaskGrid | None:
    """The frame's desired motion of a task-space run at its steps k = 0..N (row k), as its engine reads it.

    The run's own grid (:meth:`ctc.runs.run.Run.assemble`: the task trajectory from the frame's pose at q0),
    its rows at the steps; None for a joint-space run.
    """
    from ctc.controller.task_space import TaskSpace

    if not isinstance(run.controller, TaskSpace):
        return None
    grid = run.assemble(auto_generated=False).inp.grid
    assert grid.task is not None  # a task-space run's grid holds its task
    return grid.task.rows(grid.at_steps())


def replay_record(
    compiled: CompiledLaw,
    law: ExportedLaw,
    result: SimulationResult,
    dt: float,
    hold: int,
    task: TaskGrid | None = None,
) -> ReplayCheck:
    """Feed the record's measured states at its control instants through ``ctc_law_step`` (module docstring).

    Args:
        compiled: the compiled export of the run's law.
        law: that law (its delay).
        result: the run's record.
        dt: the simulator's step [s].
        hold: steps per control period (0: continuous control).
        task: a task-space law's frame target at the steps, row k for step k (:func:`task_at_steps`).

    Raises:
        InvalidConfig: a record without rows, one that leaves out control instants, an adaptive law under
            continuous control (the simulator integrates Φ̂ by RK4 inside its steps, the step by Euler), a
            task-space law without its task (or one shorter than the record).
    """
    if law.adaptation is not None and hold == 0:
        raise InvalidConfig(
            "simulation.control_period",
            "an adaptive run under continuous control integrates its estimates by RK4 inside each step; "
            "ctc_law_step updates them once a period: check a sampled run (--control-period)",
        )
    if len(result.t) == 0:
        raise InvalidConfig("record", "the record has no rows: nothing to replay")
    rows = _control_rows(result, dt, hold)
    steps = np.rint(result.t[rows] / dt).astype(np.int64)  # the step of each control instant
    if law.task is not None and (task is None or len(task.p) <= int(steps[-1])):
        raise InvalidConfig(
            "trajectory", "a task-space law is replayed with its frame target at every step (task_at_steps(run))"
        )
    measured = result.q_meas is not None and result.v_meas is not None
    q_in = result.q_meas if measured else result.q
    v_in = result.v_meas if measured else result.v
    assert q_in is not None and v_in is not None
    reference = result.tau_cmd if result.tau_cmd is not None else result.tau
    state = compiled.new_state()
    out = np.zeros((len(rows), law.nv))
    done = 0
    for p, row in enumerate(rows):
        inputs = (q_in[row], v_in[row], result.q_des[row], result.v_des[row], result.a_des[row])
        if not all(np.all(np.isfinite(x)) for x in inputs):
            break  # a diverged run's failing row
        if task is not None and law.task is not None:
            k = steps[p]
            x_des = x_des_vector(task.p[k], task.rot[k], task.v[k], task.a[k])
            out[p] = compiled.task_step(state, float(result.t[row]), *inputs, x_des)
        else:
            out[p] = compiled.step(state, float(result.t[row]), *inputs)
        done = p + 1
    if done == 0:
        raise InvalidConfig("record", "the record's first control instant is not finite: nothing to replay")
    delayed = rows[np.maximum(np.arange(done) - law.delay, 0)]
    diff = np.abs(out[:done] - reference[delayed])  # (periods, nv)
    worst = np.unravel_index(int(np.argmax(diff)), diff.shape)
    scale = max(float(np.max(np.abs(reference[rows[:done]]))), 1.0)
    return ReplayCheck(
        periods=done,
        worst_abs=float(diff[worst]),
        worst_rel=float(diff[worst]) / scale,
        worst_period=int(worst[0]),
        worst_joint=result.v_names[int(worst[1])],
        compared="tau_cmd" if result.tau_cmd is not None else "tau",
        fed=("q_meas, v_meas" if measured else "q, v") + (", x_des" if law.task is not None else ""),
        function="ctc_law_task_step" if law.task is not None else "ctc_law_step",
    )


def check_run(folder: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> ReplayCheck:
    """Export a run folder's law (from its ``config.toml``), compile it and replay its record (module docstring).

    Args:
        folder: a run folder written by ``ctc simulate``.
        out: where to write the export (default: a temporary folder).

    Raises:
        CtcError: not a run folder (no record), a config that does not build, a law that is not exported.
        InvalidConfig: as :func:`replay_record`.
        KernelUnavailable: no C compiler, or the export does not compile.
    """
    from ctc.assembly import hold_steps
    from ctc.runs.run import build_run
    from ctc.runs.saved import CONFIG_FILE, load_run

    path = Path(folder).expanduser()
    if not path.is_dir():
        raise InvalidConfig("run", f"{path}: no such run folder (a folder written by ctc simulate)")
    saved = load_run(path)
    check_kind(saved.spec.controller.kind)
    run = build_run(saved.spec)
    law = law_of_run(run, config=str(saved.folder / CONFIG_FILE))
    s = saved.spec.simulation
    with tempfile.TemporaryDirectory(prefix="ctc-export-") as tmp:
        target = Path(out) if out is not None else Path(tmp) / "law"
        write_export(law, target)
        compiled = compile_export(target, Path(tmp) / "libctc_law.so")
        hold = hold_steps(s.control_period, s.dt)
        check = replay_record(compiled, law, saved.result, s.dt, hold, task=task_at_steps(run))
    return dataclasses.replace(check, export=None if out is None else target.resolve())
