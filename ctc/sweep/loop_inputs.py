"""The closed-loop inputs of many cases, built the way a run builds one, on shared models.

:func:`ctc.runs.run.build_run` and :func:`ctc.simulation.simulate` load the robot, build the plant and
the controller (on its own copy of its model), sample the desired motion and assemble one
:class:`~ctc.engines.contract.LoopInput`. Done per case that costs more than a one-second run of
the two-link arm in the kernel, and gives every case its own models, which the kernel's batch
(:func:`ctc.engines.kernel.run_batch`) cannot share. :class:`InputBuilder` makes the same inputs,
step for step the same calls (:func:`~ctc.runs.run.resolve_gains`,
:func:`~ctc.runs.plant_config.plant_from_table`, :func:`~ctc.controller.make_controller`,
:func:`~ctc.simulation.desired_grid`, :func:`~ctc.simulation.initial_state`,
:func:`~ctc.simulation.plant_terms`, :func:`~ctc.simulation.sensor_terms_of`), and keeps what cases
share:

- the robot as loaded, per ``[robot]`` table;
- the plant's model, per robot, payloads and perturbation (so cases that differ only in gains,
  friction, disturbance, noise, control period, delay or duration run in one batch);
- the controller's own copy of its model, per robot and ``controller.model``;
- the desired grid, per robot, trajectory, step, step count and ``allow_limits``;
- the plant's terms and sub-steps, per model, friction, limit, lag, grid and start, when the plant
  has no disturbance (a disturbance's grid is the case's own).

Every shared object is a pure function of its key, so a case's input — and its record — is the same
whichever cases it was built with (tests compare each with :meth:`ctc.runs.run.Run.simulate`).
The caches are guarded by one lock: threads may build cases at once.
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, NamedTuple, TypeVar

import numpy as np

from ctc.controller import Controller, make_controller
from ctc.engines.contract import LoopInput, PlantTerms
from ctc.exceptions import InvalidConfig, InvalidSimulation, InvalidTrajectory
from ctc.gains import Gains
from ctc.names import FRICTION_COMPENSATIONS
from ctc.plant.friction import Friction, friction_of_model
from ctc.plant.plant import Plant
from ctc.robot import Robot, load_robot
from ctc.runs.budget import check_run_size
from ctc.runs.config import RunConfig
from ctc.runs.plant_config import controller_robot, plant_from_table, sensor_from_table
from ctc.runs.run import check_gravity, resolve_gains
from ctc.simulation import (
    DEFAULT_MAX_SPEED,
    cancelled_friction,
    checked_delay,
    default_trajectory,
    desired_grid,
    hold_steps,
    initial_state,
    model_copy,
    plant_terms,
    record_extras,
    sensor_terms_of,
    steps_for,
)
from ctc.sweep.cases import canonical_json
from ctc.trajectories import trajectory_from_dict

__all__ = ["InputBuilder", "PreparedCase"]

T = TypeVar("T")
#: Entries kept per cache (grids and terms of cases that differ in every value come and go).
CACHE_SIZE = 256


class PreparedCase(NamedTuple):
    """A case ready to run.

    Attributes:
        inp: the closed-loop input (its plant and controller models shared with the cases of its batch).
        engine: "kernel", "generated" or "python" (the engine ``ctc.simulate`` would choose for it, except
            that "auto" never takes generated code: a sweep over plant parameters would compile per case).
        gains: the controller's K_p, K_d (the error bound's), or None for a controller without them.
        torque_limit: True when the plant clamps the applied torque (the saturated share is defined).
        batch: what cases share to run in one batch: the ids of the plant's and the controller's models, the engine.
    """

    inp: LoopInput
    engine: str
    gains: Gains | None
    torque_limit: bool
    batch: tuple[int, int, str]


class InputBuilder:
    """Builds the :class:`~ctc.engines.contract.LoopInput` of case configurations, sharing what cases share."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._caches: dict[str, OrderedDict[Hashable, Any]] = {}

    def _cached(self, cache: str, key: Hashable, make: Callable[[], T]) -> T:
        """The cached value of ``key`` (made under the lock on a miss: one object per key)."""
        with self._lock:
            entries = self._caches.setdefault(cache, OrderedDict())
            if key in entries:
                entries.move_to_end(key)
                return entries[key]
            value = make()
            entries[key] = value
            if len(entries) > CACHE_SIZE:
                entries.popitem(last=False)
            return value

    def robot(self, cfg: RunConfig) -> Robot:
        """The robot as loaded (the nominal model), once per ``[robot]`` table."""
        key = (cfg.source, cfg.gravity, tuple(cfg.lock), tuple(cfg.package_dirs), cfg.balance_inertia)

        def load() -> Robot:
            robot = load_robot(
                cfg.source, gravity=cfg.gravity, lock=cfg.lock, package_dirs=cfg.package_dirs,
                balance_inertia=cfg.balance_inertia,
            )  # fmt: skip
            check_gravity(robot, cfg.gravity)
            return robot

        return self._cached("robot", key, load)

    def prepare(self, cfg: RunConfig) -> PreparedCase:
        """The input of one case, as :func:`~ctc.runs.run.build_run` and ``Run.simulate`` would make it.

        Raises:
            CtcError: what building or simulating the case's run would raise before it runs (an invalid
                value, a control period that is not a multiple of the step, a missing link ...).
        """
        robot = self.robot(cfg)
        check_run_size(cfg.duration, cfg.dt, robot.nq, robot.nv)
        gains_key = canonical_json([cfg.kp, cfg.kd, cfg.wn, cfg.zeta])
        gains = self._cached("gains", (id(robot), gains_key), lambda: resolve_gains(cfg, robot.nv))
        plant = self._plant(cfg, robot)
        sensor = sensor_from_table(cfg.sensor, robot.nv, cfg.seed)
        controller, engine = self._controller(cfg, robot, gains, gains_key, plant)
        n = steps_for(cfg.duration, cfg.dt)
        hold = hold_steps(cfg.control_period, cfg.dt)
        if hold > n:
            raise InvalidSimulation(
                f"control_period {cfg.control_period:g} s is longer than the run ({cfg.duration:g} s): the "
                "controller would run once; give a period of at most the duration"
            )
        sim = plant.robot
        grid = self._cached(
            "grid",
            (id(robot), canonical_json(cfg.trajectory), cfg.dt, n, cfg.allow_limits, not hold),
            lambda: desired_grid(sim, self._trajectory(cfg, robot), cfg.dt, n, cfg.allow_limits, not hold),
        )
        q0, v0 = initial_state(sim, grid, cfg.q0, cfg.v0, cfg.initial_error)
        sensor_terms = sensor_terms_of(sensor, sim, n, hold, cfg.dt)
        cancelled = cancelled_friction(controller, hold, sensor_terms)
        terms = self._terms(plant, grid, n, q0, cfg.dt, cancelled, (id(sim.model), id(grid)))
        delay = checked_delay(cfg.delay_periods, hold)
        extras = record_extras(controller, terms, sensor_terms, delay)
        inp = LoopInput(
            sim.model, controller, grid, q0, v0, cfg.dt, n, hold, v_bound=DEFAULT_MAX_SPEED,
            terms=terms, sensor=sensor_terms, delay=delay, extras=extras, generated=engine == "generated",
        )  # fmt: skip
        own_gains = getattr(controller, "gains", None)
        batch = (id(sim.model), id(self._own(cfg, robot).model), engine)
        gains_used = own_gains if isinstance(own_gains, Gains) else None
        return PreparedCase(inp, engine, gains_used, plant.torque_limit is not None, batch)

    def _plant(self, cfg: RunConfig, robot: Robot) -> Plant:
        """The plant of ``[plant]``; its model (payloads, perturbation) shared by the cases that give the same.

        The rest of the plant (friction, disturbance, limit, lag) is shared by the cases with the same
        table too (and the same seed, when a disturbance may draw noise from it).
        """
        table = dict(cfg.plant or {})
        model_part = {k: table.pop(k) for k in ("payload", "perturb") if k in table}
        rest_key = (id(robot), canonical_json(table), cfg.seed if "disturbance" in table else None)
        rest = self._cached("plant_rest", rest_key, lambda: plant_from_table(robot, table, cfg.seed))
        if not model_part:
            return rest
        perturb = model_part.get("perturb")
        seed = perturb.get("seed", cfg.seed) if isinstance(perturb, dict) else None
        key = (id(robot), canonical_json(model_part), seed)

        def build() -> tuple[Robot, tuple, tuple[float, int] | None]:
            full = plant_from_table(robot, {**table, **model_part}, cfg.seed)  # checks the payload and perturbation
            return full.robot, full.payloads, full.perturbation

        sim, payloads, perturbation = self._cached("plant_model", key, build)
        return self._cached(
            "plant",
            (rest_key, key),
            lambda: dataclasses.replace(rest, robot=sim, payloads=payloads, perturbation=perturbation),
        )

    def _controller(
        self, cfg: RunConfig, robot: Robot, gains: Gains, gains_key: str, plant: Plant
    ) -> tuple[Controller, str]:
        """The case's controller (as :func:`~ctc.runs.run.build_controller`) on its model's shared copy; its engine.

        A controller the kernel runs is shared by the cases with the same kind, gains and compensation
        (the kernel reads its law, never its Python state); one the Python loop runs is the case's own.
        """
        own = self._own(cfg, robot)
        given = cfg.friction_compensation
        compensation = next((c for c in FRICTION_COMPENSATIONS if c == given), None)
        if given is not None and compensation is None:
            raise InvalidConfig(
                "controller.friction_compensation", f"unknown compensation {given!r}", FRICTION_COMPENSATIONS
            )
        smoothing = plant.friction.smoothing
        key = (id(own), cfg.kind, gains_key, compensation, smoothing, cfg.engine)
        with self._lock:
            shared = self._caches.setdefault("controller", OrderedDict()).get(key)
        if shared is not None:
            return shared
        controller = make_controller(
            cfg.kind, own, gains, friction_compensation=compensation, friction=friction_of_model(own.model, smoothing)
        )
        from ctc.engines.kernel import choose_engine  # the extension loads when a sweep needs it

        # "auto" without generated code: a sweep over plant parameters would compile a model per case
        engine = choose_engine(cfg.engine, controller, plant.robot.model, generated=False)
        if engine != "python":
            return self._cached("controller", key, lambda: (controller, engine))
        return controller, engine

    def _own(self, cfg: RunConfig, robot: Robot) -> Robot:
        """The controller's robot (``controller.model``) on its own copy of the model, shared by the cases."""
        return self._cached(
            "controller_model",
            (id(robot), cfg.model),
            lambda: model_copy(
                controller_robot(robot, cfg.model, gravity=cfg.gravity, lock=cfg.lock, package_dirs=cfg.package_dirs)
            ),
        )

    @staticmethod
    def _trajectory(cfg: RunConfig, robot: Robot):
        if cfg.trajectory is None:
            return default_trajectory(robot)
        try:
            return trajectory_from_dict(cfg.trajectory, robot.nv)
        except InvalidTrajectory as err:
            raise InvalidTrajectory(f"config 'trajectory': {err}") from err

    def _terms(
        self, plant: Plant, grid: Any, n: int, q0: np.ndarray, dt: float, cancelled: Friction | None, where: tuple
    ) -> PlantTerms | None:
        """The plant's terms on the grid (shared when the plant has no disturbance: then they are a pure function)."""
        if plant.disturbances:
            return plant_terms(plant, grid, n, q0, dt, cancelled)[0]
        f = plant.friction
        limit = None if plant.torque_limit is None else plant.torque_limit.tobytes()
        back = None if cancelled is None else (cancelled.viscous.tobytes(), cancelled.coulomb.tobytes())
        key = (
            *where, q0.tobytes(), dt, f.viscous.tobytes(), f.coulomb.tobytes(), f.smoothing, limit,
            plant.actuator_time_constant, back, None if cancelled is None else cancelled.smoothing,
        )  # fmt: skip
        return self._cached("terms", key, lambda: plant_terms(plant, grid, n, q0, dt, cancelled)[0])
