"""Mimic joints: C, energies and friction of the reduced model are those of the full tree through J.

The reference for every claim is the same robot loaded with independent joints (``mimic=False``),
seen through the mimic relation q_f = m q_l + o, v_f = m v_l (J, (nv_ext, nv)): M = Jᵀ M_f J,
C = Jᵀ C_f J, T and U at the mapped state, friction Jᵀ F_f(J v).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from urdf_text import mimic_pair_arm

from ctc.checks.dynamics import pinocchio_dynamics
from ctc.checks.properties import mass_derivative
from ctc.cli import main
from ctc.mimic import coriolis_matrix, kinetic_energy, mimic_jacobian, potential_energy
from ctc.robot import load_robot

MULTIPLIER, OFFSET = -2.0, 0.3


@pytest.fixture(scope="module")
def arm_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("mimic") / "mimic_arm.urdf"
    path.write_text(mimic_pair_arm(MULTIPLIER, OFFSET))
    return path


@pytest.fixture(scope="module", params=["arm", "panda"])
def pair(request, arm_file):
    """(reduced robot, independent robot, q ↦ q_full) for a revolute mimic with offset and for the Panda's fingers."""
    source = arm_file if request.param == "arm" else "panda"
    reduced, full = load_robot(source), load_robot(source, mimic=False)
    if request.param == "arm":

        def expand(q):
            return np.array([q[0], q[1], MULTIPLIER * q[1] + OFFSET])
    else:

        def expand(q):
            return np.append(q, q[-1])

    return reduced, full, expand


def _states(robot_, n, seed):
    rng = np.random.default_rng(seed)
    lower, upper = robot_.position_limits()
    for _ in range(n):
        yield rng.uniform(lower, upper), rng.normal(size=robot_.nv), rng.normal(size=robot_.nv)


def test_the_mimic_jacobian_maps_velocities_to_every_joint(pair):
    """J q̇ is the velocity of every joint of the independent model (the follower's = m · the leader's)."""
    reduced, full, expand = pair
    jac = mimic_jacobian(reduced.model)
    assert jac.shape == (full.nv, reduced.nv)
    for q, v, _ in _states(reduced, 3, 1):
        np.testing.assert_allclose(jac @ v, expand(v) - expand(np.zeros_like(v)), rtol=0, atol=1e-15)
        np.testing.assert_allclose(expand(q), expand(np.zeros_like(q)) + jac @ q, rtol=0, atol=1e-15)


def test_coriolis_is_the_full_trees_through_j_and_gives_rnea(pair):
    """C q̇ = RNEA(q, q̇, 0) − G and C = Jᵀ C_f J to 1e-12 (Pinocchio's own C on the mimic model is off)."""
    reduced, full, expand = pair
    model, data, fdata = reduced.model, reduced.data(), full.data()
    jac = mimic_jacobian(model)
    pinocchio_off = 0.0
    for q, v, _ in _states(reduced, 5, 2):
        c = coriolis_matrix(model, data, q, v)
        h = pin.rnea(model, data, q, v, np.zeros(reduced.nv)) - pin.computeGeneralizedGravity(model, data, q)
        scale = max(1.0, float(np.max(np.abs(h))))
        np.testing.assert_allclose(c @ v, h, rtol=0, atol=1e-12 * scale)
        c_full = pin.computeCoriolisMatrix(full.model, fdata, expand(q), jac @ v)
        np.testing.assert_allclose(c, jac.T @ c_full @ jac, rtol=0, atol=1e-12 * scale)
        wrong = pin.computeCoriolisMatrix(model, data, q, v) @ v
        pinocchio_off = max(pinocchio_off, float(np.max(np.abs(wrong - h))) / scale)
    assert pinocchio_off > 1e-6  # what ctc no longer uses


def test_mdot_minus_two_c_is_skew_on_mimic_models(pair):
    """Ṁ − 2C skew-symmetric, Ṁ by central differences of CRBA (independent of C)."""
    reduced, _, _ = pair
    dyn = pinocchio_dynamics(reduced.model)
    for q, v, _ in _states(reduced, 5, 3):
        n = mass_derivative(dyn, q, v) - 2 * dyn.coriolis(q, v)
        assert np.max(np.abs(n + n.T)) <= 1e-6 * max(1.0, np.max(np.abs(n)))


def test_energies_are_the_full_trees_at_the_mapped_state(pair):
    """T(q, q̇) and U(q) equal Pinocchio's energies of the independent model at (q_f, J q̇), to 1e-12."""
    reduced, full, expand = pair
    jac = mimic_jacobian(reduced.model)
    data, fdata = reduced.data(), full.data()
    for q, v, _ in _states(reduced, 5, 4):
        t_full = pin.computeKineticEnergy(full.model, fdata, expand(q), jac @ v)
        u_full = pin.computePotentialEnergy(full.model, fdata, expand(q))
        assert kinetic_energy(reduced.model, data, q, v) == pytest.approx(t_full, rel=1e-12, abs=1e-12)
        assert potential_energy(reduced.model, data, q) == pytest.approx(u_full, rel=1e-12, abs=1e-12)


def test_a_followers_dynamics_is_folded_onto_its_leader(arm_file):
    """Viscous Jᵀ D J: 0.5 + (−2)² · 0.25 = 1.5 N m s/rad on j2; Coulomb 0.2 + |−2| · 0.1 = 0.4 N m."""
    reduced = load_robot(arm_file)
    np.testing.assert_allclose(reduced.model.damping, [0.0, 1.5], rtol=0, atol=1e-15)
    np.testing.assert_allclose(reduced.model.friction, [0.0, 0.4], rtol=0, atol=1e-15)
    full = load_robot(arm_file, mimic=False)
    jac = mimic_jacobian(reduced.model)
    np.testing.assert_allclose(jac.T @ np.diag(full.model.damping) @ jac, np.diag(reduced.model.damping), atol=1e-15)


def test_the_pandas_second_finger_doubles_the_fingers_damping():
    """The Panda's fingers have 0.3 N s/m each: the one finger DoF gets 0.6 (was 0.3, the follower dropped)."""
    panda = load_robot("panda")
    assert panda.model.damping[-1] == pytest.approx(0.6, abs=1e-15)


def test_ctc_check_passes_on_the_panda_and_says_which_row_it_skips(capsys):
    """`ctc check --robot panda` exits 0 (was a traceback from computePotentialEnergy); the regressor row says why."""
    assert main(["check", "--robot", "panda", "--samples", "40"]) == 0
    lines = capsys.readouterr().out.splitlines()
    skipped = [line for line in lines if " skip " in line]
    assert len(skipped) == 1 and "mimic joints" in skipped[0] and "Y(q, q̇, q̈) Φ" in skipped[0]
    assert lines[-1] == "overall: PASS"
    assert any("Ṁ − 2C skew-symmetric" in line and "pass" in line for line in lines)
