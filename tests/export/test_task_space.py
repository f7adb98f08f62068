"""The exported task-space law: ctc_law_task_torque / ctc_law_task_step equal TaskSpace.task_torque, in C99."""

from __future__ import annotations

import ctypes
import subprocess

import numpy as np
import pinocchio as pin
import pytest

from ctc.controller.task_space import TaskSpace
from ctc.export import (
    STRICT_FLAGS,
    LawStepError,
    compile_export,
    law_of_controller,
    write_export,
    x_des_vector,
)
from ctc.export.build import c_compiler
from ctc.gains import Gains
from ctc.regressor import random_states

RTOL = 1e-12
STATES = 1000
#: The damping threshold ε of the tests' laws [m]: damped on a good part of the workspace (module note below).
EPS = 0.1
#: (robot, task, axes, frame): a position and a pose task on each test robot. The mixed tree's tool hangs on 4
#: joints (ja, jc, jd, je; jb is on another branch): its pose task takes 4 axes.
CASES = {
    "two_link-position": ("two_link", "position", ("x", "z"), None),
    "two_link-pose": ("two_link", "pose", ("x", "ry"), None),
    "ur5-position": ("ur5", "position", None, None),
    "ur5-pose": ("ur5", "pose", None, None),
    "mixed-position": ("mixed", "position", None, "tool"),
    "mixed-pose": ("mixed", "pose", ("y", "z", "ry", "rz"), "tool"),
}
POSE_CASES = [k for k in CASES if k.endswith("pose")]

# A note on ε. Where the damping is active, J_S J_Sᵀ + λ²I has its least eigenvalue at ε², so its condition
# number is ‖J_S‖²/ε²: two correct computations (Pinocchio + LAPACK, and this C) differ by about that times
# 1e-16. With ctc's default ε = 1e-3 that is 1e-10 near a singularity (measured: up to 5e-10 on the UR5),
# with ε = 0.1 below 1e-13. The tests check the damped branch at ε = 0.1, the default ε away from it.


def _controller(robot, task, axes, frame, threshold):
    m = len(axes) if axes is not None else (3 if task == "position" else 6)
    wn = np.linspace(5.0, 8.0, m)
    posture = Gains.from_values(list(np.linspace(9.0, 16.0, robot.nv)), list(np.linspace(6.0, 8.0, robot.nv)), robot.nv)
    return TaskSpace(robot, Gains.from_values(list(wn * wn), list(1.8 * wn), m), task=task, axes=axes, frame=frame,
                     posture_gains=posture, singular_threshold=threshold)  # fmt: skip


@pytest.fixture(scope="module")
def task_law(robots, tmp_path_factory):
    """A function (case, threshold=EPS, **law options) -> (controller, compiled law), each built once."""
    cache: dict = {}

    def make(case: str, threshold: float = EPS, compensation: str | None = None, **options):
        key = (case, threshold, compensation, tuple(sorted(options.items())))
        if key not in cache:
            name, task, axes, frame = CASES[case]
            robot = robots[name]
            controller = _controller(robot, task, axes, frame, threshold)
            if compensation is not None:
                controller = TaskSpace(
                    robot, controller.gains, task=task, axes=axes, frame=frame, posture_gains=controller.posture_gains,
                    singular_threshold=threshold, friction_compensation=compensation,
                )  # fmt: skip
            period = float(options.pop("period", 1e-3))
            folder = tmp_path_factory.mktemp(f"task-{case}")
            write_export(law_of_controller(controller, period=period, **options), folder)
            cache[key] = (controller, compile_export(folder, folder / "libctc_law.so"))
        return cache[key]

    return make


def _sigma_min(controller: TaskSpace, q: np.ndarray) -> float:
    """σ_min(J_S) by Pinocchio's Jacobian and numpy's SVD (independent of the law's Jacobi)."""
    model = controller.robot.model
    jac = pin.computeFrameJacobian(model, model.createData(), q, controller.frame_id, pin.LOCAL_WORLD_ALIGNED)
    return float(np.linalg.svd(jac[list(controller.rows)], compute_uv=False)[-1])


def _targets(controller: TaskSpace, q: np.ndarray, rng: np.random.Generator, angles: np.ndarray | None = None):
    """Per state a frame target near the frame: p + 5 cm noise, R_des = exp3(θ u) R, random ν, ν̇."""
    out = []
    for k, qk in enumerate(q):
        pose = controller.frame_pose(qk)
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        theta = rng.uniform(0.0, np.pi) if angles is None else angles[k]
        rot = pin.exp3(theta * axis) @ pose.rot
        out.append((pose.p + 0.05 * rng.standard_normal(3), rot, rng.standard_normal(6), rng.standard_normal(6)))
    return out


