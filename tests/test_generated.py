"""Generated dynamics (ctc.engines.generated): Pinocchio's RNEA and forward dynamics, and the kernel's records."""

from __future__ import annotations

import ctypes
import os

import numpy as np
import pinocchio as pin
import pytest
from urdf_text import joint, link, robot

from ctc.controller import make_controller
from ctc.engines import generated
from ctc.exceptions import KernelUnavailable
from ctc.gains import Gains
from ctc.robot import Robot, load_robot
from ctc.simulation import model_copy, simulate

ROBOTS = {
    "two_link": lambda: load_robot("two_link"),
    "panda7": lambda: load_robot("panda", lock=["panda_finger_joint1", "panda_finger_joint2"]),
}
MIXED = robot(  # a tree of revolute joints about x, an unaligned axis and z, a prismatic one, a fixed tool
    link("base", inertial=False),
    link("a"),
    link("b", com="0.05 0 -0.1"),
    link("c"),
    link("d"),
    link("tool", mass=0.2),
    joint("ja", "base", "a", axis="1 0 0"),
    joint("jb", "a", "b", axis="0.6 0 0.8"),
    joint("jc", "a", "c", kind="prismatic", axis="0 0.6 0.8", xyz="0.1 0.2 -0.3"),
    joint("jd", "c", "d", axis="0 0 1", xyz="0.1 0 -0.2"),
    joint("jt", "d", "tool", kind="fixed", xyz="0 0 -0.1"),
)


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    """Compile into a fresh cache folder (not the user's)."""
    before = os.environ.get("CTC_CACHE")
    os.environ["CTC_CACHE"] = str(tmp_path_factory.mktemp("ctc-cache"))
    yield
    if before is None:
        os.environ.pop("CTC_CACHE")
    else:
        os.environ["CTC_CACHE"] = before


@pytest.fixture(scope="module", params=[*ROBOTS, "mixed"])
def model(request, tmp_path_factory) -> pin.Model:
    if request.param == "mixed":
        path = tmp_path_factory.mktemp("mixed") / "mixed.urdf"
        path.write_text(MIXED)
        return load_robot(str(path)).model
    return ROBOTS[request.param]().model


def test_rnea_and_forward_dynamics_equal_pinocchios(model, rng):
    """At 200 random states: τ = pin.rnea (≤ 1e-12 relative) and q̈ = pin.aba (≤ 1e-10 relative), armature included."""
    model = model.copy()
    model.armature[:] = np.linspace(0.01, 0.05, model.nv)
    dynamics = generated.compiled(model)
    fn = ctypes.CFUNCTYPE(None, *(ctypes.POINTER(ctypes.c_double),) * 4)
    rnea, forward = fn(dynamics.rnea), fn(dynamics.forward)

    def ptr(x: np.ndarray):
        return x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    data = model.createData()
    for _ in range(200):
        q, v, a = rng.uniform(-3, 3, model.nv), rng.uniform(-3, 3, model.nv), rng.uniform(-5, 5, model.nv)
        tau, acc = np.zeros(model.nv), np.zeros(model.nv)
        rnea(ptr(q), ptr(v), ptr(a), ptr(tau))
        want = pin.rnea(model, data, q, v, a)
        assert np.max(np.abs(tau - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))
        forward(ptr(q), ptr(v), ptr(want), ptr(acc))
        assert np.max(np.abs(acc - a)) <= 1e-10 * max(1.0, np.max(np.abs(a)))


def test_the_cache_is_keyed_by_the_models_numbers(model):
    """The same numbers give the same library (compiled once); another mass gives another key."""
    first, again = generated.compiled(model), generated.compiled(model.copy())
    assert first is again and first.path.is_file() and generated.model_key(model) in first.path.name
    heavier = model.copy()
    heavier.inertias[1].mass *= 1.5
    assert generated.model_key(heavier) != generated.model_key(model)


@pytest.mark.parametrize("period", [None, 1e-3], ids=["continuous", "sampled"])
@pytest.mark.parametrize("kind", ["ctc", "feedforward", "pd_gravity"])
@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_generated_engine_gives_the_kernels_record(name, kind, period):
    """engine="generated": the record of the kernel on Pinocchio (≤ 1e-12), for each law that calls RNEA."""
    robot_: Robot = ROBOTS[name]()
    ctrl = make_controller(kind, model_copy(robot_), Gains.from_values(40.0, 12.6, robot_.nv))
    kwargs = {"duration": 0.3, "control_period": period, "initial_error": 0.05}
    ours = simulate(robot_, ctrl, engine="generated", **kwargs)
    base = simulate(robot_, ctrl, engine="kernel", **kwargs)
    assert ours.info["engine"] == "generated" and len(ours.t) == len(base.t) == 301
    for field in ("q", "v", "tau", "e", "e_dot", "a"):
        assert np.max(np.abs(getattr(ours, field) - getattr(base, field))) <= 1e-12, field


def test_models_the_generator_cannot_write_are_refused_by_name():
    """A continuous joint (nq = 2, nv = 1): unsupported_reason names it, engine="generated" refuses the run."""
    robot_ = load_robot("double_pendulum_continuous")
    reason = generated.unsupported_reason(robot_.model)
    assert reason is not None and "revolute and prismatic only" in reason
    with pytest.raises(KernelUnavailable, match="engine 'generated' cannot run"):
        simulate(robot_, duration=0.01, engine="generated")
