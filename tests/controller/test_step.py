"""The one-call controller step: the built-in laws run in C++ and equal the pure-Python torque()."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from ctc.controller import PD, ComputedTorque, PDGravity
from ctc.engines import kernel
from ctc.engines.contract import KernelLaw
from ctc.exceptions import InvalidSimulation
from ctc.gains import Gains
from ctc.robot import load_robot

ROBOTS: dict[str, dict[str, Any]] = {
    "two_link": {},
    "panda": {"lock": ["panda_finger_joint1", "panda_finger_joint2"]},
    "double_pendulum_continuous": {},
}
KINDS = (ComputedTorque, PD, PDGravity)


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    return load_robot(request.param, **ROBOTS[request.param])


def _inputs(robot, rng):
    """A random state and desired sample (configurations by pin.integrate, so continuous pairs have norm 1)."""
    q = pin.integrate(robot.model, robot.q_ref, rng.uniform(-1.5, 1.5, robot.nv))
    q_des = pin.integrate(robot.model, robot.q_ref, rng.uniform(-1.5, 1.5, robot.nv))
    return q, rng.uniform(-3, 3, robot.nv), q_des, rng.uniform(-3, 3, robot.nv), rng.uniform(-10, 10, robot.nv)


def _full_gains(nv, rng) -> Gains:
    """Symmetric positive-definite K_p, K_d with off-diagonal coupling."""
    a, b = rng.normal(size=(nv, nv)), rng.normal(size=(nv, nv))
    return Gains.from_values(a @ a.T + 30 * np.eye(nv), b @ b.T + 10 * np.eye(nv), nv)


def _gain_sets(nv, rng):
    return {"paper": Gains.from_values(40.0, 12.6, nv), "full": _full_gains(nv, rng)}


@pytest.mark.parametrize("cls", KINDS, ids=lambda c: c.kind)
def test_step_equals_python_torque(robot, cls, rng):
    """ctrl(q, v, q_des, v_des, a_des) equals the pure-Python torque() to 1e-12, diagonal and full gains."""
    assert kernel.available(), kernel.unavailable_reason()
    for gains in _gain_sets(robot.nv, rng).values():
        ctrl = cls(robot, gains)
        for _ in range(50):
            args = _inputs(robot, rng)
            tau = ctrl(*args)
            ref = ctrl.torque(*args)
            assert tau.shape == (robot.nv,)
            scale = max(1.0, float(np.max(np.abs(ref))))
            assert np.max(np.abs(tau - ref)) <= 1e-12 * scale


@pytest.mark.parametrize("cls", KINDS, ids=lambda c: c.kind)
def test_builtin_step_does_not_call_torque(two_link, cls, rng):
    """A built-in controller's step runs in the kernel: it gives the same τ with torque() made to fail."""
    ctrl = cls(two_link, Gains.from_values(40.0, 12.6, 2))
    args = _inputs(two_link, rng)
    expected = ctrl.torque(*args)

    def boom(*_):
        raise AssertionError("torque() called")

    ctrl.torque = boom
    assert np.max(np.abs(ctrl(*args) - expected)) <= 1e-12 * max(1.0, float(np.max(np.abs(expected))))


def test_step_uses_the_controllers_own_model(two_link, rng):
    """A controller on a mismatched model (link 2 mass x1.5) steps with that model, not the plant's."""
    model = two_link.model.copy()
    inertia = model.inertias[2]
    model.inertias[2] = pin.Inertia(1.5 * inertia.mass, inertia.lever, 1.5 * inertia.inertia)
    wrong = ComputedTorque(dataclasses.replace(two_link, model=model), Gains.from_values(40.0, 12.6, 2))
    exact = ComputedTorque(two_link, Gains.from_values(40.0, 12.6, 2))
    args = _inputs(two_link, rng)
    assert np.max(np.abs(wrong(*args) - wrong.torque(*args))) <= 1e-12 * 10
    assert np.max(np.abs(wrong(*args) - exact(*args))) > 1e-3


def test_subclass_uses_its_own_torque(two_link, rng):
    """A user's subclass of a built-in controller is called through its own torque(), not the kernel's law."""

    class Saturated(ComputedTorque):
        def torque(self, q, v, q_des, v_des, a_des):
            return np.clip(super().torque(q, v, q_des, v_des, a_des), -1.0, 1.0)

    ctrl = Saturated(two_link, Gains.from_values(40.0, 12.6, 2))
    args = _inputs(two_link, rng)
    unclipped = ComputedTorque(two_link, Gains.from_values(40.0, 12.6, 2))(*args)
    assert np.max(np.abs(unclipped)) > 1.0  # the clip matters for this input
    assert np.array_equal(ctrl(*args), np.clip(unclipped, -1.0, 1.0))


def test_step_takes_array_likes(two_link):
    """Lists and integers are converted: the step gives the same τ as on float arrays."""
    ctrl = ComputedTorque(two_link, Gains.from_values(40.0, 12.6, 2))
    lists = ([0, 1], [0.5, -0.5], [1, 1], [0, 0], [2, -2])
    arrays = [np.asarray(x, dtype=float) for x in lists]
    assert np.max(np.abs(ctrl(*lists) - ctrl.torque(*arrays))) <= 1e-12 * 100
    sliced = [np.repeat(a, 2)[::2] for a in arrays]  # non-contiguous views
    assert np.max(np.abs(ctrl(*sliced) - ctrl.torque(*arrays))) <= 1e-12 * 100


@pytest.mark.parametrize("bad", ["q", "v", "q_des", "v_des", "a_des"])
def test_step_names_an_argument_of_the_wrong_size(two_link, bad):
    """An argument of 3 values for nv = 2 raises InvalidSimulation naming it and the expected shape."""
    ctrl = ComputedTorque(two_link, Gains.from_values(40.0, 12.6, 2))
    args = {name: np.zeros(2) for name in ("q", "v", "q_des", "v_des", "a_des")}
    args[bad] = np.zeros(3)
    with pytest.raises(InvalidSimulation, match=rf"^{bad}: expected shape \(2,\), got 3"):
        ctrl(**args)


def test_step_refuses_a_matrix_argument(two_link):
    """A 2-D array where a vector is expected is refused, naming the argument."""
    ctrl = PD(two_link, Gains.from_values(40.0, 12.6, 2))
    with pytest.raises(InvalidSimulation, match=r"^v_des: expected a vector, got shape \(2, 2\)"):
        ctrl(np.zeros(2), np.zeros(2), np.zeros(2), [[0, 0], [0, 0]], np.zeros(2))


def test_control_law_runs_the_law_it_is_given(two_link, rng):
    """kernel.ControlLaw(KernelLaw) runs that law: a PD law with M_0 = 2 M(q_ref) gives twice PD's torque."""
    pd = PD(two_link, Gains.from_values(40.0, 12.6, 2))
    law = pd.kernel_law()
    assert law is not None and law.kind == "pd" and law.model is pd.robot.model
    doubled = kernel.ControlLaw(KernelLaw("pd", law.model, law.kp, law.kd, 2 * law.m0))
    args = _inputs(two_link, rng)
    expected = 2 * pd.torque(*args)
    assert np.max(np.abs(doubled(*args) - expected)) <= 1e-12 * max(1.0, float(np.max(np.abs(expected))))