def _states(robot, n: int, seed: int):
    rng = np.random.default_rng(seed)
    q, v, _ = random_states(robot, n, rng)
    q_des, v_des, a_des = random_states(robot, n, rng)
    return rng, q, 2.0 * v, q_des, v_des, a_des


def _worst(controller, law, q, v, q_des, v_des, a_des, targets) -> float:
    """The max over states of ‖τ_C − τ_Python‖∞ / ‖τ_Python‖∞."""
    worst = 0.0
    for k in range(len(q)):
        expected = controller.task_torque(q[k], v[k], q_des[k], v_des[k], a_des[k], targets[k])
        got = law.task_torque(q[k], v[k], q_des[k], v_des[k], a_des[k], x_des_vector(*targets[k]))
        worst = max(worst, float(np.max(np.abs(got - expected)) / np.max(np.abs(expected))))
    return worst


@pytest.mark.parametrize("case", list(CASES))
def test_task_torque_equals_the_controller_at_1000_random_states(robots, task_law, case):
    """ctc_law_task_torque equals TaskSpace.task_torque at 1000 random states to 1e-12, damped states included."""
    controller, law = task_law(case)
    rng, q, v, q_des, v_des, a_des = _states(controller.robot, STATES, 7)
    sigma = np.array([_sigma_min(controller, qk) for qk in q])
    assert np.count_nonzero(sigma < EPS) >= 20  # the damped pseudo-inverse is exercised
    assert _worst(controller, law, q, v, q_des, v_des, a_des, _targets(controller, q, rng)) <= RTOL


@pytest.mark.parametrize("case", list(CASES))
def test_at_the_default_threshold_away_from_singularities(robots, task_law, case):
    """With the default ε = 1e-3, at 1000 random states with σ_min(J_S) >= 0.05, the C equals Python to 1e-12."""
    controller, law = task_law(case, threshold=1e-3)
    rng, q, v, q_des, v_des, a_des = _states(controller.robot, 3 * STATES, 8)
    keep = np.flatnonzero([_sigma_min(controller, qk) >= 0.05 for qk in q])[:STATES]
    assert len(keep) == STATES
    q, v, q_des, v_des, a_des = (x[keep] for x in (q, v, q_des, v_des, a_des))
    assert _worst(controller, law, q, v, q_des, v_des, a_des, _targets(controller, q, rng)) <= RTOL


