"""The exported law (ctc.export): ctc_law_torque and ctc_law_step equal ctc's own controller, in C99 with libm only."""

from __future__ import annotations

import subprocess
import threading

import numpy as np
import pinocchio as pin
import pytest

from ctc.export import STRICT_FLAGS, compile_export, law_of_controller, write_export
from ctc.export.build import c_compiler
from ctc.regressor import random_states

RTOL = 1e-12
KINDS = ("ctc", "feedforward", "pd", "pd_gravity", "adaptive")
STATES = 1000


def _worst_relative(expected: np.ndarray, got: np.ndarray) -> float:
    """The max over states of ‖got − expected‖∞ / ‖expected‖∞."""
    scale = np.max(np.abs(expected), axis=1)
    return float(np.max(np.max(np.abs(got - expected), axis=1) / scale))


def _states(robot, seed: int):
    rng = np.random.default_rng(seed)
    q, v, _ = random_states(robot, STATES, rng)
    q_des, v_des, a_des = random_states(robot, STATES, rng)
    return q, 2.0 * v, q_des, v_des, a_des


@pytest.mark.slow
@pytest.mark.parametrize("robot_key", ["two_link", "ur5", "mixed"])
@pytest.mark.parametrize("kind", KINDS)
def test_torque_equals_the_controller_at_1000_random_states(robots, compiled, robot_key, kind):
    """ctc_law_torque equals the Python controller's torque() at 1000 random states to 1e-12 relative."""
    robot = robots[robot_key]
    controller, law = compiled(robot, kind)
    q, v, q_des, v_des, a_des = _states(robot, 7)
    expected = np.array([controller.torque(*x) for x in zip(q, v, q_des, v_des, a_des, strict=True)])
    got = np.array([law.torque(*x) for x in zip(q, v, q_des, v_des, a_des, strict=True)])
    assert _worst_relative(expected, got) <= RTOL


@pytest.mark.slow
@pytest.mark.parametrize("compensation", ["model", "desired", "none"])
@pytest.mark.parametrize("kind", ["ctc", "pd", "adaptive"])
def test_every_friction_compensation(robots, compiled, kind, compensation):
    """Each friction compensation of the URDF's friction (viscous and dry) is exported as the controller adds it."""
    robot = robots["mixed"]
    controller, law = compiled(robot, kind, compensation)
    assert controller.friction_compensation == compensation and not controller.friction.is_zero
    q, v, q_des, v_des, a_des = _states(robot, 11)
    v[:, 0] = np.linspace(-2e-3, 2e-3, STATES)  # through the dry friction's tanh
    expected = np.array([controller.torque(*x) for x in zip(q, v, q_des, v_des, a_des, strict=True)])
    got = np.array([law.torque(*x) for x in zip(q, v, q_des, v_des, a_des, strict=True)])
    assert _worst_relative(expected, got) <= RTOL


def test_the_compensation_changes_the_torque(robots, compiled):
    """The test of compensations can fail: with and without compensation the exported torques differ."""
    robot = robots["mixed"]
    _, with_model = compiled(robot, "ctc", "model")
    _, without = compiled(robot, "ctc", "none")
    q, v, q_des, v_des, a_des = (x[0] for x in _states(robot, 3))
    assert (
        np.max(np.abs(with_model.torque(q, v, q_des, v_des, a_des) - without.torque(q, v, q_des, v_des, a_des))) > 1e-3
    )


def _sequence(robot, n: int, seed: int):
    """The n measured states and desired samples along a smooth motion (q from random velocities)."""
    rng = np.random.default_rng(seed)
    q0, _, _ = random_states(robot, 1, rng)
    q, qs = q0[0], []
    for _ in range(n):
        q = pin.integrate(robot.model, q, 1e-3 * rng.standard_normal(robot.nv))
        qs.append(q)
    q_des, v_des, a_des = random_states(robot, n, rng)
    return np.array(qs), rng.standard_normal((n, robot.nv)), q_des, v_des, a_des


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_step_delays_the_command_by_whole_periods(robots, compiled, delay):
    """ctc_law_step's output at period p is the law at period p − d (the line starts full of the first command)."""
    robot = robots["mixed"]
    controller, law = compiled(robot, "feedforward", delay=delay)
    q, v, q_des, v_des, a_des = _sequence(robot, 12, 5)
    state = law.new_state()
    got = np.array([law.step(state, 1e-3 * k, q[k], v[k], q_des[k], v_des[k], a_des[k]) for k in range(12)])
    commands = np.array([controller.torque(q[k], v[k], q_des[k], v_des[k], a_des[k]) for k in range(12)])
    expected = commands[np.maximum(np.arange(12) - delay, 0)]
    assert _worst_relative(expected, got) <= RTOL


