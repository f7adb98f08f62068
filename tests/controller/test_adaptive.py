"""Adaptive computed torque (Slotine & Li 1987): its regressor, both engines, the Lyapunov function, convergence."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from records import assert_same_record
from scipy.integrate import cumulative_simpson
from scipy.optimize import fsolve

import ctc
from ctc.compare import compare
from ctc.controller import CONTROLLERS, AdaptiveComputedTorque, ComputedTorque, make_controller
from ctc.controller.adaptive import project_consistent, sliding_gains
from ctc.engines import kernel
from ctc.engines.contract import Adaptation, KernelLaw
from ctc.exceptions import InvalidConfig, InvalidGain, InvalidSimulation
from ctc.gains import Gains
from ctc.identification.base_parameters import base_parameters
from ctc.identification.excitation import excitation
from ctc.plant.payload import parse_payload_flag
from ctc.plant.perturb import pseudo_inertia
from ctc.plant.plant import Plant, build_plant
from ctc.plant.sensor import Sensor
from ctc.regressor import Regressor, inertial_parameters, mixed_regressor, random_states
from ctc.robot import Robot, load_robot
from ctc.simulation import simulate
from ctc.trajectories import Sinusoid

needs_kernel = pytest.mark.skipif(not kernel.available(), reason=f"kernel: {kernel.unavailable_reason()}")
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
ROBOTS = {
    "two_link": lambda: load_robot("two_link"),
    "ur5": lambda: load_robot("ur5"),
    "panda": lambda: load_robot("panda", lock=FINGERS),
    "double_pendulum_continuous": lambda: load_robot("double_pendulum_continuous"),
}
PAYLOAD = "0.5@link2:0,0,-0.2"  # unknown to the controller: link 2 of the paper's arm weighs 2.05 kg


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def any_robot(request: pytest.FixtureRequest) -> Robot:
    return ROBOTS[request.param]()


@pytest.fixture(scope="module")
def payload_plant(two_link: Robot) -> Plant:
    """The paper's arm carrying 0.5 kg at 0.2 m down link 2, rigid (no friction)."""
    return build_plant(two_link, payload=[parse_payload_flag(PAYLOAD)])


def adaptive(robot: Robot, kp: float = 40.0, kd: float = 12.6, **kwargs: object) -> AdaptiveComputedTorque:
    """The adaptive controller on its own copy of the nominal model (it knows nothing of the payload)."""
    return AdaptiveComputedTorque(robot.copy(), Gains.from_values(kp, kd, robot.nv), **kwargs)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------------- the regressor


def test_mixed_regressor_is_the_slotine_li_dynamics(any_robot):
    """Y(q, q̇, q̇_r, q̈_r) Φ = M q̈_r + C(q, q̇) q̇_r + G (CRBA, Christoffel C, gravity) to 1e-12, random states."""
    model, data = any_robot.model, any_robot.model.createData()
    phi = inertial_parameters(model)
    rng = np.random.default_rng(7)
    q, v, v_r = random_states(any_robot, 20, rng)
    a_r = rng.standard_normal((20, any_robot.nv))
    for k in range(20):
        y = mixed_regressor(model, data, q[k], v[k], v_r[k], a_r[k])
        m = pin.crba(model, data, q[k])  # includes the armature, which Y leaves out
        c = pin.computeCoriolisMatrix(model, data, q[k], v[k])
        expected = m @ a_r[k] + c @ v_r[k] + pin.computeGeneralizedGravity(model, data, q[k])
        got = y @ phi + model.armature * a_r[k]
        assert np.max(np.abs(got - expected)) <= 1e-12 * max(1.0, float(np.max(np.abs(expected))))


