"""The exact discrete model of one joint's sampled loop, against ctc simulate on the nonlinear two-link arm."""

from __future__ import annotations

import numpy as np
import pytest
from analysis_runs import Q_STAR, ar_rate, at_instants

from ctc.analysis.loop import CoupledLoop, JointLoop, Sampling, gravity_stiffness
from ctc.plant.sensor import Sensor
from ctc.robot import RobotSpec

#: (K_p, K_d, T, d, T_a, f_c): exact velocity, delays, an actuator lag, a filtered difference, a growing loop.
CASES = [
    (400.0, 28.0, 0.01, 0, 0.0, None),
    (400.0, 28.0, 0.01, 2, 0.0, None),
    (900.0, 40.0, 0.005, 1, 0.01, 30.0),
    (2500.0, 60.0, 0.002, 3, 0.005, 1e4),
    (1500.0, 25.0, 0.01, 1, 0.0, None),
]


def _loop(kp, kd, period, delay, lag, fc):
    sensor = None if fc is None else Sensor(velocity="difference", velocity_filter_hz=fc)
    return JointLoop.of(kp, kd, period, delay, lag, sensor)


@pytest.mark.parametrize(("kp", "kd", "period", "delay", "lag", "fc"), CASES)
def test_the_measured_rate_per_period_is_the_predicted_spectral_radius(
    simulate_regulation, kp, kd, period, delay, lag, fc
):
    """At regulation from a small error, |e| shrinks (or grows) per period by the predicted ρ, to 1 %, on both joints.

    The prediction: the two joints' loops coupled by the gravity stiffness at q* (CoupledLoop), and each
    joint's loop alone with the diagonal of K_g. The rate is measured from the record at the control
    instants: the largest root of a least-squares AR(3) fit of e_p after the first third (the dominant
    pair and the next mode), independent of A_cl.
    """
    stiffness = gravity_stiffness(RobotSpec("two_link").load().model, np.array(Q_STAR))
    sensor = None if fc is None else Sensor(velocity="difference", velocity_filter_hz=fc)
    coupled = CoupledLoop(np.array([kp, kp]), np.array([kd, kd]), stiffness, Sampling.of(period, delay, lag, sensor))
    rho = coupled.spectral_radius()
    periods = int(np.log(1e3) / abs(np.log(rho)))  # a factor 1000 of decay or growth
    res = simulate_regulation("two_link", kp, kd, period, delay=delay, lag=lag, filter_hz=fc,
                              duration=round(periods * period, 9))  # fmt: skip
    assert res.status == "completed"
    for j, alone in enumerate(coupled.joints()):
        e = at_instants(res.e[:, j], period)
        assert ar_rate(e, len(e) // 3) == pytest.approx(rho, rel=0.01)
        assert alone.spectral_radius() == pytest.approx(rho, rel=0.01)


def test_the_coupled_model_is_the_simulated_error_at_every_instant(simulate_regulation):
    """The coupled model reproduces e of both joints between and at the instants, to 1e-4 of e(0) (from 1e-4 rad).

    What is left is of second order in e (Coriolis, M(q) between instants); without the gravity coupling
    (each joint alone, κ = 0) the error would be of order 1e-2 of e(0) on this arm.
    """
    stiffness = gravity_stiffness(RobotSpec("two_link").load().model, np.array(Q_STAR))
    for kp, kd, period, delay, lag, fc in CASES[1:3]:
        sensor = None if fc is None else Sensor(velocity="difference", velocity_filter_hz=fc)
        s = Sampling.of(period, delay, lag, sensor)
        res = simulate_regulation("two_link", kp, kd, period, delay=delay, lag=lag, filter_hz=fc, duration=1.0)
        hold = round(period / 1e-3)
        periods = (len(res.t) - 1) // hold
        coupled = CoupledLoop(np.array([kp, kp]), np.array([kd, kd]), stiffness, s)
        _, model = coupled.error_response(periods, res.e[0], substeps=hold)
        assert np.max(np.abs(model - res.e[: len(model)])) <= 1e-4 * 1e-4
        _, alone = CoupledLoop(coupled.kp, coupled.kd, np.zeros((2, 2)), s).error_response(periods, res.e[0])
        assert np.max(np.abs(alone - at_instants(res.e, period)[: len(alone)])) > 3e-3 * 1e-4


def test_the_closed_loop_of_the_plain_sampled_loop_is_the_textbook_one():
    """Without delay, lag or estimate, A_cl is [[1 − K_p T²/2, T − K_d T²/2], [−K_p T, 1 − K_d T]] (ZOH by hand)."""
    kp, kd, t = 40.0, 12.6, 0.01
    expected = np.array([[1 - kp * t * t / 2, t - kd * t * t / 2], [-kp * t, 1 - kd * t]])
    assert np.allclose(JointLoop(kp, kd, t).closed_loop(), expected, rtol=0, atol=1e-14)


def test_a_delay_adds_a_pole_per_period_and_the_estimator_two():
    """The state counts m + 2 + d: a lag adds one state, the difference estimate two, each period of delay one."""
    assert JointLoop(40, 12.6, 0.01).size == 2
    assert JointLoop(40, 12.6, 0.01, 3, 0.02, "difference", 0.5).size == 3 + 2 + 3
    assert len(JointLoop(40, 12.6, 0.01, 3).poles()) == 5


def test_the_warned_case_of_the_issue_is_unstable_and_stable_without_the_delay():
    """ω_n = 150 rad/s, ζ = 1, T = 5 ms: the loop is stable with d = 0 and unstable with d = 2."""
    assert JointLoop(150.0**2, 300.0, 0.005).stable
    assert not JointLoop(150.0**2, 300.0, 0.005, 2).stable


def test_simulate_warns_the_case_of_the_issue_before_it_runs(tmp_path, capsys):
    """`ctc simulate --wn 150 --zeta 1 --control-period 0.005 --delay-periods 2` warns before the run, naming ρ."""
    from ctc.cli import main

    out = tmp_path / "o"
    argv = ["simulate", "--wn", "150", "--zeta", "1", "--control-period", "0.005", "--duration", "0.5",
            "--out", str(out), "--no-figures"]  # fmt: skip
    main([*argv, "--delay-periods", "2"])
    err = capsys.readouterr().err.splitlines()
    warned = [i for i, line in enumerate(err) if "make the sampled loop unstable" in line]
    diverged = [i for i, line in enumerate(err) if "diverged" in line]
    assert len(warned) == 2 and "a delay of 2 periods" in err[warned[0]] and "1.448" in err[warned[0]]
    assert diverged and warned[-1] < diverged[0]
    main([*argv, "--force"])
    assert "make the sampled loop unstable" not in capsys.readouterr().err


def test_the_warning_sees_the_actuator_lag_and_the_velocity_filter():
    """Gains stable with the exact velocity and no lag are warned with a slow lag, and with a slow filter."""
    from ctc.analysis.loop import loop_warnings

    base = JointLoop(900.0, 40.0, 0.005)
    assert base.stable and loop_warnings([base], ["j"]) == []
    lagged = JointLoop(900.0, 40.0, 0.005, 0, 0.05)
    filtered = JointLoop.of(900.0, 40.0, 0.005, 0, 0.0, Sensor(velocity="difference", velocity_filter_hz=1.0))
    for loop, words in ((lagged, "actuator lag"), (filtered, "differenced velocity")):
        (line,) = loop_warnings([loop], ["j"])
        assert words in line and "spectral radius" in line


def test_bad_settings_are_refused_by_name():
    """A period ≤ 0, a negative delay or a filter gain outside (0, 1] is refused, naming the key."""
    from ctc.exceptions import InvalidConfig, InvalidGain

    with pytest.raises(InvalidConfig, match="control_period"):
        JointLoop(1.0, 1.0, 0.0)
    with pytest.raises(InvalidConfig, match="delay_periods"):
        JointLoop(1.0, 1.0, 0.01, -1)
    with pytest.raises(InvalidConfig, match="velocity_filter_hz"):
        JointLoop(1.0, 1.0, 0.01, 0, 0.0, "difference", 0.0)
    with pytest.raises(InvalidGain, match="kp"):
        JointLoop(float("nan"), 1.0, 0.01)


def test_the_gravity_stiffness_is_m_inverse_times_the_differenced_gravity(monkeypatch):
    """K_g = M⁻¹ ∂G/∂q equals M⁻¹ times central differences of pin.computeGeneralizedGravity (two-link arm).

    Both ways: Pinocchio's derivatives, and the differences of RNEA kept for mimic models (forced here).
    """
    import pinocchio as pin

    model = RobotSpec("two_link").load().model
    data = model.createData()
    q, h = np.array(Q_STAR), 1e-6
    gravity = pin.computeGeneralizedGravity
    cols = [(gravity(model, data, q + h * d) - gravity(model, data, q - h * d)) / (2 * h) for d in np.eye(2)]
    expected = np.linalg.solve(pin.crba(model, data, q), np.array(cols).T)
    assert np.allclose(gravity_stiffness(model, q), expected, rtol=1e-7, atol=1e-7)
    import ctc.joints

    monkeypatch.setattr(ctc.joints, "has_mimic_joints", lambda model: True)
    assert np.allclose(gravity_stiffness(model, q), expected, rtol=1e-6, atol=1e-6)


def test_a_robot_with_mimic_joints_gets_its_stiffness_by_differences(tmp_path):
    """On a mimic pair (whose derivative algorithms Pinocchio refuses) K_g comes from central differences of RNEA."""
    import pinocchio as pin
    from urdf_text import mimic_pair_arm

    path = tmp_path / "mimic.urdf"
    path.write_text(mimic_pair_arm(2.0, 0.0))
    robot = RobotSpec(str(path)).load()
    q = pin.neutral(robot.model)
    k = gravity_stiffness(robot.model, q)
    assert k.shape == (robot.nv, robot.nv) and np.all(np.isfinite(k))
