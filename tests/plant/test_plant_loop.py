"""The plant of eq. (1) in the closed loop: each term does what eq. (1) says, in both engines alike."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import records

from ctc.controller import make_controller
from ctc.engines import kernel
from ctc.error_dynamics import expm, state_matrix
from ctc.exceptions import InvalidSimulation
from ctc.gains import Gains
from ctc.names import JOINT_SPACE_KINDS
from ctc.plant.disturbance import Disturbance
from ctc.plant.payload import parse_payload_flag
from ctc.plant.perturb import Perturbation
from ctc.plant.plant import build_plant
from ctc.plant.sensor import Sensor
from ctc.robot import Robot, load_robot, two_link_urdf_path
from ctc.simulation import simulate
from ctc.trajectories import Waypoints

needs_kernel = pytest.mark.skipif(not kernel.available(), reason=f"kernel: {kernel.unavailable_reason()}")
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
RECORD = ("q", "v", "tau", "e", "e_dot", "a", "tau_cmd", "q_meas", "v_meas")


def ctc_of(robot: Robot, kind: str = "ctc", compensation: str | None = None, kp: float = 40.0, kd: float = 12.6):
    return make_controller(kind, robot.copy(), Gains.from_values(kp, kd, robot.nv), friction_compensation=compensation)


@pytest.fixture(scope="module")
def two_link_with_friction(tmp_path_factory) -> Robot:
    """The paper's arm with <dynamics damping="0.8" friction="0.4"/> on both joints (plant and model know it)."""
    text = two_link_urdf_path().read_text()
    joint_end = "</joint>"
    text = text.replace(joint_end, '  <dynamics damping="0.8" friction="0.4"/>\n  ' + joint_end)
    path = tmp_path_factory.mktemp("friction") / "two_link_friction.urdf"
    path.write_text(text)
    robot = load_robot(path, gravity=9.8)
    assert np.all(robot.model.damping == 0.8) and np.all(robot.model.friction == 0.4)
    return robot


def full_plant(robot: Robot, payload_link: str):
    """Every plant term at once: friction, payload, perturbation, three disturbances, limits, a lag."""
    nv = robot.nv
    dist = [
        Disturbance("constant", value=0.2),
        Disturbance("sine", amplitude=0.1, frequency_hz=2.0, phase=0.3),
        Disturbance("noise", std=0.05, bandwidth_hz=20.0, seed=3),
    ]
    limit = np.where(np.isfinite(robot.effort_limits()), 0.8 * robot.effort_limits(), 5.0)
    return build_plant(robot, viscous=[0.3] * nv, coulomb=[0.2] * nv, coulomb_smoothing=2e-3,
                       payload=[parse_payload_flag(f"0.3@{payload_link}")], perturb=Perturbation(5.0, 7),
                       disturbance=dist, torque_limit=limit, actuator_time_constant=3e-3)  # fmt: skip


def assert_same_record(a, b, tol: float = 1e-12) -> None:
    """Two records agree on the plant's fields within ``tol`` relative to each field's scale."""
    records.assert_same_record(a, b, tol, fields=RECORD)


# ---------------------------------------------------------------- both engines


@needs_kernel
@pytest.mark.parametrize("kind", JOINT_SPACE_KINDS)  # task_space: tests/controller/test_task_space.py
@pytest.mark.parametrize("compensation", ["model", "desired", "none"])
@pytest.mark.parametrize("period", [None, 2e-3])
def test_kernel_equals_python_with_every_plant_term(two_link_with_friction, kind, compensation, period):
    """Every plant term (and sensor and delay when sampled): kernel = Python loop to 1e-12, every controller.

    Friction, payload, perturbation, disturbances, limits, lag; noise, encoder, a delay and a filtered
    difference velocity under sampled control; each controller kind and compensation.
    """
    robot = two_link_with_friction
    plant = full_plant(robot, "link2")
    sensor = delay = None
    if period is not None:
        sensor = Sensor(position_noise=1e-4, encoder_counts=4096, velocity="difference", velocity_filter_hz=100.0,
                        seed=1)  # fmt: skip
        delay = 2
    runs = [
        simulate(
            plant,
            ctc_of(robot, kind, compensation),
            duration=0.6,
            control_period=period,
            engine=engine,
            sensor=sensor,
            delay_periods=delay or 0,
        )
        for engine in ("python", "kernel")
    ]
    assert runs[0].info.engine == "python" and runs[1].info.engine == "kernel"
    assert_same_record(*runs)
    assert runs[0].info.saturated_share == runs[1].info.saturated_share


