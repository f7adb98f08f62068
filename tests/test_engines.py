"""`simulate(engine=...)`: the compiled kernel gives the Python loop's record, for every built-in controller."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ctc import simulation
from ctc.controller import make_controller
from ctc.engines import python_loop as loops
from ctc.exceptions import KernelUnavailable
from ctc.gains import Gains
from ctc.robot import load_robot
from ctc.simulation import simulate

ROBOTS = {
    "two_link": lambda: load_robot("two_link"),
    "panda": lambda: load_robot("panda", lock=["panda_finger_joint1", "panda_finger_joint2"]),
    "double_pendulum_continuous": lambda: load_robot("double_pendulum_continuous"),
}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    return ROBOTS[request.param]()


def _controller(robot, kind):
    own = replace(robot, model=robot.model.copy())
    return make_controller(kind, own, Gains.from_values(40.0, 12.6, robot.nv))


@pytest.mark.parametrize("period", [None, 5e-3], ids=["continuous", "sampled"])
@pytest.mark.parametrize("kind", ["ctc", "pd", "pd_gravity"])
def test_kernel_equals_python(robot, kind, period):
    """Same robot, controller, mode and start off the trajectory: records agree to ≤ 1e-12."""
    ctrl = _controller(robot, kind)
    kwargs = {"duration": 0.5, "control_period": period, "initial_error": 0.05}
    py = simulate(robot, ctrl, engine="python", **kwargs)
    kern = simulate(robot, ctrl, engine="kernel", **kwargs)
    assert py.info["engine"] == "python" and kern.info["engine"] == "kernel"
    assert len(py.t) == len(kern.t) == 501
    for name in ("q", "v", "tau", "e", "e_dot"):
        assert np.max(np.abs(getattr(py, name) - getattr(kern, name))) <= 1e-12, name


def test_kernel_chunks_give_the_single_call_record(monkeypatch):
    """Cut into chunks of 7 control periods, the kernel's sampled record equals the one-call record."""
    robot = load_robot("two_link")
    whole = simulate(robot, duration=1.0, control_period=3e-3, engine="kernel")
    monkeypatch.setattr(loops, "KERNEL_CHUNK_STEPS", 20)
    cut = simulate(robot, duration=1.0, control_period=3e-3, engine="kernel")
    assert np.array_equal(whole.q, cut.q) and np.array_equal(whole.tau, cut.tau)


def test_auto_picks_the_kernel_for_builtins_and_python_otherwise():
    """engine="auto": the kernel for computed torque, Python for a user-written controller."""
    from ctc.controller import ComputedTorque

    class Mine(ComputedTorque):
        """A user's variant (its torque could be anything)."""

    robot = load_robot("two_link")
    assert simulate(robot, duration=0.1).info["engine"] == "kernel"
    mine = Mine(robot, Gains.from_values(40.0, 12.6, 2))
    assert simulate(robot, mine, duration=0.1).info["engine"] == "python"
    with pytest.raises(KernelUnavailable, match="Mine"):
        simulate(robot, mine, duration=0.1, engine="kernel")


@pytest.fixture(scope="module")
def stiff_divergence() -> dict[str, simulation.SimulationDiverged]:
    """The stiff sampled run (K_p = 1e6, 10 ms hold) diverging in each engine: the errors by engine."""
    robot = load_robot("two_link")
    stiff = make_controller("ctc", robot, Gains.from_values(1e6, 2e3, 2))
    errors = {}
    for engine in ("python", "kernel"):
        with pytest.raises(simulation.SimulationDiverged) as info:
            simulate(robot, stiff, control_period=1e-2, duration=5.0, engine=engine)
        errors[engine] = info.value
    return errors


def test_kernel_divergence_keeps_the_partial_record(stiff_divergence):
    """The stiff sampled run diverges in the kernel at the same step as in Python, with the same rows."""
    errors = stiff_divergence
    assert errors["python"].step == errors["kernel"].step
    assert np.array_equal(errors["python"].result.q, errors["kernel"].result.q)


def test_unknown_engine_is_refused():
    """An engine name that does not exist is an InvalidSimulation naming the valid ones."""
    with pytest.raises(simulation.InvalidSimulation, match="auto, python, kernel"):
        simulate(load_robot("two_link"), duration=0.1, engine="gpu")


def test_kernel_divergence_names_the_joint_like_python(stiff_divergence):
    """The kernel's divergence message names the same quantity and joints as the Python loop's."""
    messages = {engine: (str(err), err.joint) for engine, err in stiff_divergence.items()}
    assert messages["python"] == messages["kernel"]
    assert "joint1" in messages["kernel"][0]