def _near_singular(case: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """Configurations within 1e-6 to 1e-2 rad of a singularity: the arm stretched (q2 = 0), the UR5's elbow or wrist.

    The UR5's elbow straight (q3 = 0) or its wrist's singularity (q5 = 0), half each.
    """
    offsets = rng.choice([-1.0, 1.0], n) * np.logspace(-6, -2, n)
    if case.startswith("two_link"):
        return np.column_stack([rng.uniform(-np.pi, np.pi, n), offsets])
    q = rng.uniform(-np.pi, np.pi, (n, 6))
    q[:, 2] = offsets
    if case.endswith("pose"):
        q[: n // 2, 2] = rng.uniform(-np.pi, np.pi, n // 2)
        q[: n // 2, 4] = offsets[: n // 2]
    return q


@pytest.mark.parametrize("case", ["two_link-position", "ur5-pose"])
def test_near_a_singularity_the_damped_law_is_equal(robots, task_law, case):
    """Within 1e-6..1e-2 rad of a singularity (σ_min < ε: damping active) the C equals Python to 1e-12."""
    controller, law = task_law(case)
    robot = controller.robot
    rng = np.random.default_rng(21)
    q = _near_singular(case, 200, rng)
    sigma = np.array([_sigma_min(controller, qk) for qk in q])
    assert np.all(sigma < EPS) and np.min(sigma) < 1e-5
    v = rng.standard_normal((200, robot.nv))
    q_des, v_des, a_des = random_states(robot, 200, rng)
    assert _worst(controller, law, q, v, q_des, v_des, a_des, _targets(controller, q, rng)) <= RTOL


@pytest.mark.parametrize("case", POSE_CASES)
def test_rotation_errors_near_pi_and_near_zero(robots, task_law, case):
    """Rotation errors π − 1e-8 .. π − 0.1 and 1e-12 .. 1e-2 rad: log3's branches near π and 0 agree to 1e-12."""
    controller, law = task_law(case)
    rng, q, v, q_des, v_des, a_des = _states(controller.robot, 400, 9)
    near_pi = np.pi - np.logspace(-8, -1, 200)  # cos θ < −1 + ε^(1/3) (pinocchio's singular branch) below 3.5e-3
    near_zero = np.logspace(-12, -2, 200)
    targets = _targets(controller, q, rng, np.concatenate([near_pi, near_zero]))
    assert _worst(controller, law, q, v, q_des, v_des, a_des, targets) <= RTOL


HARNESS = """#include "ctc_law.c"
void test_frame(const double *q, const double *v, double *p, double *R, double *nu, double *acc, double *J) {
  law_frame(q, v, p, R, nu, acc, J);
}
void test_log3(const double *M, double *out) { law_log3(M, out); }
double test_smallest_eigenvalue(const double *A) { return law_smallest_eigenvalue(A); }
"""


@pytest.fixture(scope="module")
def harness(robots, tmp_path_factory):
    """The static functions of a pose export (per case), reached through a file that includes ctc_law.c."""
    built: dict = {}

    def make(case: str):
        if case not in built:
            name, task, axes, frame = CASES[case]
            controller = _controller(robots[name], task, axes, frame, EPS)
            folder = tmp_path_factory.mktemp(f"harness-{case}")
            write_export(law_of_controller(controller, period=1e-3), folder)
            (folder / "harness.c").write_text(HARNESS)
            lib = folder / "harness.so"
            subprocess.run([c_compiler(), "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-I",
                            str(folder), str(folder / "harness.c"), "-o", str(lib), "-lm"], check=True)  # fmt: skip
            cdll = ctypes.CDLL(str(lib))
            cdll.test_smallest_eigenvalue.restype = ctypes.c_double
            built[case] = (controller, cdll)
        return built[case]

    return make


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


@pytest.mark.parametrize("case", POSE_CASES)
def test_frame_kinematics_equal_pinocchios(robots, harness, case):
    """law_frame: placement, ν, classical acceleration at q̈ = 0 and the LWA Jacobian equal Pinocchio's to 1e-13."""
    controller, lib = harness(case)
    model = controller.robot.model
    data = model.createData()
    _, q, v, *_ = _states(controller.robot, 200, 3)
    fid, lwa = controller.frame_id, pin.LOCAL_WORLD_ALIGNED
    for qk, vk in zip(q, v, strict=True):
        pin.computeJointJacobians(model, data, qk)
        pin.forwardKinematics(model, data, qk, vk, np.zeros(model.nv))
        oMf = pin.updateFramePlacement(model, data, fid)
        p, rot, nu, acc, jac = np.zeros(3), np.zeros(9), np.zeros(6), np.zeros(6), np.zeros(6 * model.nv)
        lib.test_frame(_ptr(np.ascontiguousarray(qk)), _ptr(np.ascontiguousarray(vk)), _ptr(p), _ptr(rot), _ptr(nu),
                       _ptr(acc), _ptr(jac))  # fmt: skip
        np.testing.assert_allclose(p, oMf.translation, rtol=0, atol=1e-14)
        np.testing.assert_allclose(rot.reshape(3, 3), oMf.rotation, rtol=0, atol=1e-14)
        np.testing.assert_allclose(jac.reshape(6, -1), pin.getFrameJacobian(model, data, fid, lwa), rtol=0, atol=1e-14)
        np.testing.assert_allclose(nu, pin.getFrameVelocity(model, data, fid, lwa).vector, rtol=0, atol=1e-13)
        expected = pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector
        np.testing.assert_allclose(acc, expected, rtol=0, atol=1e-13 * max(1.0, float(np.max(np.abs(expected)))))


def test_log3_equals_pinocchios_on_every_branch(harness):
    """law_log3 equals pin.log3 to 1e-15 from θ = 0 to π (its expansions near 0 and π included), off-rotations too."""
    _, lib = harness("ur5-pose")
    rng = np.random.default_rng(5)
    angles = np.concatenate([[0.0, np.pi], np.logspace(-14, 0, 300), np.pi - np.logspace(-12, 0, 300),
                             rng.uniform(0, np.pi, 300)])  # fmt: skip
    branches = set()
    prec = np.finfo(float).eps ** (1 / 3)
    for theta in angles:
        axis = rng.standard_normal(3)
        rot = pin.exp3(theta / np.linalg.norm(axis) * axis) @ (np.eye(3) + 1e-13 * rng.standard_normal((3, 3)))
        out = np.zeros(3)
        lib.test_log3(_ptr(np.ascontiguousarray(rot)), _ptr(out))
        np.testing.assert_allclose(out, pin.log3(rot), rtol=0, atol=1e-15)
        tr = np.trace(rot)
        branches.add("pi" if (tr - 1) / 2 < -1 + prec else "zero" if tr > 3 - prec else "acos")
    assert branches == {"pi", "zero", "acos"}


def test_smallest_eigenvalue_by_jacobi_equals_lapacks(harness):
    """law_smallest_eigenvalue (cyclic Jacobi) equals numpy's eigvalsh to 1e-15 of ‖A‖ on random and singular A."""
    _, lib = harness("ur5-pose")
    rng = np.random.default_rng(6)
    for k in range(300):
        jac = rng.standard_normal((6, 6))
        if k % 3 == 0:
            jac[:, 0] = jac[:, 1] * (1 + 10.0 ** -rng.uniform(3, 12))  # near rank 5
        a = np.ascontiguousarray(jac @ jac.T)
        got = lib.test_smallest_eigenvalue(_ptr(a))
        assert abs(got - np.linalg.eigvalsh(a)[0]) <= 1e-15 * np.linalg.norm(a, 2)


def test_the_comparison_can_fail(robots, task_law):
    """The equality test can fail: the C of another threshold ε differs from the controller near a singularity."""
    controller, _ = task_law("ur5-pose")
    other_case = task_law("ur5-pose", threshold=1e-3)[1]  # the same law but ε
    rng = np.random.default_rng(4)
    q = _near_singular("ur5-pose", 10, rng)  # where ε matters
    v = rng.standard_normal((10, 6))
    q_des, v_des, a_des = random_states(controller.robot, 10, rng)
    assert _worst(controller, other_case, q, v, q_des, v_des, a_des, _targets(controller, q, rng)) > 1e-6


def test_joint_space_calls_need_the_target(robots, task_law):
    """ctc_law_torque and ctc_law_step of a task-space export return -3 (CTC_LAW_ERROR_NEEDS_TARGET)."""
    _, law = task_law("two_link-position")
    q, v = np.array([0.4, 0.8]), np.zeros(2)
    with pytest.raises(LawStepError) as torque:
        law.torque(q, v, q, v, v)
    with pytest.raises(LawStepError) as step:
        law.step(law.new_state(), 0.0, q, v, q, v, v)
    assert torque.value.code == step.value.code == -3
    assert law.task_axes == 2


def test_a_non_finite_target_is_refused_and_leaves_the_state(robots, task_law):
    """A NaN or infinite x_des entry returns -1 from both task functions, writes nothing and leaves the state."""
    controller, law = task_law("ur5-pose", velocity="difference", delay=2)
    rng, q, v, q_des, v_des, a_des = _states(controller.robot, 3, 2)
    x = x_des_vector(*_targets(controller, q[:1], rng)[0])
    state, clean = law.new_state(), law.new_state()
    fn = law.library
    dbl = ctypes.POINTER(ctypes.c_double)
    for bad in (np.nan, np.inf):
        for i in (0, 5, 13, 23):
            xb = x.copy()
            xb[i] = bad
            tau = np.full(6, 7.0)
            arrays = [np.ascontiguousarray(a) for a in (q[0], v[0], q_des[0], v_des[0], a_des[0], xb, tau)]
            assert fn.ctc_law_task_step(ctypes.addressof(state), 0.0, *(a.ctypes.data_as(dbl) for a in arrays)) == -1
            assert fn.ctc_law_task_torque(*(a.ctypes.data_as(dbl) for a in arrays)) == -1
            np.testing.assert_array_equal(tau, 7.0)
    assert bytes(state) == bytes(clean)


def test_task_step_estimates_the_velocity_and_delays_the_command(robots, task_law):
    """ctc_law_task_step: the filtered difference of q as velocity, the command d periods late (as the loop does)."""
    period, alpha, delay = 2e-3, 0.4, 2
    controller, law = task_law("mixed-pose", velocity="difference", filter_gain=alpha, delay=delay, period=period)
    robot = controller.robot
    rng = np.random.default_rng(12)
    q = [random_states(robot, 1, rng)[0][0]]
    for _ in range(11):
        q.append(pin.integrate(robot.model, q[-1], 1e-3 * rng.standard_normal(robot.nv)))
    v = rng.standard_normal((12, robot.nv))
    q_des, v_des, a_des = random_states(robot, 12, rng)
    targets = _targets(controller, np.array(q), rng)
    state, est, commands, got = law.new_state(), v[0], [], []
    for k in range(12):
        if k:
            est = est + alpha * (pin.difference(robot.model, q[k - 1], q[k]) / period - est)
        commands.append(controller.task_torque(q[k], est, q_des[k], v_des[k], a_des[k], targets[k]))
        got.append(law.task_step(state, period * k, q[k], v[k], q_des[k], v_des[k], a_des[k],
                                 x_des_vector(*targets[k])))  # fmt: skip
    expected = np.array(commands)[np.maximum(np.arange(12) - delay, 0)]
    assert np.max(np.abs(np.array(got) - expected)) <= RTOL * np.max(np.abs(expected))


@pytest.mark.parametrize("compensation", ["model", "desired"])
def test_friction_compensation_of_the_task_law(robots, task_law, compensation):
    """The mixed tree's URDF friction, compensated at v or at the posture's v_des, is exported as the controller's."""
    controller, law = task_law("mixed-position", compensation=compensation)
    assert not controller.friction.is_zero
    rng, q, v, q_des, v_des, a_des = _states(controller.robot, 300, 15)
    v[:, 0] = np.linspace(-2e-3, 2e-3, 300)  # through the dry friction's tanh
    assert _worst(controller, law, q, v, q_des, v_des, a_des, _targets(controller, q, rng)) <= RTOL


def test_compiles_with_the_strict_flags_libm_only_no_globals(robots, tmp_path):
    """A task export compiles under -std=c99 -Wall -Wextra -Werror -pedantic, calls only libm, writes no global."""
    name, task, axes, frame = CASES["mixed-pose"]
    controller = _controller(robots[name], task, axes, frame, EPS)
    write_export(law_of_controller(controller, period=1e-3, velocity="difference", filter_gain=0.5, delay=2), tmp_path)
    obj = tmp_path / "ctc_law.o"
    subprocess.run([c_compiler(), *STRICT_FLAGS, "-O2", "-c", str(tmp_path / "ctc_law.c"), "-o", str(obj)],
                   check=True, capture_output=True)  # fmt: skip
    symbols = subprocess.run(["nm", str(obj)], check=True, capture_output=True, text=True).stdout.split("\n")
    undefined = {line.split()[-1] for line in symbols if line.strip().startswith("U ")}
    assert undefined <= {"acos", "atan2", "cos", "sin", "sincos", "sqrt", "fabs", "fma", "tanh"}, undefined
    kinds = {line.split()[-2] for line in symbols if len(line.split()) == 3}
    assert not kinds & set("BbDdGgSsCV"), kinds  # the static const tables are read-only (r)
    exported = {line.split()[-1] for line in symbols if len(line.split()) == 3 and line.split()[-2] == "T"}
    assert exported == {"ctc_law_state_size", "ctc_law_init", "ctc_law_step", "ctc_law_torque", "ctc_law_estimates",
                        "ctc_law_task_torque", "ctc_law_task_step"}  # fmt: skip


def test_the_header_and_readme_state_frame_axes_and_target_layout(robots, tmp_path):
    """ctc_law.h: CTC_LAW_TASK_AXES, the -3 code, the x_des layout; README.md: the law, frame, axes, units, layout."""
    name, task, axes, frame = CASES["mixed-pose"]
    controller = _controller(robots[name], task, axes, frame, EPS)
    write_export(law_of_controller(controller, period=1e-3), tmp_path)
    header = (tmp_path / "ctc_law.h").read_text()
    assert "#define CTC_LAW_TASK_AXES 4 " in header and "#define CTC_LAW_ERROR_NEEDS_TARGET (-3)" in header
    assert "x_des[3..11]  R_des, row-major" in header and "x_des[18..23] nudot_des" in header
    readme = (tmp_path / "README.md").read_text()
    for words in (
        "- frame: `tool`",
        "the axes (CTC_LAW_TASK_AXES = 4): y, z, ry, rz",
        "log3(R_des R^T)",
        "| [12..17] | nu_des = (pdot_des, omega_des) | m/s, rad/s |",
        "eps = 0.1",
        "ctc_law_task_step(s, t, q, v, q_des, v_des, a_des, x_des, tau)",
        "CTC_LAW_ERROR_NEEDS_TARGET",
    ):
        assert words in readme, words  # fmt: skip