@needs_kernel
@pytest.mark.parametrize(("name", "link"), [("panda", "panda_link7"), ("double_pendulum_continuous", "link2")])
@pytest.mark.parametrize("period", [None, 1e-3])
def test_kernel_equals_python_on_other_robots(name, link, period):
    """The same on the Panda and a robot with continuous joints (noise and encoder on their angles)."""
    robot = load_robot(name, lock=FINGERS if name == "panda" else ())
    plant = full_plant(robot, link)
    sensor = Sensor(position_noise=1e-4, encoder_counts=4096, seed=2)
    runs = [
        simulate(plant, ctc_of(robot), duration=0.3, control_period=period, engine=engine, sensor=sensor)
        for engine in ("python", "kernel")
    ]
    assert_same_record(*runs)


# ---------------------------------------------------------------- the terms, against independent formulas


def test_exact_friction_compensation_tracks_the_paper_run(two_link_with_friction):
    """URDF friction in plant and model, compensated at the measured velocity: the paper run tracks to 1e-9."""
    result = simulate(two_link_with_friction, duration=10.0)
    assert result.info.plant["friction"]["viscous"] == [0.8, 0.8]
    assert result.info.controller_terms == ["M", "C", "G", "friction"]
    assert np.max(result.max_abs_error()) <= 1e-9


def test_uncompensated_friction_and_disturbance_give_the_error_ode(two_link_with_friction):
    """With compensation "none" the error is the solution of ë + K_d ė + K_p e = M⁻¹(F(q̇) + τ_d).

    The ODE, driven by w computed from the record with Pinocchio's M and integrated exactly
    (first-order hold of w), matches e to 1e-6 of its size.
    """
    robot = two_link_with_friction
    dist = Disturbance("sine", amplitude=(0.3, 0.1), frequency_hz=1.0)
    plant = build_plant(robot, coulomb=[0.0, 0.0], disturbance=[dist])  # smooth: viscous friction + a sine
    result = simulate(plant, ctc_of(robot, compensation="none"), duration=3.0, dt=1e-3)
    model, data = robot.model, robot.model.createData()
    friction = plant.friction
    d = plant.disturbance_on(result.t)
    w = np.array([np.linalg.solve(pin.crba(model, data, q), friction.force(v) + dk)
                  for q, v, dk in zip(result.q, result.v, d, strict=True)])  # fmt: skip
    kp, kd = 40.0 * np.eye(2), 12.6 * np.eye(2)
    a = state_matrix(kp, kd)
    dt = 1e-3
    phi = expm(a * dt)
    # first-order hold: x' = A x + B w(t), w linear over the step
    a_inv = np.linalg.inv(a)
    g0 = a_inv @ (phi - np.eye(4))  # ∫ e^{A s} ds
    g1 = g0 - a_inv @ (phi - g0 / dt)  # ∫ e^{A (dt − s)} s/dt ds (the ramp of w)
    x = np.zeros(4)
    e_ode = [x[:2].copy()]
    b = np.vstack([np.zeros((2, 2)), np.eye(2)])
    for k in range(len(result.t) - 1):
        w0, w1 = b @ w[k], b @ w[k + 1]
        x = phi @ x + g0 @ w0 + g1 @ (w1 - w0)
        e_ode.append(x[:2].copy())
    e_ode = np.array(e_ode)
    assert np.max(np.abs(result.e)) > 1e-3  # the terms matter
    np.testing.assert_allclose(result.e, e_ode, rtol=0, atol=1e-6 * np.max(np.abs(result.e)))


def _newton(residual, n: int) -> np.ndarray:
    """The root of ``residual`` (R^n → R^n) by Newton's method with a central-difference Jacobian, from 0."""
    x = np.zeros(n)
    for _ in range(50):
        jac = np.array([(residual(x + h) - residual(x - h)) / 2e-7 for h in np.eye(n) * 1e-7]).T
        step = np.linalg.solve(jac, residual(x))
        x = x - step
        if np.max(np.abs(step)) < 1e-15:
            break
    return x


