"""Controllers: computed torque's one-pass RNEA equals M y + C q̇ + G; baselines as documented."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ctc.controller import CONTROLLERS, PD, ComputedTorque, PDGravity, is_builtin, make_controller
from ctc.exceptions import InvalidConfig
from ctc.gains import Gains
from ctc.names import CONTROLLER_KINDS, JOINT_SPACE_KINDS
from ctc.two_link import closed_form


def _random_inputs(rng, n=2):
    return (
        rng.uniform(-np.pi, np.pi, n),
        rng.uniform(-6, 6, n),
        rng.uniform(-np.pi, np.pi, n),
        rng.uniform(-6, 6, n),
        rng.uniform(-20, 20, n),
    )


@pytest.fixture
def paper_gains() -> Gains:
    return Gains.from_values([40.0, 40.0], [12.6, 12.6], 2)


def test_rnea_path_equals_explicit_path(two_link, paper_gains, rng):
    """τ = rnea(q, q̇, y) equals CRBA·y + C q̇ + G to 1e-9 at 500 random inputs."""
    ctc = ComputedTorque(two_link, paper_gains)
    for _ in range(500):
        args = _random_inputs(rng)
        assert np.max(np.abs(ctc(*args) - ctc.torque_explicit(*args))) <= 1e-9


def test_computed_torque_matches_the_closed_form_law(two_link, paper_gains, rng):
    """τ equals the paper's eq. (2) with eq. (4), written with the closed-form M, C, G of Sec. 4."""
    ctc = ComputedTorque(two_link, paper_gains)
    for _ in range(200):
        q, v, q_des, v_des, a_des = _random_inputs(rng)
        y = a_des + 12.6 * (v_des - v) + 40.0 * (q_des - q)
        expected = (
            closed_form.mass_matrix(q) @ y + closed_form.coriolis_matrix(q, v) @ v + closed_form.gravity_vector(q)
        )
        assert np.max(np.abs(ctc(q, v, q_des, v_des, a_des) - expected)) <= 1e-9


def test_exact_model_linearises_the_arm(two_link, paper_gains, rng):
    """With the exact model the plant's acceleration ABA(q, q̇, τ) equals y (eq. 3)."""
    ctc = ComputedTorque(two_link, paper_gains)
    data = two_link.data()
    for _ in range(200):
        q, v, q_des, v_des, a_des = _random_inputs(rng)
        y = ctc.outer_loop(q_des - q, v_des - v, a_des)
        assert np.max(np.abs(pin.aba(two_link.model, data, q, v, ctc(q, v, q_des, v_des, a_des)) - y)) <= 1e-9


def test_full_gain_matrices_are_used(two_link, rng):
    """A full symmetric K_p couples the joints in y = q̈_d + K_d ė + K_p e."""
    kp = np.array([[40.0, 5.0], [5.0, 30.0]])
    kd = np.array([[12.0, 1.0], [1.0, 10.0]])
    ctc = ComputedTorque(two_link, Gains.from_values(kp, kd, 2))
    e, e_dot, a_des = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
    assert np.allclose(ctc.outer_loop(e, e_dot, a_des), a_des + kd @ e_dot + kp @ e, atol=1e-14)


def test_pd_baselines_scale_by_the_reference_inertia(two_link, paper_gains, rng):
    """PD: τ = M(q_ref)(K_p e + K_d ė); PD + gravity adds the closed-form G(q)."""
    pd, pdg = PD(two_link, paper_gains), PDGravity(two_link, paper_gains)
    m0 = closed_form.mass_matrix(np.zeros(2))
    for _ in range(100):
        q, v, q_des, v_des, a_des = _random_inputs(rng)
        expected = m0 @ (40.0 * (q_des - q) + 12.6 * (v_des - v))
        assert np.allclose(pd(q, v, q_des, v_des, a_des), expected, atol=1e-9)
        assert np.allclose(pdg(q, v, q_des, v_des, a_des), expected + closed_form.gravity_vector(q), atol=1e-9)


def test_unknown_controller_kind_is_refused(two_link, paper_gains):
    """make_controller names the unknown kind and lists the valid ones."""
    with pytest.raises(InvalidConfig, match="ctc, feedforward, pd, pd_gravity"):
        make_controller("lqr", two_link, paper_gains)


def test_registry_follows_the_table_of_kinds(two_link, paper_gains):
    """CONTROLLERS has one class per kind of CONTROLLER_KINDS, in its order; is_builtin holds for them only."""
    assert tuple(CONTROLLERS) == CONTROLLER_KINDS
    assert all(cls.kind == kind for kind, cls in CONTROLLERS.items())

    class Mine(PD):
        """A user's variant."""

    assert all(is_builtin(make_controller(kind, two_link, paper_gains)) for kind in JOINT_SPACE_KINDS)
    assert is_builtin(make_controller("task_space", two_link, paper_gains, axes=("x", "z")))
    assert not is_builtin(Mine(two_link, paper_gains)) and not is_builtin(object())


def test_builtins_hand_the_kernel_their_law_and_subclasses_none(two_link, paper_gains):
    """kernel_law() is the kind, the controller's own model, its gains and (PD laws) its M_0; None for a subclass."""
    for kind in JOINT_SPACE_KINDS:  # task_space: tests/controller/test_task_space.py
        ctrl = make_controller(kind, two_link, paper_gains)
        law = ctrl.kernel_law()
        assert law is not None and law.kind == kind and law.model is ctrl.robot.model
        assert ctrl.robot.model is not two_link.model  # its own copy: a plant never shares it by accident
        np.testing.assert_array_equal(law.kp, paper_gains.kp)
        np.testing.assert_array_equal(law.kd, paper_gains.kd)
        np.testing.assert_array_equal(law.m0, getattr(ctrl, "m0", np.zeros((2, 2))))

    class Mine(ComputedTorque):
        """A user's variant (its torque could be anything)."""

    assert Mine(two_link, paper_gains).kernel_law() is None
