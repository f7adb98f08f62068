r"""What an exported law holds: :class:`ExportedLaw`, made from a controller (:func:`law_of_controller`) or a run.

The law is the built-in controller's, exactly (:meth:`ctc.controller.Controller.kernel_law`: its kind, its
model, K_p, K_d, M_0, its friction F̂ and compensation, the adaptation), plus what ``ctc_law_step`` does
around it at each control period of T seconds, in the order of the simulator's sampled loop
(:mod:`ctc.engines.python_loop`, ``control``):

1. the velocity: the measured q̇ (``"exact"``), or the backward difference of the measured positions
   through the first-order low-pass of :mod:`ctc.plant.sensor`,
   :math:`y_k = y_{k-1} + \alpha\,((q_k \ominus q_{k-1})/T - y_{k-1})`, started on the q̇ given at the
   first period;
2. the law at (q, q̇ estimate, q_des, v_des, a_des) and, for the adaptive law, Φ̂;
3. adaptive: :math:`\hat\Phi \leftarrow \hat\Phi + T\,\Gamma Y^\top s` (forward Euler over the period);
4. the delay line: the command of period p comes out at period p + d (the line starts full of the
   first command).

The torque limit and the actuator's lag are the plant's (the record's applied ``tau``), not the law's:
they are not exported.

The task-space law (kind "task_space", :mod:`ctc.controller.task_space`) also takes the frame's desired
motion x_des at each period (:class:`ExportedTask`: the frame, the task axes and their gains; K_p, K_d
are then the null-space posture's).
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ctc.controller import Controller, is_builtin
from ctc.engines.contract import Adaptation
from ctc.exceptions import InvalidConfig
from ctc.names import CONTROLLER_KINDS, TaskKind, VelocityEstimate
from ctc.plant.friction import Friction
from ctc.regressor import inertial_names, inertial_parameters

if TYPE_CHECKING:
    from ctc.runs.run import Run

__all__ = [
    "EXPORTED_KINDS",
    "ExportedLaw",
    "ExportedTask",
    "Provenance",
    "check_kind",
    "law_of_controller",
    "law_of_run",
    "model_parameters",
    "sha256_of",
]

#: The controller kinds that are exported: every built-in kind.
EXPORTED_KINDS: tuple[str, ...] = CONTROLLER_KINDS


def check_kind(kind: str) -> str:
    """``kind`` when it is exported.

    Raises:
        InvalidConfig: an unknown kind, the exported kinds listed.
    """
    if kind not in EXPORTED_KINDS:
        raise InvalidConfig("controller.kind", f"unknown controller {kind!r}", valid=EXPORTED_KINDS)
    return kind


def sha256_of(path: Path | None) -> str | None:
    """The SHA-256 of a file's bytes (64 hexadecimal digits), None without a file."""
    if path is None or not path.is_file():
        return None
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass(frozen=True)
class Provenance:
    """Where the controller's model comes from, for the exported README.

    Attributes:
        robot: the robot's name.
        source: what was loaded for the controller's model (a URDF path, "two_link" or a robot name).
        urdf_sha256: the SHA-256 of that URDF file (None: no file).
        plant_source: the plant's robot source, when the controller's model is another file.
        payload: the run's payloads on the plant (``[plant] payload`` tables), which the controller's model
            holds only if it was identified with them.
        perturbation: the run's perturbation of the plant (``[plant] perturb``), or None.
        config: the run config the law was exported from (None: from a controller).
    """

    robot: str
    source: str
    urdf_sha256: str | None
    plant_source: str | None = None
    payload: tuple[dict[str, Any], ...] = ()
    perturbation: dict[str, Any] | None = None
    config: str | None = None


@dataclass(frozen=True, eq=False)
class ExportedTask:
    """The task of a task-space law (:class:`ctc.controller.task_space.TaskSpace`), as the C computes it.

    Attributes:
        frame: the frame's name in the controller's model.
        frame_id: its id there.
        task: "position" or "pose".
        rows: the task axes among (x, y, z, rx, ry, rz), increasing (m of them).
        kp: K_p of the task axes [1/s²], (m, m).
        kd: K_d of the task axes [1/s], (m, m).
        threshold: ε, the smallest singular value of J_S below which the pseudo-inverse is damped.
    """

    frame: str
    frame_id: int
    task: TaskKind
    rows: tuple[int, ...]
    kp: np.ndarray
    kd: np.ndarray
    threshold: float

    @property
    def m(self) -> int:
        """The number of task axes (``CTC_LAW_TASK_AXES``)."""
        return len(self.rows)

    @property
    def axis_names(self) -> list[str]:
        """The task axes' names, e.g. ["x", "z"]."""
        from ctc.controller.task_space import TASK_AXES

        return [TASK_AXES[r] for r in self.rows]