def _steady_error(robot: Robot, plant_model: pin.Model, q_des: np.ndarray, kp: float, d: np.ndarray) -> np.ndarray:
    """E with K_p e = M̂(q)⁻¹ (G_plant(q) − Ĝ(q) + d) at q = q_des − e (the steady state of CTC regulation)."""
    model, data, pdata = robot.model, robot.model.createData(), plant_model.createData()

    def residual(e: np.ndarray) -> np.ndarray:
        q = q_des - e
        g_p = pin.computeGeneralizedGravity(plant_model, pdata, q)
        g_c = pin.computeGeneralizedGravity(model, data, q)
        return kp * e - np.linalg.solve(pin.crba(model, data, q), g_p - g_c + d)

    return _newton(residual, robot.nv)


def test_regulation_under_an_unknown_payload_settles_at_the_predicted_error(two_link):
    """Regulation with a 0.5 kg payload unknown to CTC settles at e_ss = K_p⁻¹ M̂⁻¹ (G_p − Ĝ).

    At q = q_des − e_ss, solved independently by Newton's method, within 1e-6 rad after settling.
    """
    q_goal = np.array([0.6, -0.4])
    hold_still = Waypoints(times=[0.0, 8.0], positions=[q_goal, q_goal])
    plant = build_plant(two_link, payload=[parse_payload_flag("0.5@link2:0,0,-0.2")])
    result = simulate(plant, ctc_of(two_link), hold_still, duration=8.0, q0=q_goal, v0=np.zeros(2))
    expected = _steady_error(two_link, plant.model, q_goal, 40.0, np.zeros(2))
    assert np.max(np.abs(expected)) > 1e-3
    np.testing.assert_allclose(result.e[-1], expected, rtol=0, atol=1e-6)


def test_regulation_under_a_constant_disturbance_settles_at_kp_inverse_m_inverse_d(two_link):
    """A constant τ_d = d on the left of eq. (1): e_ss = K_p⁻¹ M̂(q)⁻¹ d at q = q_des − e_ss (Newton), to 1e-6 rad."""
    q_goal = np.array([0.6, -0.4])
    d = np.array([0.3, -0.1])
    hold_still = Waypoints(times=[0.0, 8.0], positions=[q_goal, q_goal])
    plant = build_plant(two_link, disturbance=[Disturbance("constant", value=tuple(d))])
    result = simulate(plant, ctc_of(two_link), hold_still, duration=8.0, q0=q_goal, v0=np.zeros(2))
    e = _steady_error(two_link, two_link.model, q_goal, 40.0, d)
    assert np.max(np.abs(e)) > 1e-3
    np.testing.assert_allclose(result.e[-1], e, rtol=0, atol=1e-6)


def test_energy_balance_with_friction_and_disturbance(two_link):
    """ΔE = ∫ q̇ᵀ(τ − F − τ_d) dt along a run with friction and a disturbance (Simpson's rule), to 1e-6."""
    dist = Disturbance("sine", amplitude=(0.2, 0.1), frequency_hz=1.5)
    plant = build_plant(two_link, viscous=[0.5, 0.2], disturbance=[dist])
    result = simulate(plant, ctc_of(two_link), duration=2.0, dt=1e-3)
    model, data = two_link.model, two_link.model.createData()
    energy = np.array([pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)
                       for q, v in zip(result.q, result.v, strict=True)])  # fmt: skip
    power = np.einsum(
        "ij,ij->i", result.v, result.tau - plant.friction.force(result.v) - plant.disturbance_on(result.t)
    )
    dt = 1e-3
    work = dt / 3 * (power[0] + power[-1] + 4 * power[1:-1:2].sum() + 2 * power[2:-1:2].sum())  # 2000 intervals
    assert abs((energy[-1] - energy[0]) - work) <= 1e-6 * np.sum(np.abs(power)) * dt


def test_applied_torque_never_exceeds_the_limit_and_the_share_is_counted(two_link):
    """Under a tight limit |τ| ≤ limit on every row, and the saturated share equals the rows where |τ_cmd| > limit."""
    limit = np.array([6.0, 0.3])
    plant = build_plant(two_link, torque_limit=limit.tolist())
    result = simulate(plant, ctc_of(two_link), duration=3.0)
    assert np.all(np.abs(result.tau) <= limit)
    share = np.mean(np.abs(result.tau_cmd) > limit, axis=0)
    assert np.all(share > 0)
    np.testing.assert_allclose(result.info.saturated_share, share, rtol=0, atol=1e-15)


