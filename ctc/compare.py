r"""``ctc compare``: several controllers on the same plant, trajectory and sensor, side by side.

Each controller runs the same closed loop (the plant of eq. (1) with its friction, payloads,
disturbance, limits; the same sensor and delay); the comparison reports per controller, per joint,

- max |e| and RMS e [rad | m], peak |τ| [N m | N],
- the control effort :math:`\int_0^T \tau^T \tau\, dt` [N² m² s] (trapezoid over the record),
- the share of steps whose command the torque limit clamped (None without a limit),

as a table, a JSON file and two figures with the controllers overlaid (errors, torques).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ctc.controller import CONTROLLERS, Controller
from ctc.exceptions import CtcError, InvalidConfig, SimulationDiverged
from ctc.names import RunStatus
from ctc.record.result import SimulationResult
from ctc.runs.run import Run

#: The figures of a comparison, by file name: (record field, y label).
COMPARE_FIGURES = {"compare_errors.png": ("e", "position error e [rad]"), "compare_torques.png": ("tau", "τ [N m]")}


@dataclass
class Comparison:
    """The runs of a comparison, by controller, in the order asked for.

    Attributes:
        results: the record of each controller (a diverged run's partial record).
        statuses: "completed", "diverged" or "interrupted" per controller.
        what: what a row is: "controller" (runs of one plant), or "run" (saved run folders, by name).
    """

    results: dict[str, SimulationResult]
    statuses: dict[str, RunStatus] = field(default_factory=dict)
    what: str = "controller"

    def rows(self) -> list[dict[str, Any]]:
        """One row per controller: its status and engine, max |e|, RMS e, peak |τ|, ∫τᵀτ dt and the saturated share."""
        out = []
        for name, r in self.results.items():
            empty = len(r.t) == 0
            effort = float(np.trapezoid(np.einsum("ij,ij->i", r.tau, r.tau), r.t)) if len(r.t) > 1 else 0.0
            task = None if r.ex is None or empty else np.abs(r.ex[:, _task_columns(r)])
            out.append(
                {
                    self.what: name,
                    "status": self.statuses.get(name, r.status),
                    **(
                        {}
                        if task is None
                        else {
                            "max_abs_task_error": task.max(axis=0).tolist(),
                            "rms_task_error": np.sqrt(np.mean(task**2, axis=0)).tolist(),
                        }
                    ),
                    "engine": r.info.engine,
                    "max_abs_error": None if empty else r.max_abs_error().tolist(),
                    "rms_error": None if empty else r.rms_error().tolist(),
                    "max_abs_torque": None if empty else r.max_abs_torque().tolist(),
                    "effort_integral": effort,
                    "saturated_share": r.info.saturated_share,
                }
            )
        return out

    def table(self) -> str:
        """The rows as a plain-text table (the worst joint of each figure)."""
        rows = self.rows()
        task = any("max_abs_task_error" in row for row in rows)  # a task-space comparison: the frame's errors too
        lines = [
            f"{self.what:<14} {'status':<11} {'max |e|':>11} {'rms e':>11} {'peak |tau|':>11} "
            f"{'int tau^T tau dt':>17} {'saturated':>10}" + (f" {'max |ex|':>11} {'rms ex':>11}" if task else "")
        ]
        for row in rows:

            def worst(key: str, row: dict[str, Any] = row) -> str:
                value = row.get(key)
                return "—" if not value else f"{max(value):.4g}"

            sat = row["saturated_share"]
            lines.append(
                f"{row[self.what]:<14} {row['status']:<11} {worst('max_abs_error'):>11} {worst('rms_error'):>11} "
                f"{worst('max_abs_torque'):>11} {row['effort_integral']:>17.4g} "
                f"{'—' if sat is None else f'{100 * max(sat):.1f} %':>10}"
                + (f" {worst('max_abs_task_error'):>11} {worst('rms_task_error'):>11}" if task else "")
            )
        return "\n".join(lines)

    def to_json(self) -> str:
        """compare.json: the rows and each run's settings (strict JSON: non-finite numbers as null)."""
        doc = {f"{self.what}s": list(self.results), "rows": self.rows()}
        return json.dumps(_finite(doc), indent=2, allow_nan=False) + "\n"

    def save_figures(self, path_for: Callable[[str], Path]) -> list[str]:
        """Write the two overlay figures (matplotlib, Agg) to ``path_for(name)``; return their names."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        first = next(iter(self.results.values()))
        nv = first.e.shape[1]
        for name, (key, label) in COMPARE_FIGURES.items():
            fig, axes = plt.subplots(nv, 1, figsize=(8, 1.4 + 2.0 * nv), squeeze=False, sharex=True)
            for i, ax in enumerate(axes[:, 0]):
                for c, (kind, r) in enumerate(self.results.items()):
                    ax.plot(r.t, getattr(r, key)[:, i], label=kind, color=f"C{c}", lw=1.0)
                ax.set_title(first.v_names[i], fontsize=9, usetex=False)
                ax.set_ylabel(label, fontsize=8)
                ax.grid(True, alpha=0.3)
                ax.legend(fontsize=7)
            axes[-1, 0].set_xlabel("time t [s]")
            fig.suptitle(f"{first.info.robot or ''}: {Path(name).stem.replace('_', ' ')}", fontsize=10)
            fig.tight_layout()
            fig.savefig(path_for(name), dpi=110)
            plt.close(fig)
        return list(COMPARE_FIGURES)


def _task_columns(result: SimulationResult) -> list[int]:
    """The columns of ``ex`` on the run's task axes (all six when its info does not say)."""
    from ctc.record.layout import POSE_AXES

    names = [a for a, _ in POSE_AXES]
    return [names.index(a) for a in (result.info.task or {}).get("axes") or names]


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def parse_controllers(text: str | Sequence[str]) -> list[str]:
    """The controller kinds of ``--controllers ctc,pd`` (each known, none twice).

    Raises:
        InvalidConfig: an unknown or repeated kind, or none.
    """
    kinds = [k.strip() for k in text.split(",")] if isinstance(text, str) else [str(k) for k in text]
    kinds = [k for k in kinds if k]
    if not kinds:
        raise InvalidConfig("controllers", "expected at least one controller", sorted(CONTROLLERS))
    for kind in kinds:
        if kind not in CONTROLLERS:
            raise InvalidConfig("controllers", f"unknown controller {kind!r}", sorted(CONTROLLERS))
    if len(set(kinds)) != len(kinds):
        raise InvalidConfig("controllers", f"a controller is named twice: {', '.join(kinds)}")
    return kinds


def compare_run(run: Run, kinds: Sequence[str]) -> Comparison:
    """The run's plant, trajectory, sensor and settings under each controller kind (its gains, its model).

    A task-space run (:func:`compare_task_run`) compares its law with joint-space laws on the same motion.
    """
    from ctc.runs.run import build_controller
    from ctc.trajectories.task import TaskTrajectory

    if isinstance(run.trajectory, TaskTrajectory):
        return compare_task_run(run, kinds)
    controllers = {
        kind: build_controller(run.spec.with_values({"controller.kind": kind}), run.robot, run.plant) for kind in kinds
    }
    return compare(controllers, lambda c: run.simulate(controller=c))


#: Rows of the task grid between two samples of the inverse kinematics of :func:`compare_task_run` (10 ms at 1 ms).
IK_EVERY = 20


def compare_task_run(run: Run, kinds: Sequence[str]) -> Comparison:
    """A task-space run's law beside joint-space laws following the same motion turned into joints.

    Kind "task_space" runs the run as it is; every other kind follows the frame's path turned into joints by
    inverse kinematics at the samples (every 10 ms at 1 ms steps: :func:`ctc.controller.task_space.joint_motion`,
    a spline through them), with the task's K_p, K_d on every joint (the mean of their diagonals when they
    differ per axis). Every record gets the frame's desired and actual pose and its error (``x_des``, ``x``,
    ``ex``) against the same path, so the rows compare task errors too.

    Raises:
        InvalidTrajectory: the path out of reach at a sample (its time named).
    """
    from ctc.controller import make_controller
    from ctc.controller.task_kinematics import joint_motion
    from ctc.controller.task_record import fill_task_columns
    from ctc.controller.task_space import TaskSpace
    from ctc.gains import Gains

    task_ctrl = run.controller
    assert isinstance(task_ctrl, TaskSpace)
    asm = run.assemble()
    grid, task = asm.inp.grid, asm.inp.grid.task
    assert task is not None
    every = IK_EVERY if grid.half_steps else IK_EVERY // 2
    motion = joint_motion(task_ctrl.robot, task_ctrl.frame_id, task_ctrl.rows, grid.t, task, asm.inp.q0, every)
    joints = dataclasses.replace(run, trajectory=motion)
    kp, kd = (float(np.mean(np.diag(k))) for k in (task_ctrl.gains.kp, task_ctrl.gains.kd))
    gains = Gains.from_values(kp, kd, run.robot.nv)
    controllers: dict[str, Controller] = {
        kind: task_ctrl if kind == "task_space" else make_controller(kind, run.robot, gains) for kind in kinds
    }
    steps = grid.at_steps()

    def simulate_one(controller: Controller) -> SimulationResult:
        if controller is task_ctrl:
            return run.simulate()
        result = joints.simulate(controller=controller)
        rows = len(result.t)
        fill_task_columns(task_ctrl, result, task.p[steps][:rows], task.rot[steps][:rows])
        facts = {"frame": task_ctrl.frame, "task": task_ctrl.task, "axes": task_ctrl.axis_names}
        result.info = result.info.replace(task=facts)
        return result

    return compare(controllers, simulate_one)


def write_comparison(
    out: str | Path, comparison: Comparison, *, figures: bool = True, force: bool = False
) -> list[Path]:
    """Write compare.json and the two figures into the folder ``out`` (as a whole, see :mod:`ctc.runs.folder`)."""
    from ctc.runs.folder import RunDir

    folder = RunDir(out, force=force)
    try:
        folder.write_text("compare.json", comparison.to_json())
        names = ["compare.json"]
        if figures:
            names += comparison.save_figures(folder.path_for)
        folder.commit()
    except BaseException:
        folder.abort()
        raise
    return [folder.path / name for name in names]


def compare_folders(folders: Sequence[str | os.PathLike[str]]) -> Comparison:
    """Saved run folders side by side (``ctc compare RUN_A RUN_B ...``): their records as they are, no run.

    Each is named by its folder (by the path given where two folders have one name); their facts come
    from each folder's ``summary.json``. The runs must be of one robot's joints (their time grids may differ).

    Raises:
        CtcError: a folder holds no record (named).
        InvalidConfig: fewer than two folders, the same folder twice, or runs of other joints (the folder named).
    """
    paths = [Path(f).expanduser() for f in folders]
    for path in paths:
        if not path.is_dir():
            raise CtcError(f"{path}: {'not a folder' if path.exists() else 'no such run folder'}")
    if len(paths) < 2:
        raise InvalidConfig("runs", f"expected two run folders or more, got {len(paths)}")
    if len({p.resolve() for p in paths}) != len(paths):
        raise InvalidConfig("runs", f"a run folder is named twice: {', '.join(map(str, paths))}")
    names = [p.name for p in paths]
    labels = names if len(set(names)) == len(names) else [str(p) for p in paths]
    results = {label: _saved_result(path) for label, path in zip(labels, paths, strict=True)}
    first_label, first = next(iter(results.items()))
    for label, result in results.items():
        if result.v_names != first.v_names:
            raise InvalidConfig(
                "runs", f"{label}: joints {result.v_names} are not those of {first_label} ({first.v_names})"
            )
    return Comparison(results, {label: r.status for label, r in results.items()}, what="run")


def _saved_result(folder: Path) -> SimulationResult:
    """A run folder's record, its status and the facts of its ``summary.json`` (no robot loaded)."""
    from ctc.names import RUN_STATUSES
    from ctc.record.folder import read_record
    from ctc.record.info import RunInfo
    from ctc.spec.run_spec import read_regular

    try:
        facts = json.loads(read_regular(folder / "summary.json", "summary"))  # at most 8 MiB, never a FIFO
    except (CtcError, OSError, ValueError):
        facts = None
    facts = facts if isinstance(facts, dict) else {}
    status: RunStatus = next((s for s in RUN_STATUSES if s == facts.get("status")), "completed")
    result = read_record(folder, status=status)
    known = {f.name for f in dataclasses.fields(RunInfo)}
    with contextlib.suppress(TypeError):  # a summary of another layout: the record without its facts
        result.info = RunInfo(**{k: v for k, v in facts.items() if k in known})
    return result


def compare(controllers: dict[str, Controller], simulate_one: Callable[[Controller], SimulationResult]) -> Comparison:
    """Run ``simulate_one(controller)`` for each controller (the same plant, trajectory, sensor for all).

    A diverged run keeps its partial record, with status "diverged".
    """
    results: dict[str, SimulationResult] = {}
    statuses: dict[str, RunStatus] = {}
    for name, controller in controllers.items():
        try:
            result = simulate_one(controller)
        except SimulationDiverged as err:
            result = err.result
        results[name] = result
        statuses[name] = result.status
    return Comparison(results, statuses)
