"""Sec. 2 property checks: they pass on real robots and random chains, and each fails on dynamics built to break it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from strategies import random_chain_urdf

from ctc.checks.dynamics import dynamic_parameters, pinocchio_dynamics
from ctc.checks.energy_balance import probe_torque, simulate_energy
from ctc.checks.properties import inertia_rows, mass_derivative, property_rows, sample_states
from ctc.robot import Robot, load_robot
from ctc.two_link import closed_form
from ctc.two_link.params import TABLE1

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


@pytest.fixture(scope="module")
def panda() -> Robot:
    return load_robot("panda", lock=FINGERS)


@pytest.fixture(scope="module")
def pendulum_continuous() -> Robot:
    return load_robot("double_pendulum_continuous")


def _rows(robot: Robot, samples: int = 100, dyn=None) -> dict:
    return {(r.section, r.name): r for r in property_rows(robot, samples=samples, seed=1, dyn=dyn)}


def _failed(rows: dict) -> set[str]:
    return {section for (section, _), r in rows.items() if not r.passed}


def _failed_names(rows: dict) -> set[str]:
    return {name for (_, name), r in rows.items() if not r.passed}


@pytest.mark.parametrize("name, lock", [("two_link", []), ("panda", FINGERS), ("ur5", []), ("kinova", [])])
def test_every_property_holds_on_real_robots(name, lock):
    """Every Sec. 2 row passes on the paper arm, the Panda (fingers locked), the UR5 and the Kinova (nq ≠ nv)."""
    rows = _rows(load_robot(name, lock=lock))
    assert not _failed(rows), [r for r in rows.values() if not r.passed]
    assert {s for s, _ in rows} == {"2.1", "2.2", "2.3", "2.5", "1.a", "eq. 1", "energy"}


def test_every_property_holds_with_continuous_joints(pendulum_continuous):
    """The continuous double pendulum (nq = 4, nv = 2, zero limits) passes every row."""
    assert (pendulum_continuous.nq, pendulum_continuous.nv) == (4, 2)
    assert not _failed(_rows(pendulum_continuous, samples=200))


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(urdf=random_chain_urdf(joint_types=("revolute", "continuous")))
def test_every_property_holds_on_random_chains(urdf, tmp_path_factory):
    """Random serial chains of 1–7 joints with valid inertias pass every row."""
    path = tmp_path_factory.mktemp("chain") / "chain.urdf"
    path.write_text(urdf)
    rows = _rows(load_robot(path), samples=25)
    assert not _failed(rows), [r for r in rows.values() if not r.passed]


def test_samples_stay_inside_the_joint_limits(panda, pendulum_continuous):
    """Sampled q lie within the Panda's limits; continuous joints get unit (cos, sin) pairs all around the circle."""
    s = sample_states(panda, 500, seed=3)
    lower, upper = panda.position_limits()
    assert np.all(s.q >= lower) and np.all(s.q <= upper)
    assert np.all(np.abs(s.v) <= panda.velocity_limits())
    c = sample_states(pendulum_continuous, 500, seed=3).q.reshape(500, 2, 2)
    assert np.allclose(np.linalg.norm(c, axis=2), 1.0, atol=1e-12)
    angles = np.arctan2(c[:, :, 1], c[:, :, 0])
    assert angles.min() < -2.5 and angles.max() > 2.5


def test_two_link_figures_match_the_closed_form(two_link):
    """μ1, μ2, c_B and g_B of the paper arm equal the closed form's M, C, G evaluated at the same samples."""
    s = sample_states(two_link, 300, seed=0)
    rows = _rows_on(two_link, s)
    eig = np.linalg.eigvalsh(closed_form.mass_matrix(s.q, TABLE1))
    c = closed_form.coriolis_matrix(s.q, s.v, TABLE1)
    g = closed_form.gravity_vector(s.q, TABLE1, 9.8)
    assert rows["M(q) positive definite: μ1 = min λ_min"].value == pytest.approx(eig[:, 0].min(), rel=1e-9)
    assert rows["M(q) bounded: μ2 = max λ_max"].value == pytest.approx(eig[:, -1].max(), rel=1e-9)
    c_b = np.max(np.linalg.norm(c, ord=2, axis=(1, 2)) / np.linalg.norm(s.v, axis=1))
    assert rows["C bounded: c_B = max ‖C‖/‖q̇‖"].value == pytest.approx(c_b, rel=1e-9)
    assert rows["G bounded: g_B = max ‖G(q)‖"].value == pytest.approx(np.linalg.norm(g, axis=1).max(), rel=1e-9)