@needs_kernel
def test_compiled_law_equals_the_python_law(any_robot):
    """The kernel's adaptive law (Pinocchio's C++ regressor, polarised alike) gives Python's τ at Φ̂(0) to 1e-12."""
    ctrl = adaptive(any_robot)
    law = ctrl.kernel_law()
    assert law is not None and law.adaptation is not None
    step = kernel.ControlLaw(law)
    rng = np.random.default_rng(3)
    q, v, _ = random_states(any_robot, 10, rng)
    q_des, v_des, a_des = random_states(any_robot, 10, rng)
    for k in range(10):
        expected = ctrl.torque(q[k], v[k], q_des[k], v_des[k], a_des[k])
        got = step(q[k], v[k], q_des[k], v_des[k], a_des[k])
        assert np.max(np.abs(got - expected)) <= 1e-12 * max(1.0, float(np.max(np.abs(expected))))


# ------------------------------------------------------------------------------------------- the controller


def test_gains_mean_eq5_per_joint(two_link):
    """Λ, κ are the roots of x² − K_d x + K_p (ζ ≥ 1), or both ω_n (ζ < 1); K_D = κ M_0 for a uniform κ."""
    m0 = pin.crba(two_link.model, two_link.data(), two_link.q_ref)
    lam, _, kappa = sliding_gains(Gains.from_values([100.0, 40.0], [25.0, 12.6], 2), m0)
    lam = np.diag(lam)
    np.testing.assert_allclose(lam * kappa, [100.0, 40.0], rtol=1e-14)  # K_p kept on both joints
    np.testing.assert_allclose(lam + kappa, [25.0, 2 * np.sqrt(40.0)], rtol=1e-14)  # ζ = 1.25 kept; ζ = 0.996 → 1
    assert lam[0] < kappa[0] and lam[1] == kappa[1]  # Λ the slow root; ω_n twice when the roots are complex
    uniform = sliding_gains(Gains.from_values(100.0, 25.0, 2), m0)
    np.testing.assert_allclose(uniform[1], uniform[2][0] * m0, rtol=1e-14)
    ctrl = adaptive(two_link, 100.0, 25.0)
    np.testing.assert_allclose(np.diag(ctrl.effective_gains.kp), 100.0, rtol=1e-14)
    np.testing.assert_allclose(np.diag(ctrl.effective_gains.kd), 25.0, rtol=1e-14)


def test_coupled_gains_need_lambda_and_damping(two_link):
    """Non-diagonal K_p, K_d give no per-joint Λ, K_D: refused unless both are given."""
    gains = Gains(np.array([[40.0, 5.0], [5.0, 40.0]]), np.diag([12.6, 12.6]))
    with pytest.raises(InvalidGain, match="diagonal gains"):
        AdaptiveComputedTorque(two_link, gains)
    ctrl = AdaptiveComputedTorque(two_link, gains, lambda_=6.0, damping=[2.0, 0.1])
    np.testing.assert_array_equal(ctrl.lambda_, 6.0 * np.eye(2))
    with pytest.raises(InvalidGain, match="positive definite"):
        AdaptiveComputedTorque(two_link, gains, lambda_=6.0, damping=[2.0, -0.1])


def test_mimic_joints_are_refused():
    """A model with mimic joints (the Panda's fingers) is refused: Pinocchio's regressor does not take them."""
    panda = load_robot("panda")
    assert panda.mimic_joints
    with pytest.raises(InvalidConfig, match="mimic"):
        adaptive(panda)
    nv, p = panda.nv, 10 * (panda.model.njoints - 1)
    adaptation = Adaptation(np.eye(nv), np.eye(nv), np.eye(p), np.zeros(p))
    with pytest.raises(InvalidSimulation, match="mimic"):
        KernelLaw("adaptive", panda.model, np.eye(nv), np.eye(nv), np.eye(nv), adaptation=adaptation)


