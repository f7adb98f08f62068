"""The package's vocabulary: every enumeration of ctc, written once as a ``Literal`` and the tuple of its values.

Every copy elsewhere (the run spec's field types, the CLI's choices, the controller registry, the compiled
kernel's tables, checked at import) derives from these. This module imports nothing of ctc: any module may
use it, at the bottom of the house.
"""

from __future__ import annotations

from typing import Literal, get_args

__all__ = [
    "CONTROLLER_KINDS",
    "CONTROL_MODES",
    "ENGINES",
    "EXECUTORS",
    "FORWARD_DYNAMICS",
    "FRICTION_COMPENSATIONS",
    "FRICTION_STEPS",
    "GEOMETRY_KINDS",
    "JOINT_SPACE_KINDS",
    "KERNEL_STATUSES",
    "RECORD_EXTRAS",
    "RECORD_FORMATS",
    "RUN_STATUSES",
    "TRAJECTORY_KINDS",
    "VELOCITY_ESTIMATES",
    "ControlMode",
    "ControllerKind",
    "DivergenceCause",
    "EngineName",
    "ExecutorName",
    "ForwardDynamics",
    "FrictionCompensation",
    "FrictionStep",
    "GainValue",
    "GeometryKind",
    "KernelStatus",
    "PerJoint",
    "RecordExtra",
    "RecordFormat",
    "RunStatus",
    "TaskKind",
    "TrajectoryKind",
    "VelocityEstimate",
]

#: Engines of :func:`ctc.simulation.simulate`: the compiled kernel when it can run the controller
#: ("auto"), the reference loop in Python, the kernel, or the kernel on the model's generated dynamics
#: (:mod:`ctc.engines.dynamics_writer`: RNEA and forward dynamics written as C and compiled per model).
EngineName = Literal["auto", "python", "kernel", "generated"]
ENGINES: tuple[EngineName, ...] = get_args(EngineName)

#: Controllers with a compiled law: computed torque (eqs. 2, 4), its feed-forward variant evaluated on the
#: desired state, the two PD baselines, adaptive computed torque (Slotine & Li 1987) and computed torque in
#: task space (issue 23), in the order of the C++ enum.
ControllerKind = Literal["ctc", "feedforward", "pd", "pd_gravity", "adaptive", "task_space"]
CONTROLLER_KINDS: tuple[ControllerKind, ...] = get_args(ControllerKind)
#: The kinds that follow a joint trajectory (all but "task_space", which follows a frame's motion).
JOINT_SPACE_KINDS: tuple[ControllerKind, ...] = tuple(k for k in CONTROLLER_KINDS if k != "task_space")

#: The tasks of a task-space controller: the frame's position (3 axes) or its pose (6).
TaskKind = Literal["position", "pose"]

#: What a controller adds of its model's friction F̂: F̂ at the measured velocity ("model"), at the desired
#: velocity ("desired"), or nothing ("none": the paper's eq. (2) literally).
FrictionCompensation = Literal["model", "desired", "none"]
FRICTION_COMPENSATIONS: tuple[FrictionCompensation, ...] = get_args(FrictionCompensation)

#: How the engines integrate the plant's friction F(q̇) (``[plant] friction_step``): inside classical RK4, cut into
#: sub-steps near a velocity reversal of a joint with dry friction ("substep"), or by an L-stable implicit step of
#: its own, Strang-split from RK4 on the rest of eq. (1) ("implicit", :mod:`ctc.plant.friction_step`).
FrictionStep = Literal["substep", "implicit"]
FRICTION_STEPS: tuple[FrictionStep, ...] = get_args(FrictionStep)

#: The velocity a controller measures: the true one, or the low-passed backward difference of the
#: measured positions over the control period (sampled control).
VelocityEstimate = Literal["exact", "difference"]
VELOCITY_ESTIMATES: tuple[VelocityEstimate, ...] = get_args(VelocityEstimate)

#: Control modes: the law at every RK4 stage, or a zero-order hold over whole steps.
ControlMode = Literal["continuous", "sampled"]
CONTROL_MODES: tuple[ControlMode, ...] = get_args(ControlMode)

#: How the engines compute the plant's acceleration: the articulated-body algorithm, or M = CRBA and
#: M a = τ − nle by a dense Cholesky solve (the same to ~1e-14; faster for small nv, see
#: :data:`ctc.engines.contract.CRBA_MAX_NV`, and the one for models with mimic joints, which ABA refuses).
ForwardDynamics = Literal["aba", "crba"]
FORWARD_DYNAMICS: tuple[ForwardDynamics, ...] = get_args(ForwardDynamics)

#: How a closed-loop run ended.
RunStatus = Literal["completed", "diverged", "interrupted"]
RUN_STATUSES: tuple[RunStatus, ...] = get_args(RunStatus)

#: Why a run diverged, in the order both engines test it: a non-finite q, v or τ, then max|τ| above
#: the torque bound, then max|v| above the speed bound.
DivergenceCause = Literal["non_finite", "tau_bound", "v_bound"]

#: How one run of the compiled kernel ended, in the order of its C++ enum (``error``: a C++ exception;
#: ``interrupted``: stopped on request, Ctrl-C).
KernelStatus = Literal["completed", DivergenceCause, "error", "interrupted"]
KERNEL_STATUSES: tuple[KernelStatus, ...] = get_args(KernelStatus)

#: The optional arrays of a record: the plant's acceleration [rad/s²] (nv), the controller's newest command
#: [N m] (nv), the measured configuration (nq) and velocity [rad/s] (nv), and an adaptive controller's parameter
#: estimates Φ̂ (p, see :class:`ctc.engines.contract.Adaptation`).
RecordExtra = Literal["a", "tau_cmd", "q_meas", "v_meas", "phi"]
RECORD_EXTRAS: tuple[RecordExtra, ...] = get_args(RecordExtra)

#: What the animation draws of a robot (``--geometry``): the URDF's ``<visual>``, its ``<collision>``, or the
#: kinematic skeleton (:mod:`ctc.viz.skeleton`); in this order of fallback when one has nothing to show.
GeometryKind = Literal["visual", "collision", "skeleton"]
GEOMETRY_KINDS: tuple[GeometryKind, ...] = get_args(GeometryKind)

#: One number for every joint, or one per joint (a run spec's per-joint values: friction, noise, limits).
PerJoint = float | tuple[float, ...]
#: A gain: one number for every joint, one per joint (a diagonal), or a matrix (nv rows of nv).
GainValue = float | tuple[float, ...] | tuple[tuple[float, ...], ...]

#: Record file formats; the first is the default (``ctc.record.files``).
RecordFormat = Literal["parquet", "csv", "npz"]
RECORD_FORMATS: tuple[RecordFormat, ...] = get_args(RecordFormat)

#: The sweep executors by name (``ctc sweep --executor``, ``ctc.sweeps.executors``).
ExecutorName = Literal["threads", "processes", "dask"]
EXECUTORS: tuple[ExecutorName, ...] = get_args(ExecutorName)

#: The trajectory kinds of a ``[trajectory]`` table (``ctc.trajectories.config`` holds their keys; checked there).
TrajectoryKind = Literal[
    "quintic", "trapezoid", "sinusoid", "waypoints", "data", "fourier", "paper",
    "task_line", "task_circle", "task_waypoints", "task_data",
]  # fmt: skip
TRAJECTORY_KINDS: tuple[TrajectoryKind, ...] = get_args(TrajectoryKind)