def test_delay_applies_the_command_of_d_periods_before(two_link):
    """With a 3-period delay the torque of period p is the command of period p − 3 (the first one before)."""
    result = simulate(two_link, ctc_of(two_link), duration=0.5, control_period=2e-3, delay_periods=3)
    hold = 2
    cmd, tau = result.tau_cmd[::hold], result.tau[::hold]
    np.testing.assert_array_equal(tau[3:], cmd[:-3])
    np.testing.assert_array_equal(tau[:3], np.repeat(cmd[:1], 3, axis=0))


def test_actuator_lag_follows_the_first_order_response_within_a_period(two_link):
    """Between control instants the applied torque relaxes to the held command c as τ̇ = (c − τ)/T says.

    RK4 solves this linear equation exactly as c + (τ₀ − c) R(−h/T)^k, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24
    (to round-off), which is e^{−kh/T} to 1e-5 of (τ₀ − c) per step.
    """
    plant = build_plant(two_link, actuator_time_constant=4e-3)
    result = simulate(plant, ctc_of(two_link), duration=0.2, control_period=5e-3)
    z = -1e-3 / 4e-3
    r = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    for start in range(5, 150, 5):
        c, tau0 = result.tau_cmd[start], result.tau[start]
        for k in range(1, 5):
            np.testing.assert_allclose(result.tau[start + k], c + (tau0 - c) * r**k, rtol=0, atol=1e-12)
            np.testing.assert_allclose(result.tau[start + k], c + (tau0 - c) * np.exp(k * z), rtol=0,
                                       atol=1e-5 * k * np.max(np.abs(tau0 - c)))  # fmt: skip


def test_sensor_noise_is_seeded_and_of_its_size(two_link):
    """Same seed → identical record; another seed → another; std(q_meas − q) within 5 % of σ over 10 s."""

    def run(seed: int):
        sensor = Sensor(position_noise=(1e-4, 2e-4), seed=seed)
        return simulate(two_link, ctc_of(two_link), duration=10.0, control_period=1e-3, sensor=sensor)

    a, b, c = run(1), run(1), run(2)
    for name in ("q", "tau", "q_meas"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.q_meas, c.q_meas)
    np.testing.assert_allclose(np.std(a.q_meas - a.q, axis=0), [1e-4, 2e-4], rtol=0.05)
    assert a.info.sensor["position_noise"] == [1e-4, 2e-4]


def test_dry_friction_converges_when_the_step_is_halved(two_link):
    """Uncompensated dry friction at the default smoothing converges as dt is halved (1, 0.5, 0.25 ms).

    The runs agree on the 1 ms grid and their differences shrink: sub-steps resolve the stiff steps.
    """
    plant = build_plant(two_link, coulomb=[0.6, 0.4])
    e = {}
    for dt in (1e-3, 5e-4, 2.5e-4):
        result = simulate(plant, ctc_of(two_link, compensation="none"), duration=2.0, dt=dt)
        e[dt] = result.e[:: round(1e-3 / dt)]
    d1, d2 = np.max(np.abs(e[1e-3] - e[5e-4])), np.max(np.abs(e[5e-4] - e[2.5e-4]))
    assert np.max(np.abs(e[1e-3])) > 0.1  # friction matters
    assert d1 < 1e-6 and d2 < d1 / 2


def test_a_step_too_coarse_for_the_smoothing_is_refused_with_the_numbers(two_link):
    """ε = 1e-9 rad/s at dt = 1 ms needs millions of sub-steps: refused naming λ, dt and the step that would do."""
    plant = build_plant(two_link, coulomb=[0.6, 0.4], coulomb_smoothing=1e-9)
    with pytest.raises(InvalidSimulation, match=r"dt = 0\.001 s cannot resolve.*λ = .*1/s.*use dt <="):
        simulate(plant, ctc_of(two_link), duration=0.1)