def test_adaptive_joins_the_registry_and_the_package(two_link):
    """Kind "adaptive" builds AdaptiveComputedTorque, which is exported at the root and hands the kernel its law."""
    assert CONTROLLERS["adaptive"] is AdaptiveComputedTorque is ctc.AdaptiveComputedTorque
    ctrl = make_controller("adaptive", two_link, Gains.from_values(40.0, 12.6, 2))
    assert isinstance(ctrl, AdaptiveComputedTorque)
    law = ctrl.kernel_law()
    assert law is not None and law.kind == "adaptive" and law.adaptation is ctrl.adaptation()
    np.testing.assert_array_equal(law.adaptation.phi0, inertial_parameters(two_link.model))

    class Mine(AdaptiveComputedTorque):
        """A user's variant."""

    assert Mine(two_link, Gains.from_values(40.0, 12.6, 2)).kernel_law() is None


def test_an_adaptation_belongs_to_the_adaptive_kind_only(two_link):
    """A KernelLaw of kind "adaptive" needs its adaptation, sized for the model; another kind takes none."""
    law = adaptive(two_link).kernel_law()
    assert law is not None and law.adaptation is not None
    with pytest.raises(InvalidSimulation, match="needs adaptation"):
        replace(law, adaptation=None)
    with pytest.raises(InvalidSimulation, match="takes no adaptation"):
        replace(law, kind="ctc")
    small = replace(law.adaptation, gamma=np.eye(10), phi0=np.zeros(10))
    with pytest.raises(InvalidSimulation, match="p = 20"):
        KernelLaw("adaptive", two_link.model, law.kp, law.kd, law.m0, adaptation=small)


# ------------------------------------------------------------------------------------------- both engines


def plant_with_friction(robot: Robot) -> Plant:
    """The paper's arm with an unknown payload and friction F_v = 0.3, F_c = 0.2 (ε = 2e-3) the model knows not."""
    return build_plant(robot, viscous=[0.3, 0.3], coulomb=[0.2, 0.2], coulomb_smoothing=2e-3,
                       payload=[parse_payload_flag(PAYLOAD)])  # fmt: skip


@needs_kernel
@pytest.mark.parametrize("period", [None, 2e-3], ids=["continuous", "sampled"])
@pytest.mark.parametrize("project", [False, True], ids=["free", "projected"])
def test_kernel_equals_python(two_link, period, project):
    """Payload and friction unknown to the controller, Φ̂ a state: kernel record = Python record to 1e-12.

    Sampled control adds position noise, an encoder, a filtered difference velocity and a two-period delay;
    "projected" starts from an inconsistent Φ̂(0) (link 2's mass −0.5 kg), which the projection repairs.
    """
    phi0 = inertial_parameters(two_link.model)
    if project:
        phi0[10] = -0.5
    ctrl = adaptive(two_link, phi0=phi0, project=project)
    sensor = delay = None
    if period is not None:
        sensor = Sensor(position_noise=1e-4, encoder_counts=4096, velocity="difference", velocity_filter_hz=100.0,
                        seed=1)  # fmt: skip
        delay = 2
    runs = [
        simulate(
            plant_with_friction(two_link),
            ctrl,
            duration=0.6,
            control_period=period,
            engine=engine,
            sensor=sensor,
            delay_periods=delay or 0,
            initial_error=0.05,
        )
        for engine in ("python", "kernel")
    ]
    assert runs[0].info.engine == "python" and runs[1].info.engine == "kernel"
    assert runs[0].phi is not None and runs[0].phi.shape == (601, 20)
    assert np.max(np.abs(runs[0].phi[-1] - phi0)) > 1e-3  # the estimates moved
    assert_same_record(*runs)


@needs_kernel
def test_projection_keeps_every_recorded_body_consistent(two_link):
    """With projection, every recorded Φ̂ row is physically consistent (J ⪰ 0 to 1e-12 of its scale)."""
    phi0 = inertial_parameters(two_link.model)
    phi0[10] = -0.5  # link 2's mass: J not PSD
    result = simulate(two_link, adaptive(two_link, phi0=phi0, project=True), duration=1.0, initial_error=0.1)
    assert result.phi is not None
    for row in result.phi[::50]:
        for b in range(2):
            eig = np.linalg.eigvalsh(pseudo_inertia(row[10 * b : 10 * b + 10]))
            assert eig[0] >= -1e-12 * max(1.0, float(np.max(np.abs(eig))))
    assert result.phi[0, 10] >= 0.0