@dataclass(frozen=True, eq=False)
class ExportedLaw:
    """One control law as C will compute it (module docstring).

    Attributes:
        kind: the law, one of :data:`EXPORTED_KINDS`.
        model: the controller's model (its own copy), nq and nv of the export.
        q_names: the configuration entries' names (nq), the order of ``q`` and ``q_des``.
        v_names: the degrees of freedom's names (nv), the order of ``v``, ``v_des``, ``a_des`` and ``tau``.
        prismatic: per degree of freedom, True for a prismatic joint (m, m/s, N).
        kp: K_p [1/s²], (nv, nv).
        kd: K_d [1/s], (nv, nv).
        m0: M_0 [kg m²], (nv, nv) (zeros for "ctc" and "adaptive").
        compensation: the friction compensation in effect ("model", "desired" or "none": none when F̂ = 0).
        friction: F̂ of the controller's model.
        adaptation: Λ, K_D, Γ, Φ̂(0) of the adaptive law (None for the other kinds).
        parameter_names: the names of Φ̂'s entries (adaptive; empty otherwise).
        period: the control period T [s] of ``ctc_law_step``.
        sampled: False when the run's control was continuous (T is then the simulator's step dt).
        velocity: "exact" or "difference" (the sensor-side estimate inside ``ctc_law_step``).
        filter_gain: α of the velocity low-pass (1: the raw difference).
        delay: the command delay d [control periods].
        provenance: where the model comes from.
        task: the frame, axes and gains of a task-space law (None for the joint-space kinds; kp, kd are then the
            null-space posture's).
    """

    kind: str
    model: pin.Model
    q_names: tuple[str, ...]
    v_names: tuple[str, ...]
    prismatic: tuple[bool, ...]
    kp: np.ndarray
    kd: np.ndarray
    m0: np.ndarray
    compensation: str
    friction: Friction
    adaptation: Adaptation | None
    parameter_names: tuple[str, ...]
    period: float
    sampled: bool
    velocity: VelocityEstimate = "exact"
    filter_gain: float = 1.0
    delay: int = 0
    provenance: Provenance = field(default_factory=lambda: Provenance("", "", None))
    task: ExportedTask | None = None

    @property
    def nq(self) -> int:
        """Size of q."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of v and of the torques."""
        return int(self.model.nv)

    @property
    def n_parameters(self) -> int:
        """The number of Φ̂'s entries (0 but for the adaptive law)."""
        return 0 if self.adaptation is None else int(self.adaptation.phi0.size)


def _checked_kind(controller: Controller) -> str:
    if not is_builtin(controller):
        name = getattr(controller, "kind", "") or type(controller).__name__
        raise InvalidConfig(
            "controller.kind",
            f"controller {name!r} is not a built-in law: only their laws are exported",
            valid=EXPORTED_KINDS,
        )
    return check_kind(controller.kind)


def _check_period(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value) or value <= 0:
        raise InvalidConfig(name, f"expected a finite number of seconds > 0, got {value!r}")
    return float(value)


