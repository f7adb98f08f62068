"""The contract of the closed-loop engines: one input type, one output type, and the tables of names.

Every enumeration of the engines is written once here, as a ``Literal`` type and the tuple of its
values, and every copy elsewhere (the CLI's choices, the controller registry, the compiled kernel's
tables, checked at import) derives from it.
"""

from __future__ import annotations

from typing import Literal, get_args

#: Engines of :func:`ctc.simulation.simulate`: the compiled kernel when it can run the controller
#: ("auto"), the reference loop in Python, or the kernel.
EngineName = Literal["auto", "python", "kernel"]
ENGINES: tuple[EngineName, ...] = get_args(EngineName)

#: Controllers with a compiled law: computed torque (eqs. 2, 4) and the two PD baselines.
ControllerKind = Literal["ctc", "pd", "pd_gravity"]
CONTROLLER_KINDS: tuple[ControllerKind, ...] = get_args(ControllerKind)

#: Control modes: the law at every RK4 stage, or a zero-order hold over whole steps.
ControlMode = Literal["continuous", "sampled"]
CONTROL_MODES: tuple[ControlMode, ...] = get_args(ControlMode)

#: How a closed-loop run ended.
RunStatus = Literal["completed", "diverged", "interrupted"]
RUN_STATUSES: tuple[RunStatus, ...] = get_args(RunStatus)