def test_error_stays_under_the_unmodelled_acceleration_bound(two_link, two_link_with_friction):
    """For ζ ≥ 1, max |e_i| ≤ sup|w_i| / K_p,i (w the unmodelled acceleration), on several plants."""
    plants = [
        build_plant(two_link, payload=[parse_payload_flag("0.5@link2:0,0,-0.2")]),
        build_plant(two_link, viscous=[0.5, 0.3], disturbance=[
            Disturbance("sine", amplitude=(0.3, 0.1), frequency_hz=2.0)]),
        build_plant(two_link_with_friction, coulomb=[0.0, 0.0]),
    ]  # fmt: skip
    for plant in plants:
        result = simulate(plant, ctc_of(plant.nominal, compensation="none", kp=40.0, kd=2 * np.sqrt(40.0)),
                          duration=4.0)  # fmt: skip
        bound = np.array(result.info.error_bound_rad)
        assert np.all(result.max_abs_error() <= bound * (1 + 1e-9))
        assert np.all(result.max_abs_error() > 0.05 * bound)  # and not loose beyond use


def test_delay_and_difference_velocity_need_sampled_control(two_link):
    """A delay or a differenced velocity under continuous control is refused, saying why."""
    with pytest.raises(InvalidSimulation, match="needs sampled control"):
        simulate(two_link, duration=0.1, delay_periods=1)
    sensor = Sensor(velocity="difference")
    with pytest.raises(InvalidSimulation, match="needs sampled"):
        simulate(two_link, duration=0.1, sensor=sensor)


def test_a_delay_as_long_as_the_run_is_refused_before_its_buffer_is_made(two_link, tmp_path, capsys):
    """delay_periods = 1e9 in a 0.1-s run at 1 ms (100 periods): one line naming both numbers, no "case 0:".

    It used to allocate a buffer of 1e9 commands (34 s here; std::bad_alloc on a smaller machine, reported as
    "case 0: the kernel failed" in a plain run).
    """
    from ctc.cli import main

    with pytest.raises(InvalidSimulation, match=r"delay_periods = 100: the run has 100 control periods"):
        simulate(two_link, duration=0.1, control_period=1e-3, delay_periods=100)
    simulate(two_link, duration=0.1, control_period=1e-3, delay_periods=99)  # the longest delay that acts
    argv = ["simulate", "--control-period", "0.001", "--delay-periods", "1000000000", "--duration", "0.1",
            "--out", str(tmp_path / "run")]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == (
        "ctc simulate: error: delay_periods = 1000000000: the run has 100 control periods (0.1 s of 0.001 s), "
        "so no command would reach the plant; give fewer than 100\n"
    )


def test_check_reports_the_bounds_of_friction_and_disturbance(two_link):
    """`check_robot(plant=...)` adds (2.4) f_B = max F_v, k_B ≤ ‖F_c‖ (estimated, holding) and (2.6) d_B."""
    from ctc.checks.suite import check_robot

    dist = [Disturbance("constant", value=(0.3, 0.0)), Disturbance("sine", amplitude=(0.0, 0.4), frequency_hz=1.0)]
    plant = build_plant(two_link, viscous=[0.8, 0.5], coulomb=[0.6, 0.4], disturbance=dist)
    report = check_robot(two_link, samples=200, plant=plant)
    rows = {r.name: r for r in report.rows if r.section in ("2.4", "2.6")}
    assert rows["friction: f_B = max F_v"].value == 0.8
    k_b = rows["friction: k_B = max(‖F‖ − f_B ‖q̇‖)"]
    assert k_b.passed and 0 < k_b.value <= np.hypot(0.6, 0.4) + 1e-12
    assert rows["disturbance: d_B = max ‖τ_d(t)‖"].value == pytest.approx(np.hypot(0.3, 0.4), rel=1e-6)
    assert report.passed


def test_units_of_prismatic_and_continuous_joints(tmp_path):
    """A prismatic joint's units are m, m/s, N; a continuous joint's cos and sin entries are unitless."""
    path = tmp_path / "mixed.urdf"
    path.write_text(
        """<robot name="mixed"><link name="base"/>
<link name="l1"><inertial><origin xyz="0 0 -0.1"/><mass value="1"/>
  <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"/></inertial></link>
<link name="l2"><inertial><origin xyz="0 0 -0.1"/><mass value="1"/>
  <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"/></inertial></link>
<joint name="spin" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/></joint>
<joint name="slide" type="prismatic"><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/>
  <limit effort="10" velocity="1" lower="-0.1" upper="0.1"/></joint></robot>"""
    )
    robot = load_robot(path)
    assert robot.config_units() == ["", "", "m"]
    assert robot.dof_units("position") == ["rad", "m"] and robot.dof_units("effort") == ["N m", "N"]
    assert robot.dof_units("velocity") == ["rad/s", "m/s"]