def law_of_controller(
    controller: Controller,
    *,
    period: float,
    sampled: bool = True,
    velocity: VelocityEstimate = "exact",
    filter_gain: float = 1.0,
    delay: int = 0,
    provenance: Provenance | None = None,
) -> ExportedLaw:
    """The exported law of a built-in controller, run every ``period`` seconds.

    Args:
        controller: a built-in controller (:func:`ctc.make_controller`), its own model and gains.
        period: T [s], the control period of ``ctc_law_step``.
        sampled: False to say the law came from a run under continuous control (README only).
        velocity: "exact" (the q̇ given) or "difference" (the filtered difference of the q given).
        filter_gain: α in (0, 1] of the difference's low-pass (:meth:`ctc.plant.sensor.Sensor.filter_gain`).
        delay: whole control periods of command delay, >= 0.
        provenance: where the controller's model comes from (default: its robot's source and URDF hash).

    Raises:
        InvalidConfig: a controller that is not built-in, an adaptive law with ``project`` (not exported), a
            model the C writer refuses (a mimic joint), a bad period, gain or delay (the key named).
    """
    kind = _checked_kind(controller)
    law = controller.kernel_law()
    assert law is not None  # a built-in controller (checked)
    period = _check_period("simulation.control_period", period)
    if velocity not in ("exact", "difference"):
        raise InvalidConfig("sensor.velocity", f"unknown estimate {velocity!r}", ("exact", "difference"))
    if not (0.0 < filter_gain <= 1.0):
        raise InvalidConfig("sensor.velocity_filter_hz", f"expected a filter gain in (0, 1], got {filter_gain!r}")
    if isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
        raise InvalidConfig("controller.delay_periods", f"expected a whole number >= 0, got {delay!r}")
    if law.adaptation is not None and law.adaptation.project:
        raise InvalidConfig(
            "controller.project", "the projection of Φ̂ onto consistent parameters (project=True) is not exported"
        )
    from ctc.engines.dynamics_writer import non_finite, unsupported_joint

    bad = unsupported_joint(law.model) or non_finite(law.model)
    if bad is not None:
        raise InvalidConfig("controller.model", f"not exported as C: {bad[1]}")
    robot = controller.robot
    task = None
    if law.task is not None:
        from ctc.controller.task_space import TaskSpace

        assert isinstance(controller, TaskSpace)  # the one built-in kind with a task
        task = ExportedTask(
            frame=law.model.frames[law.task.frame].name, frame_id=int(law.task.frame), task=controller.task,
            rows=tuple(law.task.rows),
            kp=np.array(law.task.kp, dtype=float), kd=np.array(law.task.kd, dtype=float),
            threshold=float(law.task.threshold),
        )  # fmt: skip
    if provenance is None:
        provenance = Provenance(robot.name, robot.source, sha256_of(robot.urdf_path))
    return ExportedLaw(
        kind=kind,
        model=law.model,
        q_names=tuple(robot.config_names),
        v_names=tuple(robot.dof_names),
        prismatic=tuple(robot.is_prismatic(i) for i in range(robot.nv)),
        kp=np.array(law.kp, dtype=float),
        kd=np.array(law.kd, dtype=float),
        m0=np.array(law.m0, dtype=float),
        compensation=law.compensation,
        friction=law.friction if law.friction is not None else Friction.none(robot.nv),
        adaptation=law.adaptation,
        parameter_names=tuple(inertial_names(law.model)) if law.adaptation is not None else (),
        period=period,
        sampled=sampled,
        velocity=velocity,
        filter_gain=float(filter_gain),
        delay=delay,
        provenance=provenance,
        task=task,
    )


def law_of_run(run: Run, config: str | None = None) -> ExportedLaw:
    """The exported law of a run: its controller, control period (dt under continuous control), sensor and delay.

    Args:
        run: a built run (:func:`ctc.runs.run.build_run`).
        config: the config file it came from, for the README.

    Raises:
        InvalidConfig: as :func:`law_of_controller`.
        InvalidSimulation: a control period that is not a whole multiple of dt.
    """
    from ctc.assembly import hold_steps

    s = run.spec.simulation
    hold = hold_steps(s.control_period, s.dt)
    period = hold * s.dt if hold else s.dt  # the loop's period_s = hold * dt
    sensor = run.sensor
    difference = bool(hold) and sensor is not None and sensor.velocity == "difference"
    alpha = sensor.filter_gain(hold * s.dt) if (sensor is not None and hold) else 1.0
    ctrl_robot = run.controller.robot
    plant_spec = run.spec.plant
    provenance = Provenance(
        robot=run.robot.name,
        source=ctrl_robot.source,
        urdf_sha256=sha256_of(ctrl_robot.urdf_path),
        plant_source=None if ctrl_robot.source == run.robot.source else run.robot.source,
        payload=tuple(p.to_dict() for p in plant_spec.payload),
        perturbation=None if plant_spec.perturb is None else dataclasses.asdict(plant_spec.perturb),
        config=config,
    )
    return law_of_controller(
        run.controller,
        period=period,
        sampled=bool(hold),
        velocity="difference" if difference else "exact",
        filter_gain=alpha,
        delay=run.spec.controller.delay_periods,
        provenance=provenance,
    )


def model_parameters(law: ExportedLaw) -> list[tuple[str, float]]:
    """The controller model's inertial parameters Φ by name (Pinocchio's order), for the README."""
    return list(zip(inertial_names(law.model), inertial_parameters(law.model).tolist(), strict=True))