@pytest.mark.parametrize("alpha", [1.0, 0.3])
def test_step_estimates_the_velocity_by_filtered_differences(robots, compiled, alpha):
    """With the difference estimate, v = low-passed (q_k ⊖ q_{k−1}) / T, started on the v given (sensor.py)."""
    robot = robots["mixed"]
    period = 2e-3
    controller, law = compiled(robot, "ctc", velocity="difference", filter_gain=alpha, period=period)
    q, v, q_des, v_des, a_des = _sequence(robot, 10, 9)
    state = law.new_state()
    est = v[0]
    for k in range(10):
        if k:
            raw = pin.difference(robot.model, q[k - 1], q[k]) / period
            est = est + alpha * (raw - est)
        got = law.step(state, period * k, q[k], v[k], q_des[k], v_des[k], a_des[k])
        expected = controller.torque(q[k], est, q_des[k], v_des[k], a_des[k])
        assert np.max(np.abs(got - expected)) <= RTOL * np.max(np.abs(expected))


def test_step_updates_the_adaptive_estimates_by_euler_over_the_period(robots, compiled):
    """The adaptive step uses Φ̂_p, then Φ̂_{p+1} = Φ̂_p + T Γ Yᵀ s (the simulator's sampled update)."""
    robot = robots["ur5"]
    period = 1e-3
    controller, law = compiled(robot, "adaptive")
    q, v, q_des, v_des, a_des = _sequence(robot, 6, 13)
    state = law.new_state()
    phi = controller.phi0.copy()
    np.testing.assert_array_equal(law.estimates(state), phi)
    for k in range(6):
        tau, rate = controller.adaptive_torque(q[k], v[k], q_des[k], v_des[k], a_des[k], phi)
        got = law.step(state, period * k, q[k], v[k], q_des[k], v_des[k], a_des[k])
        assert np.max(np.abs(got - tau)) <= RTOL * np.max(np.abs(tau))
        phi = phi + period * rate
        estimates = law.estimates(state)
        assert np.max(np.abs(estimates - phi)) <= RTOL * np.max(np.abs(phi))
    assert np.max(np.abs(phi - controller.phi0)) > 0  # the estimates moved


def test_non_finite_input_is_a_negative_code_and_leaves_the_state(robots, compiled):
    """A NaN or infinite input returns -1, computes nothing and leaves the state as it was."""
    robot = robots["two_link"]
    _, law = compiled(robot, "adaptive", velocity="difference", delay=2)
    q, v, q_des, v_des, a_des = _sequence(robot, 3, 1)
    clean, hit = law.new_state(), law.new_state()
    for bad in (np.nan, np.inf, -np.inf):
        for which in range(6):
            arrays = [q[0].copy(), v[0].copy(), q_des[0].copy(), v_des[0].copy(), a_des[0].copy()]
            t = 0.0
            if which == 5:
                t = bad
            else:
                arrays[which][0] = bad
            tau = np.full(robot.nv, 7.0)
            assert law.step_code(hit, t, *arrays, tau) == -1
            np.testing.assert_array_equal(tau, 7.0)
    assert bytes(hit) == bytes(clean)
    for k in range(3):
        np.testing.assert_array_equal(
            law.step(hit, k * 1e-3, q[k], v[k], q_des[k], v_des[k], a_des[k]),
            law.step(clean, k * 1e-3, q[k], v[k], q_des[k], v_des[k], a_des[k]),
        )


