r"""Controllers, one module per kind, and the registry by kind.

Computed torque (the paper's eqs. 2 and 4), its feed-forward variant, two PD baselines, and adaptive
computed torque (Slotine & Li 1987), and computed torque in task space (:mod:`.task_space`, issue 23).

Every controller maps the measured state and the desired motion to joint torques (:mod:`.base`):

.. math::

    \tau = \kappa(q, \dot q, q_{des}, \dot q_{des}, \ddot q_{des})

with the tracking errors :math:`e = q_{des} \ominus q` (``pin.difference``, so continuous joints work)
and :math:`\dot e = \dot q_{des} - \dot q`. The kinds: :mod:`.computed_torque` ("ctc"),
:mod:`.feedforward`, :mod:`.pd` ("pd", "pd_gravity") and :mod:`.adaptive` (a controller with a state,
its parameter estimates, which both engines carry).

The controller owns its model: pass a :class:`~ctc.robot.Robot` whose model may differ from the
plant's (model mismatch) — the simulator never shares one.
"""

from __future__ import annotations

from typing import Any

from ctc.controller.adaptive import AdaptiveComputedTorque
from ctc.controller.base import PAPER_KD, PAPER_KP, Controller, StepFn, is_builtin
from ctc.controller.computed_torque import ComputedTorque
from ctc.controller.feedforward import FeedForward
from ctc.controller.pd import PD, PDGravity
from ctc.controller.task_space import TaskSpace
from ctc.exceptions import InvalidConfig
from ctc.gains import DiagonalGains, Gains
from ctc.names import CONTROLLER_KINDS, FrictionCompensation
from ctc.plant.friction import Friction
from ctc.robot import Robot

__all__ = [
    "CONTROLLERS",
    "PAPER_KD",
    "PAPER_KP",
    "PD",
    "AdaptiveComputedTorque",
    "ComputedTorque",
    "Controller",
    "FeedForward",
    "PDGravity",
    "StepFn",
    "TaskSpace",
    "is_builtin",
    "make_controller",
]


def _registry(*classes: type[Controller]) -> dict[str, type[Controller]]:
    """The classes by kind, in the order of CONTROLLER_KINDS: one built-in class per kind, or an error at import."""
    by_kind = {c.kind: c for c in classes if c.builtin_class is c}
    if sorted(by_kind) != sorted(CONTROLLER_KINDS) or len(classes) != len(CONTROLLER_KINDS):
        raise ImportError(f"ctc.controller: expected one class per kind of {CONTROLLER_KINDS}, got {sorted(by_kind)}")
    return {kind: by_kind[kind] for kind in CONTROLLER_KINDS}


#: The built-in controllers by kind (the kinds of :data:`~ctc.engines.contract.CONTROLLER_KINDS`, in order).
CONTROLLERS: dict[str, type[Controller]] = _registry(
    ComputedTorque, FeedForward, PD, PDGravity, AdaptiveComputedTorque, TaskSpace
)


def make_controller(
    kind: str,
    robot: Robot,
    gains: Gains | DiagonalGains,
    *,
    friction_compensation: FrictionCompensation | None = None,
    friction: Friction | None = None,
    copy_model: bool = True,
    **task: Any,
) -> Controller:
    """Build a built-in controller by its kind (one of :data:`CONTROLLERS`), with its defaults otherwise.

    ``ctc.make_controller("ctc", robot, ctc.gains_from_wn_zeta(6.3246, 1.0))``: per-joint gains of one value
    are every joint's. The controller works on its own copy of ``robot``'s model (``copy_model``). Kind
    "task_space" takes gains per task axis and its keywords (``frame``, ``task``, ``axes``, ``posture_gains``,
    ``singular_threshold``: :class:`~ctc.controller.task_space.TaskSpace`).

    Raises:
        InvalidConfig: an unknown kind (the kinds named), task keywords for another kind.
        InvalidGain: gains for another number of joints.
    """
    if kind not in CONTROLLERS:
        raise InvalidConfig("controller.kind", f"unknown controller {kind!r}", valid=sorted(CONTROLLERS))
    if task and kind != "task_space":
        raise InvalidConfig(f"controller.{next(iter(task))}", f"a keyword of kind 'task_space', the kind is {kind!r}")
    return CONTROLLERS[kind](
        robot, gains, friction_compensation=friction_compensation, friction=friction, copy_model=copy_model, **task
    )