def _rows_on(robot, s, dyn=None):
    from ctc.checks import properties as p

    dyn = dyn or pinocchio_dynamics(robot.model)
    rows = [*p.mass_matrix_rows(dyn, s), *p.coriolis_rows(dyn, s), *p.gravity_rows(dyn, s)]
    return {r.name: r for r in rows}


def test_mass_derivative_matches_the_closed_form(two_link, rng):
    """Ṁ by central differences equals d/dt of the closed-form M: Ṁ11 = −2 m2 l1 lc2 sin q2 q̇2, Ṁ12 = half, Ṁ22 = 0."""
    dyn = pinocchio_dynamics(two_link.model)
    k = TABLE1.m2 * TABLE1.l1 * TABLE1.lc2
    for _ in range(20):
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)
        d = -k * np.sin(q[1]) * v[1]
        assert np.allclose(mass_derivative(dyn, q, v), [[2 * d, d], [d, 0.0]], atol=1e-9)


def test_dynamic_parameters_follow_pinocchio_order(two_link):
    """Φ of link 1 is [m1, m1·c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about joint 1 (Table 1, COM at z = −lc1)."""
    p, phi = TABLE1, dynamic_parameters(two_link.model)
    assert phi.shape == (22,)
    about_joint = p.I1 + p.m1 * p.lc1**2
    expected = [p.m1, 0, 0, -p.m1 * p.lc1, about_joint, 0, about_joint, 0, 0, p.I1 / 10]
    assert np.allclose(phi[:10], expected, atol=1e-12)
    assert np.allclose(phi[20:], 0.0)


def test_energy_run_moves_and_balances(panda):
    """The RK4 run covers the whole second, the energy changes by many joules, and ΔE tracks ∫ q̇ᵀτ dt to 1e-9."""
    dyn = pinocchio_dynamics(panda.model)
    run = simulate_energy(dyn, panda.q_ref, np.zeros(panda.nv), probe_torque(dyn, panda.q_ref), duration=1.0)
    assert run.t[-1] == pytest.approx(1.0) and len(run.t) == 1001
    assert np.ptp(run.energy) > 0.05 and run.abs_work[-1] > 0.05
    assert run.balance_error() < 1e-9


# --- each check fails on dynamics built to break it ------------------------------------------------------------


def _with_rotational_inertia(model: pin.Model, body: int, inertia: np.ndarray) -> pin.Model:
    """A copy of ``model`` whose body ``body`` has this inertia about its COM (pin.Inertia() would refuse it)."""
    model = model.copy()
    changed = model.inertias[body].copy()
    changed.inertia = inertia
    model.inertias[body] = changed
    return model


def test_indefinite_inertia_fails_positive_definiteness(two_link):
    """A link inertia made indefinite in memory (no loader) fails 2.1 PD and the inertia row, not symmetry."""
    model = _with_rotational_inertia(two_link.model, 2, -np.diag([1.0, 1.0, 0.1]))
    rows = _rows(dataclasses.replace(two_link, model=model))
    failed = _failed_names(rows)
    assert "M(q) positive definite: μ1 = min λ_min" in failed
    assert "link inertias physically valid" in failed
    assert "M(q) symmetric" not in failed


def test_indefinite_inertia_fails_on_the_panda(panda):
    """The same on the Panda: a wrist inertia with a negative moment makes μ1 < 0."""
    model = _with_rotational_inertia(panda.model, 7, np.diag([-0.5, 0.01, 0.01]))
    rows = _rows(dataclasses.replace(panda, model=model), samples=50)
    assert rows[("2.1", "M(q) positive definite: μ1 = min λ_min")].value < 0
    assert {"M(q) positive definite: μ1 = min λ_min", "link inertias physically valid"} <= _failed_names(rows)


def test_triangle_inequality_violation_fails_the_inertia_row(two_link):
    """Positive moments that violate e1 + e2 ≥ e3 (no real body) fail the inertia row."""
    model = _with_rotational_inertia(two_link.model, 1, np.diag([1.0, 0.1, 0.1]))
    rows = inertia_rows(model)
    assert not rows[0].passed and rows[0].value == pytest.approx(0.1 + 0.1 - 1.0)


def test_asymmetric_mass_matrix_fails_symmetry(two_link):
    """An M with an extra 1e-3 in one off-diagonal entry fails the symmetry row."""
    dyn = pinocchio_dynamics(two_link.model)
    broken = dataclasses.replace(dyn, mass=lambda q: dyn.mass(q) + np.array([[0.0, 1e-3], [0.0, 0.0]]))
    assert "M(q) symmetric" in _failed_names(_rows(two_link, dyn=broken))


