r"""The plant of a run: the robot it really is, and every term of eq. (1) it adds to its rigid body.

.. math::

    M(q)\,\ddot q + C(q, \dot q)\,\dot q + F(\dot q) + G(q) + \tau_d = \tau_a \qquad (1)

with τ_a the applied torque: the command clamped to the torque limit, through the actuator's
first-order lag (time constant T_a) when there is one. :func:`build_plant` makes one from a
loaded robot and the ``[plant]`` settings; the robot as loaded stays the controller's nominal model
(payloads and perturbations act on a copy).

Dry friction is stiff: F_c tanh(q̇/ε) has slope F_c/ε at rest, so q̈ = M⁻¹(… − F(q̇)) has an
eigenvalue up to λ = max(F_v + F_c/ε)/μ1 (μ1 the smallest eigenvalue of M, property 2.1), far past
classical RK4's stability |λ h| ≲ 2.8 at dt = 1 ms on a light link. :meth:`Plant.substeps` cuts the
steps where it matters — those near a velocity reversal of a joint with dry friction — into
sub-steps with |λ h| ≤ 2 (and every step, when a term is that stiff everywhere: viscous friction
on a light link, a fast actuator), so a run at the default smoothing is accurate; beyond
:data:`MAX_SUBSTEPS` the step is refused as too coarse, naming the numbers. With
``friction_step = "implicit"`` a step near a reversal takes the dry friction out of RK4 into an L-stable
implicit step of its own (:mod:`ctc.plant.friction_step`): no sub-steps for it, at any smoothing.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig, InvalidSimulation
from ctc.names import FRICTION_STEPS, FrictionStep, PerJoint
from ctc.plant.disturbance import Disturbance, disturbance_grid
from ctc.plant.friction import (
    DEFAULT_FRICTION_STEP,
    DEFAULT_SMOOTHING,
    FloatArray,
    Friction,
    friction_of_model,
    joint_vector,
)
from ctc.plant.payload import Payload, with_payloads
from ctc.plant.perturb import Perturbation, perturbed
from ctc.robot import Robot

#: The most RK4 sub-steps a step may be cut into for a stiff term.
MAX_SUBSTEPS = 256
#: The bound of |λ h| that sub-steps keep to (classical RK4 is stable on the real axis up to ≈ 2.785).
STIFF_LAMBDA_H = 2.0


@dataclass(frozen=True, eq=False)
class Plant:
    """The true robot of a run.

    Attributes:
        robot: the robot as simulated (its model carries the payloads and perturbations).
        nominal: the robot as loaded (the controller's nominal model).
        friction: F(q̇) of eq. (1).
        disturbances: the terms of τ_d(t), summed.
        torque_limit: the clamp of the applied torque [N m | N], shape (nv,) (inf: none), or None.
        actuator_time_constant: T_a [s] (0: none).
        friction_source: where F_v and F_c come from: "urdf" (the URDF's ``<dynamics>``) or "given".
        seed: the run's seed (a noise term without a seed of its own gets it plus its index).
        spec: the settings it was built from (:class:`PlantSpec`).
        friction_step: how the engines integrate F(q̇): "substep" (inside RK4, sub-stepped near velocity
            reversals) or "implicit" (:mod:`ctc.plant.friction_step`).
    """

    robot: Robot
    nominal: Robot
    friction: Friction
    disturbances: tuple[Disturbance, ...] = ()
    torque_limit: FloatArray | None = None
    actuator_time_constant: float = 0.0
    friction_source: dict[str, str] = field(default_factory=lambda: {"viscous": "urdf", "coulomb": "urdf"})
    seed: int = 0
    spec: PlantSpec | None = None
    friction_step: FrictionStep = DEFAULT_FRICTION_STEP

    @classmethod
    def of(cls, robot: Robot) -> Plant:
        """The robot as loaded, with its URDF friction and nothing else."""
        return cls(robot, robot, friction_of_model(robot.model), spec=PlantSpec())

    @property
    def payloads(self) -> tuple[Payload, ...]:
        """The payloads added."""
        return () if self.spec is None else self.spec.payload

    @property
    def perturbation(self) -> tuple[float, int] | None:
        """(percent, seed) of the inertia perturbation, or None."""
        p = None if self.spec is None else self.spec.perturb
        return None if p is None else (p.percent, self.seed if p.seed is None else p.seed)

    @property
    def model(self) -> pin.Model:
        """The simulated model."""
        return self.robot.model

    @property
    def is_rigid(self) -> bool:
        """True when the plant is its model's rigid body alone (no friction, disturbance, limit or lag)."""
        return (
            self.friction.is_zero
            and not self.disturbances
            and self.torque_limit is None
            and self.actuator_time_constant == 0
        )

    def disturbance_on(self, t: ArrayLike) -> FloatArray | None:
        """τ_d at the times ``t`` [s], shape (J, nv), or None without a disturbance."""
        return disturbance_grid(self.disturbances, t, self.robot.nv, self.seed) if self.disturbances else None

    def friction_step_for(self, cancelled: Friction | None = None) -> FrictionStep:
        """The friction step the engines take: :attr:`friction_step`, but "substep" under a cancelling controller.

        A controller that adds back a friction model with a non-zero term at the true velocity in every
        stage (``cancelled``, see :meth:`substeps`) cancels the plant's inside each RK4 evaluation; the
        implicit step would split the two stiff terms apart, so such a run keeps the sub-stepped step.
        """
        if self.friction_step == "implicit" and (cancelled is None or cancelled.is_zero):
            return "implicit"
        return "substep"

    def substeps(self, q_samples: np.ndarray, dt: float, cancelled: Friction | None = None) -> tuple[int, int, float]:
        """RK4 sub-steps of every step and of a step near a dry-friction velocity reversal, and λ [1/s].

        With the implicit friction step (:meth:`friction_step_for`) a step near a reversal takes the dry
        friction out of RK4 (:mod:`ctc.plant.friction_step`): it is cut as every other step (by viscous
        friction over μ1 and the actuator's lag), and λ stays the dry friction's stiffness.

        Args:
            q_samples: configurations along the motion (nq each), where μ1 = min eig M(q) is taken.
            dt: the step [s].
            cancelled: friction that a continuous controller adds back at the true velocity in every
                stage (its model's, compensated at the measured = true velocity): only what is left of
                the plant's friction is stiff (nothing, when the model's friction is the plant's).

        Raises:
            InvalidSimulation: a term so stiff that even :data:`MAX_SUBSTEPS` sub-steps cannot resolve it.
        """
        lam_all = 1.0 / self.actuator_time_constant if self.actuator_time_constant > 0 else 0.0
        lam_stiff = lam_all
        net = self.friction
        if cancelled is not None and cancelled.smoothing == net.smoothing:
            net = Friction(
                np.abs(net.viscous - cancelled.viscous), np.abs(net.coulomb - cancelled.coulomb), net.smoothing
            )
        if not net.is_zero:
            mu1 = smallest_inertia(self.robot.model, q_samples)
            lam_all = max(lam_all, float(np.max(net.viscous)) / mu1)
            lam_stiff = max(lam_all, float(np.max(net.slope_at_rest())) / mu1)
        every = _count(lam_all * dt)
        implicit = self.friction_step_for(cancelled) == "implicit"
        stiff = every if implicit else _count(lam_stiff * dt)  # implicit: no sub-steps near a reversal
        if stiff > MAX_SUBSTEPS:
            raise InvalidSimulation(self._too_stiff(dt, lam_all if implicit else lam_stiff, stiff, implicit=implicit))
        return every, stiff, lam_stiff

    def _too_stiff(self, dt: float, lam: float, count: int, *, implicit: bool) -> str:
        eps = self.friction.smoothing
        dry = "" if implicit else f"dry friction F_c/ε with ε = {eps:g} rad/s, "
        what = f"{dry}viscous friction over μ1, or 1/T_a"
        fix = (
            "less viscous friction or a slower actuator"
            if implicit
            else "a larger plant.coulomb_smoothing or a slower actuator"
        )
        return (
            f"dt = {dt:g} s cannot resolve the plant's stiffest term: λ = {lam:.3g} 1/s ({what}) needs |λ h| <= "
            f"{STIFF_LAMBDA_H:g}, {count} RK4 sub-steps per step (at most {MAX_SUBSTEPS}): use dt <= "
            f"{MAX_SUBSTEPS * STIFF_LAMBDA_H / lam:.3g} s, {fix}"
        )

    def describe(self) -> dict[str, Any]:
        """What the plant contains, for summaries."""
        return {
            "rigid_body": ["M", "C", "G"],
            "friction": None
            if self.friction.is_zero
            else {**self.friction.describe(), "source": dict(self.friction_source)},
            "payloads": [p.to_dict() for p in self.payloads],
            "perturbation": None
            if self.perturbation is None
            else {"percent": self.perturbation[0], "seed": self.perturbation[1]},
            "disturbance": [d.to_dict() for d in self.disturbances],
            "seed": self.seed,
            "torque_limit": None if self.torque_limit is None else self.torque_limit.tolist(),
            "actuator_time_constant_s": self.actuator_time_constant,
            "friction_step": self.friction_step,
        }


def _count(lam_h: float) -> int:
    return max(1, math.ceil(lam_h / STIFF_LAMBDA_H)) if math.isfinite(lam_h) else MAX_SUBSTEPS + 1


def smallest_inertia(model: pin.Model, q_samples: np.ndarray) -> float:
    """μ1: the smallest eigenvalue of M(q) over the sampled configurations [kg m² | kg] (property 2.1)."""
    data = model.createData()
    least = math.inf
    for q in q_samples:
        m = pin.crba(model, data, q)
        least = min(least, float(np.linalg.eigvalsh(np.triu(m) + np.triu(m, 1).T)[0]))
    return least


@dataclass(frozen=True)
class PlantSpec:
    """The ``[plant]`` section of a run spec: what the true robot adds to the rigid body of its model.

    ::

        [plant]                      # default: the robot as loaded, its URDF damping/friction
        viscous = [0.8, 0.5]         # F_v per joint [N m s/rad | N s/m]; replaces the URDF damping
        coulomb = [0.6, 0.4]         # F_c per joint [N m | N]; dry friction F_c tanh(q̇/ε)
        coulomb_smoothing = 1e-3     # ε [rad/s | m/s]
        payload = { link = "link2", mass = 0.5, com = [0.0, 0.0, 0.2] }   # or a list of tables
        perturb = { percent = 10.0, seed = 7 }
        disturbance = { kind = "constant", value = [0.3, 0.0] }   # or a list of tables, summed
        torque_limit = "urdf"        # or a number, or a list per joint [N m | N]
        actuator_time_constant = 0.0 # [s]
        friction_step = "substep"    # or "implicit": how the engines integrate F(q̇)

    Attributes:
        viscous: F_v per joint [N m s/rad | N s/m] in place of the URDF's damping (None: the URDF's).
        coulomb: F_c per joint [N m | N] in place of the URDF's friction (None: the URDF's).
        coulomb_smoothing: ε [rad/s | m/s] > 0.
        payload: rigid bodies added to links.
        perturb: a consistent random perturbation of every link's inertia.
        disturbance: the terms of τ_d, summed.
        torque_limit: "urdf" (the URDF's effort limits; joints without one are not clamped), a limit per
            joint [N m | N] (inf: none), or None (no clamp).
        actuator_time_constant: T_a [s] ≥ 0.
        friction_step: "substep" (F(q̇) inside RK4, sub-stepped near velocity reversals) or "implicit" (an
            L-stable step of its own, :mod:`ctc.plant.friction_step`); default :data:`DEFAULT_FRICTION_STEP`.

    Values whose length depends on the robot are checked when the plant is built (:func:`build_plant`).
    """

    viscous: PerJoint | None = field(default=None, metadata={"what": "a number or a list per joint [N m s/rad]"})
    coulomb: PerJoint | None = field(default=None, metadata={"what": "a number or a list per joint [N m]"})
    coulomb_smoothing: float = field(default=DEFAULT_SMOOTHING, metadata={"what": "a number [rad/s]"})
    payload: tuple[Payload, ...] = field(default=(), metadata={"list_of_tables": True})
    perturb: Perturbation | None = None
    disturbance: tuple[Disturbance, ...] = field(default=(), metadata={"list_of_tables": True})
    torque_limit: Literal["urdf"] | PerJoint | None = field(
        default=None, metadata={"what": '"urdf", a number or a list per joint [N m]'}
    )
    actuator_time_constant: float = field(default=0.0, metadata={"what": "a time >= 0 [s]"})
    friction_step: FrictionStep = DEFAULT_FRICTION_STEP

    def __post_init__(self) -> None:
        """A single payload or disturbance given in Python becomes a tuple of one."""
        for key in ("payload", "disturbance"):
            value = getattr(self, key)
            if isinstance(value, Payload | Disturbance):
                object.__setattr__(self, key, (value,))
            elif isinstance(value, list):
                object.__setattr__(self, key, tuple(value))


def simulated_robot(robot: Robot, spec: PlantSpec, seed: int = 0) -> Robot:
    """The robot as simulated: ``robot`` with the spec's payloads and perturbation (itself without them).

    ``seed`` seeds a perturbation that has no seed of its own.

    Raises:
        InvalidConfig: a payload on a link that does not exist or is fixed to the world, a bad perturbation.
    """
    model = with_payloads(robot.model, spec.payload) if spec.payload else robot.model
    if spec.perturb is not None:
        model = perturbed(model, spec.perturb.percent, seed if spec.perturb.seed is None else spec.perturb.seed)
    return robot if model is robot.model else _with_model(robot, model)


def build_plant(
    robot: Robot,
    spec: PlantSpec | None = None,
    *,
    seed: int = 0,
    simulated: Robot | None = None,
    **settings: Any,
) -> Plant:
    """The plant of ``robot``: its URDF friction (or the given), payloads, perturbation, disturbance, limits, lag.

    ::

        plant = ctc.build_plant(robot, payload=ctc.Payload("link2", 0.5, (0, 0, 0.2)), viscous=0.1)

    Args:
        robot: the robot as loaded (stays the nominal model).
        spec: the ``[plant]`` settings (default: the robot as loaded).
        seed: the run's seed, for the random terms without a seed of their own (a noise disturbance, the
            perturbation).
        simulated: the simulated robot when it was built before (:func:`simulated_robot` of this spec).
        **settings: :class:`PlantSpec` fields over ``spec`` (``viscous=0.1``, ``payload=[...]``).

    Raises:
        InvalidConfig: an unknown setting, values of the wrong length or sign, a payload on a missing link
            (the key named).
    """
    if settings:
        from ctc.spec.schema import parse_table

        base = spec if spec is not None else PlantSpec()
        unknown = sorted(set(settings) - {f.name for f in dataclasses.fields(PlantSpec)})
        if unknown:
            raise InvalidConfig(
                f"plant.{unknown[0]}", "unknown key", [f"plant.{f.name}" for f in dataclasses.fields(PlantSpec)]
            )
        spec = parse_table(
            PlantSpec, {**{f.name: getattr(base, f.name) for f in dataclasses.fields(PlantSpec)}, **settings}, "plant"
        )
    spec = spec if spec is not None else PlantSpec()
    nv = robot.nv
    urdf = friction_of_model(robot.model, spec.coulomb_smoothing)
    fv = urdf.viscous if spec.viscous is None else joint_vector(spec.viscous, nv, "plant.viscous")
    fc = urdf.coulomb if spec.coulomb is None else joint_vector(spec.coulomb, nv, "plant.coulomb")
    source = {name: "urdf" if getattr(spec, name) is None else "given" for name in ("viscous", "coulomb")}
    many = len(spec.disturbance) > 1
    for i, term in enumerate(spec.disturbance):
        term.check(nv, f"plant.disturbance[{i}]" if many else "plant.disturbance")
    tc = spec.actuator_time_constant
    if isinstance(tc, bool) or not isinstance(tc, int | float) or not math.isfinite(tc) or tc < 0:
        raise InvalidConfig("plant.actuator_time_constant", f"expected a time >= 0 [s], got {tc!r}")
    if spec.friction_step not in FRICTION_STEPS:
        raise InvalidConfig(
            "plant.friction_step", f"expected one of {list(FRICTION_STEPS)}, got {spec.friction_step!r}"
        )
    return Plant(
        robot=simulated_robot(robot, spec, seed) if simulated is None else simulated,
        nominal=robot,
        friction=Friction(fv, fc, spec.coulomb_smoothing),
        disturbances=spec.disturbance,
        torque_limit=_torque_limit(robot, spec.torque_limit),
        actuator_time_constant=float(tc),
        friction_source=source,
        seed=seed,
        spec=spec,
        friction_step=spec.friction_step,
    )


def _with_model(robot: Robot, model: pin.Model) -> Robot:
    return dataclasses.replace(robot, model=model)


def _torque_limit(robot: Robot, value: str | ArrayLike | None) -> FloatArray | None:
    if value is None:
        return None
    if isinstance(value, str):
        if value != "urdf":
            raise InvalidConfig("plant.torque_limit", f'expected "urdf" or a list of limits, got {value!r}')
        return robot.effort_limits()
    try:
        limit = np.array(np.broadcast_to(np.asarray(value, dtype=float), (robot.nv,)))
    except (TypeError, ValueError):
        raise InvalidConfig(
            "plant.torque_limit", f'expected "urdf" or a number or list of {robot.nv} limits [N m | N], got {value!r}'
        ) from None
    if np.any(np.isnan(limit)) or np.any(limit <= 0):
        raise InvalidConfig("plant.torque_limit", f"expected limits > 0 [N m | N] (inf: none), got {limit.tolist()}")
    return limit
