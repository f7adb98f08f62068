"""The summary of a run: the facts of ``summary.json`` and the table ``ctc simulate`` prints."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from ctc.record.result import SimulationResult
from ctc.runs.run import Run


def summary(run: Run, result: SimulationResult) -> dict[str, Any]:
    """The content of summary.json.

    The result's facts (:meth:`~ctc.record.result.SimulationResult.summary`: settings, status, steps,
    per-joint max |e| [rad], rms e [rad], max |tau| [N m]) plus the robot (name, ``nq``, ``nv``,
    its source and package folders as in ``config.toml``), the planned and simulated time [s]
    and when the summary was written.
    """
    info = result.summary()
    info.update(
        robot=run.robot.name,
        robot_source=run.resolved_spec().robot.source,
        package_dirs=list(run.resolved_spec().robot.package_dirs),
        nq=run.robot.nq,
        nv=run.robot.nv,
        duration_s=run.spec.simulation.duration,
        simulated_s=float(result.t[-1]) if len(result.t) else 0.0,
        written_at=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    )
    return info


def summary_table(info: dict[str, Any], names: Sequence[str]) -> str:
    """Per joint: max |e|, rms e, max |tau|, one line each under a header, in each joint's units.

    Joints of one kind carry their unit in the header (``max |e| [rad]``, ``max |tau| [N m]``); a robot with
    revolute and prismatic joints carries it in each cell (``1.234e-03 m``, ``2.500 N``).

    Args:
        info: a :func:`summary` with its figures (not None: the run has rows) and their ``units``.
        names: the joint names (the record's ``v_names``), one per figure.
    """
    units = info.get("units") or {}
    e_units = units.get("error") or ["rad"] * len(names)
    tau_units = units.get("torque") or ["N m"] * len(names)
    uniform = len(set(e_units)) <= 1 and len(set(tau_units)) <= 1
    if uniform and names:
        e_head, tau_head = f" [{e_units[0]}]", f" [{tau_units[0]}]"
    else:
        e_head = tau_head = ""
    lines = [f"{'joint':<24} {'max |e|' + e_head:>14} {'rms e' + e_head:>14} {'max |tau|' + tau_head:>16}"]
    for i, name in enumerate(names):
        e_max, e_rms, tau = (info[k][i] for k in ("max_abs_error", "rms_error", "max_abs_torque"))
        e_unit, tau_unit = ("", "") if uniform else (f" {e_units[i]}", f" {tau_units[i]}")
        shown = repr(name)[1:-1] if not name.isprintable() else name  # a line break in a name stays on its line
        cells = (_number(e_max, ".3e") + e_unit, _number(e_rms, ".3e") + e_unit, _torque(tau) + tau_unit)
        lines.append(f"{shown:<24} {cells[0]:>14} {cells[1]:>14} {cells[2]:>16}")
    return "\n".join(lines + task_table(info))


def task_table(info: dict[str, Any]) -> list[str]:
    """A task-space run's lines: per task axis max |ex| and rms ex [m | rad] (none for a joint-space run).

    Its joint errors e are then the posture's, q_0 ⊖ q, which the null-space task holds as it can.
    """
    task = info.get("task")
    if not task or task.get("max_abs_task_error") is None:
        return []
    lines = [
        f"(task space: e above is the posture's q_0 - q; the frame {task['frame']!r} follows its path on these axes)",
        f"{'task axis':<24} {'max |ex|':>14} {'rms ex':>14}",
    ]
    for axis, e_max, e_rms in zip(task["axes"], task["max_abs_task_error"], task["rms_task_error"], strict=True):
        unit = "rad" if axis.startswith("r") else "m"
        lines.append(f"{axis + ' [' + unit + ']':<24} {_number(e_max, '.3e'):>14} {_number(e_rms, '.3e'):>14}")
    return lines


def _number(x: float | None, fmt: str) -> str:
    """A figure of the table; a non-finite one (null in summary.json) as "n/a"."""
    return "n/a" if x is None else format(x, fmt)


def _torque(x: float | None) -> str:
    """A torque with 3 decimals, in exponent form from 1e6 on (no 300-digit columns)."""
    return _number(x, ".3f" if x is not None and abs(x) < 1e6 else ".3e")


def unmodelled_line(info: dict[str, Any]) -> str:
    """What the plant holds that the controller does not know (``info["unmodelled"]``), as one line."""
    unknown = info.get("unmodelled") or []
    if unknown:
        return "the plant holds what the controller does not know: " + ", ".join(unknown)
    return "the plant is the URDF's rigid bodies: nothing the controller does not know"


#: Below this max |e| [rad | m] a continuous run of an exact model tracks to round-off.
ROUND_OFF_ERROR = 1e-9


def round_off_hint(info: dict[str, Any]) -> str | None:
    """The one-line hint that the paper's errors of order 1e-3 need sampled control, when a run tracks to round-off.

    Given for continuous control with nothing unmodelled and every max |e| below :data:`ROUND_OFF_ERROR`.
    """
    errors = info.get("max_abs_error")
    if info.get("control_mode") != "continuous" or info.get("unmodelled") or not errors:
        return None
    worst = max((e for e in errors if e is not None), default=None)
    if worst is None or worst >= ROUND_OFF_ERROR:
        return None
    return (
        f"continuous control of an exact model tracks to round-off (max |e| {worst:.1e}); the paper's errors "
        "of order 1e-3 come with sampled control: --control-period 0.001"
    )


def summary_line(info: dict[str, Any]) -> str:
    """One line: robot, steps and step, control mode, wall time, engine and status of a :func:`summary`."""
    mode = info["control_mode"] + (f" ({info['control_period_s']:g} s)" if info["control_period_s"] else "")
    return (
        f"{info['robot']}: {info['steps']} steps of {info['dt_s']:g} s, {mode} control, "
        f"{info['wall_time_s']:.2f} s wall, engine {info['engine']}, status {info['status']}"
    )