def test_coriolis_not_linear_in_velocity_fails(two_link):
    """C(q, v) + ‖v‖² I is not linear in v: the 2.2 linearity row fails."""
    dyn = pinocchio_dynamics(two_link.model)
    broken = dataclasses.replace(dyn, coriolis=lambda q, v: dyn.coriolis(q, v) + (v @ v) * np.eye(2))
    assert "C(q, σq̇) = σ C(q, q̇) (C q̇ quadratic)" in _failed_names(_rows(two_link, dyn=broken))


def test_coriolis_with_a_symmetric_error_fails_skew_symmetry(two_link):
    """C + diag(v) (still linear in v) breaks Ṁ − 2C skew-symmetry and the RNEA split, not linearity."""
    dyn = pinocchio_dynamics(two_link.model)
    broken = dataclasses.replace(dyn, coriolis=lambda q, v: dyn.coriolis(q, v) + 0.05 * np.diag(v))
    failed = _failed_names(_rows(two_link, dyn=broken))
    assert {"Ṁ − 2C skew-symmetric", "RNEA = M q̈ + C q̇ + G"} <= failed
    assert "C(q, σq̇) = σ C(q, q̇) (C q̇ quadratic)" not in failed


def test_transposed_coriolis_passes_skew_but_fails_the_split(two_link):
    """Cᵀ keeps Ṁ − 2Cᵀ skew (Ṁ = C + Cᵀ) but Cᵀ q̇ ≠ C q̇: only the RNEA split catches it."""
    dyn = pinocchio_dynamics(two_link.model)
    broken = dataclasses.replace(dyn, coriolis=lambda q, v: dyn.coriolis(q, v).T)
    failed = _failed_names(_rows(two_link, dyn=broken))
    assert "RNEA = M q̈ + C q̇ + G" in failed
    assert "Ṁ − 2C skew-symmetric" not in failed


def test_wrong_gravity_fails_the_potential_gradient(panda):
    """G scaled by 1.01 no longer equals ∂U/∂q (and breaks the RNEA split)."""
    dyn = pinocchio_dynamics(panda.model)
    broken = dataclasses.replace(dyn, gravity=lambda q: 1.01 * dyn.gravity(q))
    assert {"G(q) = ∂U/∂q", "RNEA = M q̈ + C q̇ + G"} <= _failed_names(_rows(panda, samples=50, dyn=broken))


def test_non_finite_gravity_fails_the_bound(two_link):
    """A G that returns NaN cannot give a bound g_B: the estimate row fails."""
    dyn = pinocchio_dynamics(two_link.model)
    broken = dataclasses.replace(dyn, gravity=lambda q: np.full(2, np.nan))
    assert "G bounded: g_B = max ‖G(q)‖" in _failed_names(_rows(two_link, dyn=broken))


def test_wrong_parameter_vector_fails_the_regressor(panda):
    """Φ with one link mass 1 % off (or the URDF's Ixy/Iyy order) fails τ = Y Φ."""
    dyn = pinocchio_dynamics(panda.model)
    phi = dyn.parameters.copy()
    phi[30] *= 1.01  # mass of body 4
    rows = _rows(panda, samples=50, dyn=dataclasses.replace(dyn, parameters=phi))
    assert _failed_names(rows) == {"Y(q, q̇, q̈) Φ = RNEA"}
    urdf_order = dyn.parameters.copy()
    for b in range(panda.model.njoints - 1):
        urdf_order[10 * b + 5], urdf_order[10 * b + 6] = dyn.parameters[10 * b + 6], dyn.parameters[10 * b + 5]
    assert "Y(q, q̇, q̈) Φ = RNEA" in _failed_names(_rows(panda, 50, dataclasses.replace(dyn, parameters=urdf_order)))


def test_wrong_forward_dynamics_fails_inversion_and_energy(two_link):
    """An ABA 0.1 % off no longer inverts RNEA, and the simulated energy no longer balances the work."""
    dyn = pinocchio_dynamics(two_link.model)
    broken = dataclasses.replace(dyn, forward=lambda q, v, tau: 1.001 * dyn.forward(q, v, tau))
    failed = _failed_names(_rows(two_link, dyn=broken))
    assert {"ABA(q, q̇, RNEA(q, q̇, q̈)) = q̈", "ΔE = ∫ q̇ᵀτ dt along a motion"} <= failed


def test_wrong_kinetic_energy_fails_the_balance(pendulum_continuous):
    """A kinetic energy 1 % too large breaks the energy balance of the continuous pendulum."""
    dyn = pinocchio_dynamics(pendulum_continuous.model)
    broken = dataclasses.replace(dyn, kinetic=lambda q, v: 1.01 * dyn.kinetic(q, v))
    assert _failed_names(_rows(pendulum_continuous, samples=20, dyn=broken)) == {"ΔE = ∫ q̇ᵀτ dt along a motion"}