@pytest.mark.parametrize("kind", KINDS)
def test_compiles_with_the_strict_flags_and_only_libm(robots, gains, tmp_path, kind):
    """ctc_law.c compiles with -std=c99 -Wall -Wextra -Werror -pedantic; it calls nothing but libm, writes no global."""
    robot = robots["mixed"]
    from ctc.controller import make_controller

    controller = make_controller(kind, robot, gains(robot))
    law = law_of_controller(controller, period=1e-3, velocity="difference", filter_gain=0.5, delay=2)
    write_export(law, tmp_path)
    obj = tmp_path / "ctc_law.o"
    subprocess.run([c_compiler(), *STRICT_FLAGS, "-O2", "-c", str(tmp_path / "ctc_law.c"), "-o", str(obj)],
                   check=True, capture_output=True)  # fmt: skip
    symbols = subprocess.run(["nm", str(obj)], check=True, capture_output=True, text=True).stdout.split("\n")
    undefined = {line.split()[-1] for line in symbols if line.strip().startswith("U ")}
    libm = {"atan2", "cos", "sin", "sincos", "tanh", "sqrt", "exp"}  # sincos: gcc joins cos and sin (libm)
    assert undefined <= libm, undefined - libm  # no malloc, no printf, no other library
    kinds = {line.split()[-2] for line in symbols if len(line.split()) == 3}
    assert not kinds & set("BbDdGgSsCV"), kinds  # no writable data: no global mutable state
    exported = {line.split()[-1] for line in symbols if len(line.split()) == 3 and line.split()[-2] == "T"}
    assert exported == {"ctc_law_state_size", "ctc_law_init", "ctc_law_step", "ctc_law_torque", "ctc_law_estimates"}


def test_the_strict_flags_are_enforced(tmp_path):
    """The compile check can fail: a warning in ctc_law.c is an error under the strict flags."""
    from ctc.exceptions import KernelUnavailable

    (tmp_path / "ctc_law.h").write_text("#define CTC_LAW_NQ 1\n")
    (tmp_path / "ctc_law.c").write_text("int f(void) { int unused; return 0; }\n")
    with pytest.raises(KernelUnavailable, match="does not compile"):
        compile_export(tmp_path)


def test_states_in_threads_are_independent(robots, compiled):
    """Four threads stepping their own states at once get what one thread gets alone (thread-safe, reentrant)."""
    robot = robots["ur5"]
    _, law = compiled(robot, "adaptive", velocity="difference", delay=1)
    q, v, q_des, v_des, a_des = _sequence(robot, 200, 17)

    def run(out: list) -> None:
        state = law.new_state()
        out.extend(law.step(state, k * 1e-3, q[k], v[k], q_des[k], v_des[k], a_des[k]) for k in range(200))

    alone: list = []
    run(alone)
    results: list[list] = [[] for _ in range(4)]
    threads = [threading.Thread(target=run, args=(r,)) for r in results]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        np.testing.assert_array_equal(np.array(r), np.array(alone))


def test_user_controllers_and_unknown_kinds_are_refused(robots):
    """A controller that is not a built-in law, or an unknown kind, is refused with the kinds that are exported."""
    from ctc.controller import ComputedTorque
    from ctc.exceptions import InvalidConfig
    from ctc.gains import Gains

    class Mine(ComputedTorque):
        pass

    robot = robots["two_link"]
    with pytest.raises(InvalidConfig, match="not a built-in law"):
        law_of_controller(Mine(robot, Gains.from_values(40.0, 12.6, 2)), period=1e-3)
    from ctc.export.law import check_kind

    assert check_kind("task_space") == "task_space"  # exported since issue 26's last kind
    with pytest.raises(InvalidConfig, match=r"unknown controller 'nonsense'.*task_space"):
        check_kind("nonsense")


def test_a_model_with_mimic_joints_is_refused_by_joint():
    """The Panda with its mimic finger joint is refused in one message naming the joint (the C writer refuses it)."""
    from ctc.controller import make_controller
    from ctc.exceptions import InvalidConfig
    from ctc.gains import Gains
    from ctc.robot import load_robot

    robot = load_robot("panda")
    with pytest.raises(InvalidConfig, match=r"panda_finger_joint2.*mimic"):
        law_of_controller(make_controller("ctc", robot, Gains.from_values(40.0, 12.6, robot.nv)), period=1e-3)
