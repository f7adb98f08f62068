"""The facts of a run beside its arrays: :class:`RunInfo`, and the warnings it holds.

``result.info`` is a :class:`RunInfo`; ``summary.json`` writes :meth:`RunInfo.as_dict` (the same keys as
ever); ``result.warnings`` gathers what a user should hear, in one list, and the CLI prints it as it is.
A record read back from a file knows only what its file holds: the rest of its info is left at None.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctc.names import ControlMode, EngineName

__all__ = ["RunInfo"]


@dataclass(frozen=True)
class RunInfo:
    """What a closed-loop run was and how it went (None: not known, e.g. for a record read from a file).

    Attributes:
        robot: the robot's name.
        robot_source: what was loaded (a URDF's absolute path, "two_link" or a robot name).
        controller: the controller's kind (its class name for a user's controller).
        kp: K_p [1/s²] as rows (nv lists of nv), when the controller has gains.
        kd: K_d [1/s] as rows.
        controller_terms: what the law compensates (terms of eq. (1) of its model, friction).
        dt_s: the RK4 step [s].
        duration_s: the simulated time asked for [s].
        steps_planned: the steps N of the run.
        control_mode: "continuous" or "sampled".
        control_period_s: the control period [s] (None: continuous control).
        delay_periods: the command delay in control periods.
        record_every: every r-th step recorded.
        engine: the engine that ran ("python", "kernel" or "generated").
        engine_note: why "auto" did not take generated dynamics (None: it did, or another engine was asked for).
        wall_time_s: the run's wall time [s] (checks, loop and record).
        loop_s: the loop's own wall time [s].
        substeps: the plant's RK4 sub-steps: ``every_step``, ``near_stick`` (and ``stiffness_per_s``).
        plant: what the plant holds (:meth:`ctc.plant.plant.Plant.describe`).
        sensor: the sensor (its table), None for the exact state.
        limits: how close the run came to the URDF's limits (:func:`ctc.simulation.limit_usage`).
        limit_warnings: the limits the desired motion leaves (allowed with ``allow_limits``).
        limit_exceedances: the joints whose applied torque or speed went past their URDF limits.
        saturated_share: per joint, the share of steps the torque limit clamped (None without a limit).
        error_bound_rad: the bound of max |e| from the unmodelled acceleration (:func:`ctc.error_dynamics.error_bound`).
        task: a task-space run's frame, task and axes (:mod:`ctc.controller.task_space`), None for a joint-space run.
        task_warnings: where a task-space law's pseudo-inverse was damped near a singularity (with the time).
    """

    robot: str | None = None
    robot_source: str | None = None
    controller: str | None = None
    kp: list[list[float]] | None = None
    kd: list[list[float]] | None = None
    controller_terms: list[str] | None = None
    dt_s: float | None = None
    duration_s: float | None = None
    steps_planned: int | None = None
    control_mode: ControlMode | None = None
    control_period_s: float | None = None
    delay_periods: int = 0
    record_every: int = 1
    engine: EngineName | None = None
    engine_note: str | None = None
    wall_time_s: float | None = None
    loop_s: float | None = None
    substeps: dict[str, Any] | None = None
    plant: dict[str, Any] | None = None
    sensor: dict[str, Any] | None = None
    limits: dict[str, Any] | None = None
    limit_warnings: tuple[str, ...] = ()
    limit_exceedances: tuple[str, ...] = ()
    saturated_share: list[float] | None = None
    error_bound_rad: list[float] | None = None
    task: dict[str, Any] | None = None
    task_warnings: tuple[str, ...] = ()

    @property
    def warnings(self) -> list[str]:
        """What a user should hear of the run, one sentence each: the engine's note, the limits left or exceeded."""
        out = [self.engine_note] if self.engine_note else []
        out += [f"desired motion outside the limits (--allow-limits): {w}" for w in self.limit_warnings]
        return out + list(self.limit_exceedances) + list(self.task_warnings)

    def unmodelled(self) -> list[str]:
        """What the plant holds that the controller does not know, a short phrase each (none: an exact model).

        From ``plant``, ``sensor`` and the delay: payloads, friction the law does not compensate, perturbed
        inertial parameters, disturbances, the actuator's lag, a torque limit, sensor noise and quantisation,
        a filtered velocity estimate, the command delay. Friction counts as known where the law compensates
        it with its model's, the URDF's (``source`` "urdf"). Empty when the run does not say (a record read back).
        """
        plant, sensor, out = self.plant or {}, self.sensor or {}, []
        for p in plant.get("payloads") or []:
            out.append(f"payload {p['mass']:g} kg on {p['link']}")
        friction = plant.get("friction") or {}
        compensated = "friction" in (self.controller_terms or [])  # with the model's friction: the URDF's
        source = friction.get("source") or {}
        kinds = [
            k for k in ("viscous", "coulomb")
            if any(friction.get(k) or []) and not (compensated and source.get(k) == "urdf")
        ]  # fmt: skip
        if kinds:
            out.append(f"{' and '.join(kinds)} friction")
        if plant.get("perturbation"):
            out.append(f"inertial parameters off by up to {plant['perturbation']['percent']:g} %")
        for d in plant.get("disturbance") or []:
            out.append(f"{d.get('kind', '')} disturbance".strip())
        lag = plant.get("actuator_time_constant_s")
        if lag is not None and np.any(lag):
            out.append(f"actuator lag {', '.join(f'{x:g}' for x in np.atleast_1d(lag))} s")
        if plant.get("torque_limit") is not None:
            out.append("torque limit")
        noise = sensor.get("position_noise")
        if noise is not None and np.any(noise):  # one number, or one per joint
            out.append(f"position noise {', '.join(f'{x:g}' for x in np.atleast_1d(noise))}")
        if sensor.get("encoder_counts") or sensor.get("encoder_resolution"):
            out.append("encoder quantisation")
        if sensor.get("velocity") not in (None, "exact"):
            cutoff = sensor.get("velocity_filter_hz")
            out.append("velocity by difference" + (f" low-passed at {cutoff:g} Hz" if cutoff else ""))
        if self.delay_periods:
            out.append(f"delay {self.delay_periods} period{'s' if self.delay_periods > 1 else ''}")
        return out

    def as_dict(self) -> dict[str, Any]:
        """The facts by name, as ``summary.json`` writes them (lists for tuples)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    def replace(self, **changes: Any) -> RunInfo:
        """A copy with these facts changed."""
        return dataclasses.replace(self, **changes)
