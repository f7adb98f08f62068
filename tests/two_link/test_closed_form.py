"""The paper's closed-form M, C, G against Pinocchio, and the Sec. 2 properties of both."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ctc.checks.closed_form import pinocchio_terms, sample_two_link_states
from ctc.robot import load_robot
from ctc.two_link import closed_form
from ctc.two_link.params import PAPER_GRAVITY, TABLE1, TwoLinkParams
from ctc.two_link.urdf import two_link_urdf_text

TOL = 1e-9


def _max_err(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def test_pinocchio_matches_closed_form_at_1000_states(two_link):
    """CRBA M, Coriolis-matrix C, gravity G and RNEA τ equal the paper's formulas to 1e-9."""
    s = sample_two_link_states(1000, seed=1)
    terms = pinocchio_terms(two_link, s)
    assert two_link.gravity_magnitude == PAPER_GRAVITY
    assert _max_err(terms["M"], closed_form.mass_matrix(s.q)) <= TOL
    assert _max_err(terms["C"], closed_form.coriolis_matrix(s.q, s.v)) <= TOL
    assert _max_err(terms["G"], closed_form.gravity_vector(s.q)) <= TOL
    assert _max_err(terms["tau"], closed_form.inverse_dynamics(s.q, s.v, s.a)) <= TOL


def test_closed_form_values_by_hand():
    """At q2 = π/2, q̇ = (1, 0) the closed form gives the hand-computed entries."""
    p = TABLE1
    q = np.array([0.0, np.pi / 2])
    m = closed_form.mass_matrix(q)
    assert np.isclose(m[0, 0], p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2) + p.I1 + p.I2, rtol=1e-14)
    assert np.isclose(m[0, 1], p.m2 * p.lc2**2 + p.I2, rtol=1e-14)
    c = closed_form.coriolis_matrix(q, np.array([1.0, 0.0]))
    assert np.isclose(c[1, 0], p.m2 * p.l1 * p.lc2, rtol=1e-14)
    g = closed_form.gravity_vector(np.array([np.pi / 2, 0.0]))
    assert np.isclose(g[0], (p.m1 * p.lc1 + p.m2 * p.l1 + p.m2 * p.lc2) * 9.8, rtol=1e-14)


def test_closed_form_accepts_batches():
    """One state gives (2, 2)/(2,); a (3, 4, 2) batch gives (3, 4, 2, 2)/(3, 4, 2)."""
    q = np.zeros((3, 4, 2))
    assert closed_form.mass_matrix(q[0, 0]).shape == (2, 2)
    assert closed_form.mass_matrix(q).shape == (3, 4, 2, 2)
    assert closed_form.coriolis_matrix(q, q).shape == (3, 4, 2, 2)
    assert closed_form.gravity_vector(q).shape == (3, 4, 2)
    assert closed_form.inverse_dynamics(q, q, q).shape == (3, 4, 2)


@st.composite
def two_link_params(draw) -> TwoLinkParams:
    """Random physically valid parameters: positive sizes, centres of mass on the links."""
    pos = st.floats(min_value=0.05, max_value=2.0)
    l1, l2 = draw(pos), draw(pos)
    frac = st.floats(min_value=0.01, max_value=1.0)
    return TwoLinkParams(
        l1=l1,
        l2=l2,
        lc1=l1 * draw(frac),
        lc2=l2 * draw(frac),
        m1=draw(st.floats(min_value=0.1, max_value=20.0)),
        m2=draw(st.floats(min_value=0.1, max_value=20.0)),
        I1=draw(st.floats(min_value=1e-3, max_value=2.0)),
        I2=draw(st.floats(min_value=1e-3, max_value=2.0)),
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=two_link_params(), seed=st.integers(0, 2**31))
def test_generated_urdf_matches_closed_form_for_any_table(tmp_path_factory, p, seed):
    """Any valid parameter set, pushed through the URDF generator, gives the closed form's M, C, G, τ."""
    path = tmp_path_factory.mktemp("urdf") / "arm.urdf"
    path.write_text(two_link_urdf_text(p))
    robot = load_robot(path, gravity=PAPER_GRAVITY)
    s = sample_two_link_states(50, seed)
    terms = pinocchio_terms(robot, s)
    scale = max(1.0, p.m1 + p.m2) * max(1.0, p.l1 + p.l2) ** 2
    tol = TOL * scale
    assert _max_err(terms["M"], closed_form.mass_matrix(s.q, p)) <= tol
    assert _max_err(terms["C"], closed_form.coriolis_matrix(s.q, s.v, p)) <= tol
    assert _max_err(terms["G"], closed_form.gravity_vector(s.q, p)) <= tol * 10
    assert _max_err(terms["tau"], closed_form.inverse_dynamics(s.q, s.v, s.a, p)) <= tol * 40


def test_mass_matrix_symmetric_positive_definite(two_link):
    """M(q) is symmetric and positive definite (eq. 2.1), closed form and CRBA alike."""
    s = sample_two_link_states(500, seed=2)
    terms = pinocchio_terms(two_link, s)
    for m in (closed_form.mass_matrix(s.q), terms["M"]):
        assert _max_err(m, np.swapaxes(m, -1, -2)) <= 1e-15
        assert np.min(np.linalg.eigvalsh(m)) > 0


def _mdot_central_difference(mass, q: np.ndarray, v: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Ṁ = dM/dt along q̇, by central differences of M only (independent of any C)."""
    return (mass(q + h * v) - mass(q - h * v)) / (2 * h)


def test_mdot_minus_2c_is_skew_symmetric(two_link, rng):
    """Ṁ − 2C is skew-symmetric (eq. 2.3), with Ṁ from finite differences of M, for both models."""
    data = two_link.data()

    def crba(q):
        return pin.crba(two_link.model, data, q).copy()

    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.uniform(-6, 6, 2)
        for mass, c in (
            (closed_form.mass_matrix, closed_form.coriolis_matrix(q, v)),
            (crba, pin.computeCoriolisMatrix(two_link.model, data, q, v)),
        ):
            n = _mdot_central_difference(mass, q, v) - 2 * c
            assert np.max(np.abs(n + n.T)) <= 1e-7


def test_skew_symmetry_check_detects_a_wrong_coriolis_matrix(rng):
    """The same check fails for the paper listing's typo C12 = −m2 l1 lc2 (q̇1+q̇2) sin(2) (errata 2)."""
    p = TABLE1
    q = np.array([0.3, 1.1])
    v = np.array([1.0, 2.0])
    c = closed_form.coriolis_matrix(q, v)
    c[0, 1] = -p.m2 * p.l1 * p.lc2 * (v[0] + v[1]) * np.sin(2.0)
    n = _mdot_central_difference(closed_form.mass_matrix, q, v) - 2 * c
    assert np.max(np.abs(n + n.T)) > 1e-3


def test_aba_inverts_rnea(two_link, rng):
    """ABA(q, q̇, RNEA(q, q̇, a)) returns a to 1e-9."""
    data = two_link.data()
    for _ in range(500):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.uniform(-6, 6, 2)
        a = rng.uniform(-20, 20, 2)
        tau = pin.rnea(two_link.model, data, q, v, a)
        assert _max_err(pin.aba(two_link.model, data, q, v, tau), a) <= TOL
