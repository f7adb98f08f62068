"""A run's loop, linearised where it starts: the sampling of its settings and the gravity stiffness at q_des(0).

The one place a run (:class:`ctc.runs.run.Run`) becomes loops of :mod:`ctc.analysis.loop`: the pre-run
warning of ``ctc simulate``, ``ctc analyze`` and ``ctc gains --control-period`` all read it. The run is
taken duck-typed (its ``spec``, ``robot``, ``plant``, ``controller``, ``trajectory``, ``sensor``), so that
:mod:`ctc.runs` may import this module.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ctc.analysis.loop import (
    MAX_STATES,
    CoupledLoop,
    FloatArray,
    JointLoop,
    Sampling,
    gravity_stiffness,
    loop_warnings,
)
from ctc.exceptions import InvalidConfig

__all__ = ["coupled_loop_of_run", "linearisation_point", "sampling_of_run", "warnings_of_run"]


def linearisation_point(run: Any) -> FloatArray:
    """q*: the desired configuration at t = 0 (nq,), where the run's loop is linearised."""
    from ctc.assembly import to_configuration

    sample = run.trajectory.sample(np.array([0.0]))
    return np.asarray(to_configuration(run.robot, np.asarray(sample.q, dtype=float)), dtype=float)[0]


def sampling_of_run(run: Any, period: float | None = None) -> Sampling:
    """The run's control period (or ``period`` [s]), delay, actuator lag and velocity estimate.

    Raises:
        InvalidConfig: continuous control (no ``simulation.control_period``) and no ``period``.
    """
    period = run.spec.simulation.control_period if period is None else period
    if period is None:
        raise InvalidConfig(
            "simulation.control_period",
            "the loop analysis is of sampled control: give a control period (--control-period S)",
        )
    return Sampling.of(period, run.spec.controller.delay_periods, run.plant.actuator_time_constant, run.sensor)


def coupled_loop_of_run(run: Any, period: float | None = None) -> CoupledLoop:
    """Every joint's sampled loop of ``run`` (the diagonal of K_p, K_d), coupled by K_g at q* (the plant's model).

    Raises:
        InvalidConfig: continuous control and no ``period``, or a controller without joint gains K_p, K_d.
    """
    from ctc.gains import Gains

    gains = getattr(run.controller, "gains", None)
    if getattr(run.controller, "kind", None) == "task_space":
        raise InvalidConfig("controller.kind", "the loop analysis is of joint-space laws; the task-space law's "
                            "pre-run warning checks one sampled loop per task axis")  # fmt: skip
    if not isinstance(gains, Gains):
        kind = getattr(run.controller, "kind", type(run.controller).__name__)
        raise InvalidConfig("controller.kind", f"the loop analysis takes joint gains K_p, K_d; {kind!r} has none")
    stiffness = gravity_stiffness(run.plant.model, linearisation_point(run))
    return CoupledLoop(np.diag(gains.kp), np.diag(gains.kd), stiffness, sampling_of_run(run, period))


def warnings_of_run(run: Any, period: float, periods: int) -> list[str]:
    """The pre-run warning of a sampled run (:func:`ctc.analysis.loop.loop_warnings`) of ``periods`` periods.

    A delay of at least the run's periods is left to the run, which refuses it; a loop of more than
    :data:`~ctc.analysis.loop.MAX_STATES` states is not analysed, and says so.
    """
    delay = run.spec.controller.delay_periods
    if delay >= periods:
        return []
    sampling = sampling_of_run(run, period)
    if sampling.states(run.robot.nv) > MAX_STATES:
        return [f"the sampled loop was not checked for stability: {delay} periods of delay make "
                f"{sampling.states(run.robot.nv)} states (at most {MAX_STATES} are analysed)"]  # fmt: skip
    if getattr(run.controller, "kind", None) == "task_space":
        return _task_warnings(run, sampling)
    try:
        coupled = coupled_loop_of_run(run, period)
    except (ValueError, np.linalg.LinAlgError):  # a singular M at q*, gains out of range: the run says what is wrong
        return []
    return loop_warnings(coupled.joints(), run.robot.dof_names, coupled)


def _task_warnings(run: Any, s: Sampling) -> list[str]:
    """One sampled loop per task axis, named by its axis.

    The task-space law makes each axis's error a double integrator, as the joint-space law does each joint's
    (gravity cancelled in the task's coordinates; the change of J over a period is left out).
    """
    gains = run.controller.gains
    loops = [
        JointLoop(float(p), float(d), s.period, s.delay_periods, s.actuator_time_constant, s.velocity, s.filter_gain)
        for p, d in zip(np.diag(gains.kp), np.diag(gains.kd), strict=True)
    ]
    return loop_warnings(loops, run.controller.axis_names, what="task axis")