def test_projection_moves_inconsistent_bodies_only(two_link, rng):
    """project_consistent leaves consistent bodies to the bit and makes the others' J PSD (their nearest)."""
    phi = inertial_parameters(two_link.model)
    bad = phi.copy()
    bad[10:20] += rng.standard_normal(10)
    projected = project_consistent(bad)
    np.testing.assert_array_equal(projected[:10], phi[:10])
    j_bad, j = pseudo_inertia(bad[10:]), pseudo_inertia(projected[10:])
    eig_bad, eig = np.linalg.eigvalsh(j_bad), np.linalg.eigvalsh(j)
    assert eig_bad[0] < 0 and eig[0] >= -1e-12 * np.max(np.abs(eig))
    assert np.linalg.norm(j - j_bad) == pytest.approx(np.linalg.norm(np.minimum(eig_bad, 0.0)), rel=1e-9)


@needs_kernel
def test_sampled_estimates_step_by_forward_euler_at_the_control_instants(two_link, payload_plant):
    """Sampled control: Φ̂ is held over each period and Φ̂_{p+1} = Φ̂_p + T Γ Yᵀ s at the period's first row."""
    ctrl, hold, dt = adaptive(two_link), 5, 1e-3
    result = simulate(payload_plant, ctrl, duration=0.05, control_period=hold * dt, initial_error=0.05)
    phi = result.phi
    assert phi is not None
    for p in range(len(phi) // hold):
        np.testing.assert_array_equal(phi[p * hold : (p + 1) * hold], np.broadcast_to(phi[p * hold], (hold, 20)))
    k = 3 * hold
    _, rate = ctrl.adaptive_torque(result.q[k], result.v[k], result.q_des[k], result.v_des[k], result.a_des[k], phi[k])
    np.testing.assert_allclose(phi[k + hold], phi[k] + hold * dt * rate, rtol=0, atol=1e-14)


# ------------------------------------------------------------------------------------------- stability, convergence


@needs_kernel
def test_lyapunov_function_never_increases(two_link, payload_plant):
    """V = ½ sᵀM s + ½ Φ̃ᵀΓ⁻¹Φ̃ decreases at every step of a continuous run, and V(t) = V(0) − ∫ sᵀK_D s dt.

    The exact rigid plant with an unknown 0.5 kg payload, no friction, starting 0.1 rad off the paper's
    motion: measured max ΔV = −3.1e-10 (V(0) = 2.93 J), and the balance holds to 8.8e-8 V(0) (Simpson's rule
    on the record and RK4 at 1 ms, both O(dt⁴): 4.9e-9 at 0.5 ms).
    """
    ctrl = adaptive(two_link)
    result = simulate(payload_plant, ctrl, duration=20.0, initial_error=0.1)
    v = ctrl.lyapunov(result, payload_plant.robot, inertial_parameters(payload_plant.model))
    assert np.max(np.diff(v)) <= 1e-12 * v[0]
    s = result.e_dot + result.e @ ctrl.lambda_.T
    dissipated = cumulative_simpson(np.einsum("ij,jk,ik->i", s, ctrl.damping, s), dx=1e-3, initial=0.0)
    assert np.max(np.abs(v - v[0] + dissipated)) <= 1e-6 * v[0]
    assert v[-1] < 0.05 * v[0]


def predicted_steady_state(robot: Robot, plant: Plant, q_des: np.ndarray, kp: np.ndarray) -> np.ndarray:
    """e_ss of fixed computed torque at rest: e = K_p⁻¹ M̂(q)⁻¹ (G_P(q) − Ĝ(q)) at q = q_des − e (solved)."""
    model, data, pdata = robot.model, robot.model.createData(), plant.model.createData()

    def residual(e: np.ndarray) -> np.ndarray:
        q = q_des - e
        gap = pin.computeGeneralizedGravity(plant.model, pdata, q) - pin.computeGeneralizedGravity(model, data, q)
        return e - np.linalg.solve(kp, np.linalg.solve(pin.crba(model, data, q), gap))

    return fsolve(residual, np.zeros(robot.nv), xtol=1e-13)


@needs_kernel
def test_regulation_under_an_unknown_payload(two_link, payload_plant):
    """Holding q_des: fixed CTC settles at the predicted e_ss; adaptive control's error vanishes.

    Predicted (and measured to 1e-9) e_ss = (0.0178, 0.9485) rad; adaptive: max|e| at 30 s is < 1e-4 of it
    (measured ~1e-6 of it), and the error shrinks window after window.
    """
    q_des = np.array([0.6, 0.9])
    hold = Sinusoid(0.0, 0.0, offset=q_des, n=2)
    gains = Gains.from_values(40.0, 12.6, 2)
    fixed = simulate(payload_plant, ComputedTorque(two_link.copy(), gains), hold, duration=30.0)
    expected = predicted_steady_state(two_link, payload_plant, q_des, gains.kp)
    np.testing.assert_allclose(fixed.e[-1], expected, rtol=0, atol=1e-9)
    assert np.max(np.abs(fixed.e_dot[-1])) <= 1e-9
    result = simulate(payload_plant, adaptive(two_link), hold, duration=30.0)
    worst = np.max(np.abs(result.e), axis=1)  # (rows,)
    assert worst[-1] < 1e-4 * np.max(np.abs(expected))
    windows = [float(np.max(worst[k * 5000 : (k + 1) * 5000 + 1])) for k in range(1, 6)]  # [5, 10] .. [25, 30] s
    assert all(later < 0.2 * earlier for earlier, later in itertools.pairwise(windows))


@pytest.fixture(scope="module")
def excited(two_link: Robot):
    """The library's excitation motion of the paper's arm (T = 10 s, 5 harmonics, cond(W_b) ≈ 1.6)."""
    return excitation(two_link, verify=False)


@needs_kernel
def test_estimates_converge_to_the_true_base_parameters(two_link, payload_plant, excited):
    """On the excitation motion Φ̂'s base part K Φ̂ reaches the true plant's K Φ (payload included).

    The 6 base parameters of the arm: after 100 s every one is within 1e-6 of the true value (measured
    5e-8; the largest true value is 1.3 kg m), and the tracking error over the last period is below 1e-5 rad.
    """
    base = base_parameters(Regressor(two_link))
    truth = base.of(inertial_parameters(payload_plant.model))
    nominal = base.of(inertial_parameters(two_link.model))
    assert np.max(np.abs(truth - nominal)) > 0.05  # the payload changes the base parameters
    result = simulate(payload_plant, adaptive(two_link), excited.trajectory, duration=100.0)
    assert result.phi is not None
    errors = np.abs(result.phi @ base.combination.T - truth)  # (rows, r)
    assert np.max(errors[-1]) <= 1e-6
    assert np.max(errors[-1]) < 1e-3 * np.max(errors[0])
    assert np.max(np.abs(result.e[-10_000:])) <= 1e-5


def test_compare_shows_fixed_and_adaptive_side_by_side(two_link, payload_plant):
    """compare() of "ctc" and "adaptive" on the payload plant: one row each, adaptive's error the smaller at the end."""
    gains = Gains.from_values(40.0, 12.6, 2)
    controllers = {kind: make_controller(kind, two_link.copy(), gains) for kind in ("ctc", "adaptive")}
    hold = Sinusoid(0.0, 0.0, offset=[0.6, 0.9], n=2)
    comparison = compare(controllers, lambda c: simulate(payload_plant, c, hold, duration=10.0))
    assert [row["controller"] for row in comparison.rows()] == ["ctc", "adaptive"]
    ends = {kind: np.max(np.abs(r.e[-1])) for kind, r in comparison.results.items()}
    assert ends["adaptive"] < 0.1 * ends["ctc"]
    assert "adaptive" in comparison.table()
