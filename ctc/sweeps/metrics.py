"""What a sweep keeps of each case: its figures, not its record.

One row per case (the columns of ``results.parquet``, :mod:`ctc.sweeps.table`):

==================  ===========================================================================
``id``              the case's stable id (:mod:`ctc.sweeps.cases`)
``index``           its place in the design
``seed``            its ``simulation.seed``
*axis keys*         one column per axis, named exactly as the key (``controller.kp``)
``status``          "completed", "diverged" or "failed"
``message``         what stopped a diverged case, the error of a failed one (null otherwise)
``engine``          the engine that ran it: "kernel", "generated" or "python" (null for a failed case;
                    a sweep's "auto": :mod:`ctc.sweeps.engine`)
``steps``           steps recorded (rows − 1; the rows before the divergence)
``diverged_at_s``   when it diverged [s] (null otherwise)
``stable_predicted`` the exact sampled loop's verdict, every joint (:func:`ctc.sweeps.chunk.stable_predicted`;
                    null under continuous control or for a controller other than "ctc")
``peak_abs_error``  max over joints and time of |e| [rad]
``max_abs_error``   per joint, max |e| [rad]  (list, nv)
``rms_error``       per joint, RMS e [rad]  (list, nv)
``max_abs_torque``  per joint, max |τ| [N m]  (list, nv)
``saturated_share`` per joint, the share of rows the torque limit clamped (null without a limit)
``error_bound_rad`` per joint, the bound of max |e| from the unmodelled acceleration
                    (:func:`ctc.error_dynamics.error_bound`; null where it does not apply)
``wall_time_s``     the case's share of its batch's wall time [s] (steps-weighted)
==================  ===========================================================================

The figures are those of the run's ``summary.json`` (:meth:`ctc.record.result.SimulationResult.summary`,
``info.saturated_share``, ``info.error_bound_rad``), computed by the same code from the same
arrays: a replayed case (:func:`ctc.sweeps.replay.replay`) shows exactly the row's numbers. A diverged
case's figures are those of its rows before the divergence; a failed case has none.
"""

from __future__ import annotations

from typing import Any, Literal, get_args

import numpy as np

from ctc.engines.contract import LoopOutput
from ctc.record.result import SimulationResult
from ctc.simulation import record_error_bound
from ctc.sweeps.prepare import PreparedCase

__all__ = [
    "CASE_STATUSES",
    "JOINT_METRICS",
    "CaseStatus",
    "failed_row",
    "metrics_of_output",
    "metrics_of_result",
]

#: How a case ended.
CaseStatus = Literal["completed", "diverged", "failed"]
CASE_STATUSES: tuple[CaseStatus, ...] = get_args(CaseStatus)

#: The per-joint figures (lists of nv numbers), in column order.
JOINT_METRICS = ("max_abs_error", "rms_error", "max_abs_torque", "saturated_share", "error_bound_rad")


def metrics_of_result(result: SimulationResult) -> dict[str, Any]:
    """The figures of a run's result: the sweep's metric columns (see the module docstring).

    ``result.info`` must hold ``saturated_share`` and ``error_bound_rad`` (as ``ctc.simulate`` fills it).
    """
    empty = len(result.t) == 0
    max_e = None if empty else result.max_abs_error()
    return {
        "steps": result.steps,
        "peak_abs_error": None if max_e is None else float(np.max(max_e)),
        "max_abs_error": None if max_e is None else max_e.tolist(),
        "rms_error": None if empty else result.rms_error().tolist(),
        "max_abs_torque": None if empty else result.max_abs_torque().tolist(),
        "saturated_share": result.info.saturated_share,
        "error_bound_rad": result.info.error_bound_rad,
    }


def metrics_of_output(case: PreparedCase, out: LoopOutput) -> dict[str, Any]:
    """The figures of a loop's output, as :func:`metrics_of_result` gives them for the same run's result.

    The record is seen through a :class:`~ctc.record.result.SimulationResult` of its rows (the desired
    samples of the recorded steps' grid rows, as ctc.simulate takes them), so the figures come from
    the very methods a run's summary uses (its q_des, v_des, which no figure reads, are left as the
    record's q, v: no copies).
    """
    inp = case.inp
    grid = inp.grid
    idx = grid.at_steps(inp.record_every)  # the grid rows of the recorded steps, as ctc.simulate takes them
    result = SimulationResult(
        t=grid.t[idx][: out.rows], q=out.q, v=out.v, q_des=out.q, v_des=out.v, a_des=grid.a[idx][: out.rows],
        tau=out.tau, e=out.e, e_dot=out.e_dot, q_names=[], v_names=[], status=out.status, a=out.extras.get("a"),
        stats=out.stats,
    )  # fmt: skip
    shares = None
    steps = out.stats.steps if out.stats is not None else out.rows
    if case.torque_limit and out.saturated is not None and steps:
        shares = (out.saturated / steps).tolist()
    result.info = result.info.replace(
        saturated_share=shares, error_bound_rad=record_error_bound(case.gains, result, sampled=inp.hold > 0)
    )
    return metrics_of_result(result)


def failed_row() -> dict[str, Any]:
    """The metric columns of a case that did not run (all null)."""
    nulls = ("steps", "peak_abs_error", "stable_predicted", "engine", *JOINT_METRICS)
    return dict.fromkeys(nulls)