def test_a_run_past_the_effort_limit_says_so_per_joint(two_link):
    """Torque past the URDF effort limit gives one line naming the joint and the peak ratio.

    With the limit enforced (plant.torque_limit = "urdf") the line gives the share of clamped steps instead.
    """
    weak = load_robot(two_link_urdf_path(), gravity=9.8)  # the same arm, loaded as a file
    weak.model.effortLimit[:] = [5.0, 50.0]
    result = simulate(weak, ctc_of(weak), duration=2.0)
    lines = result.info.limit_exceedances
    assert len(lines) == 1 and "'joint1'" in lines[0] and "× its URDF effort limit 5 N m" in lines[0]
    ratio = float(lines[0].split("× its")[0].split(", ")[-1])
    assert ratio == pytest.approx(result.max_abs_torque()[0] / 5.0, rel=1e-3)
    clamped = simulate(build_plant(weak, torque_limit="urdf"), ctc_of(weak), duration=2.0)
    assert np.all(np.abs(clamped.tau[:, 0]) <= 5.0)
    assert "clamped the command on" in clamped.info.limit_exceedances[0]


def test_gains_too_fast_for_rk4_or_the_sampled_loop_are_warned_up_front(tmp_path, capsys):
    """Gains too fast for RK4 or for the sampled loop are warned before the run, with the numbers.

    `--kp 1e7 --kd 100` at dt = 1 ms has |R(λ dt)| > 1; K_p = 1e6 held 10 ms a spectral radius > 1;
    the paper's gains neither.
    """
    from ctc.cli import main
    from ctc.error_dynamics import rk4_amplification, stability_warnings

    assert rk4_amplification(-2.785) == pytest.approx(1.0, abs=2e-3)  # RK4's real-axis limit
    assert stability_warnings(np.eye(2) * 40, np.eye(2) * 12.6, 1e-3) == []
    assert stability_warnings(np.eye(2) * 40, np.eye(2) * 12.6, 1e-3, hold=10) == []
    sampled = stability_warnings(np.eye(2) * 1e6, np.eye(2) * 2e3, 1e-3, hold=10, names=["a", "b"])
    assert len(sampled) == 2 and "spectral radius" in sampled[0] and "'a'" in sampled[0]
    for hold in (0, 10):  # gains and steps near the float range warn (they do not overflow inside the check)
        huge = stability_warnings(np.eye(1) * 1e300, np.eye(1) * 1e200, 1e-3, hold=hold)
        assert len(huge) == 1 and "> 1" in huge[0]
        coarse = stability_warnings(np.eye(1) * 40, np.eye(1) * 12.6, 1e200, hold=hold)
        assert len(coarse) == 1 and "inf > 1" in coarse[0]
    argv = ["simulate", "--kp", "1e7", "--kd", "100", "--duration", "0.017", "--out", str(tmp_path / "o"),
            "--no-figures"]  # fmt: skip
    main(argv)
    err = capsys.readouterr().err
    assert "too fast for RK4 at dt = 0.001 s" in err and "ω_n·dt = 3.16" in err


def test_a_sine_disturbance_per_joint_is_the_same_in_both_engines(two_link):
    """A sine with a frequency and a phase per joint: the Python loop and the kernel agree to 1e-12."""
    term = Disturbance("sine", amplitude=(0.3, 0.1), frequency_hz=(1.0, 2.5), phase=(0.0, 0.7))
    plant = build_plant(two_link, viscous=[0.2, 0.1], disturbance=[term])
    ctrl = make_controller("ctc", two_link, Gains.from_values(40.0, 12.6, 2))
    runs = [simulate(plant, ctrl, duration=0.5, control_period=0.002, engine=e) for e in ("python", "kernel")]
    assert_same_record(*runs)
    calm = simulate(build_plant(two_link, viscous=[0.2, 0.1]), ctrl, duration=0.5, control_period=0.002)
    assert np.max(np.abs(calm.e - runs[1].e)) > 1e-6  # the disturbance acted
