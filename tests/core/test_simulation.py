"""Closed-loop simulation: the paper run, sampled control, the integrator, eq. (5) and eqs. (8)–(13)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ctc.controller import ComputedTorque, Controller
from ctc.error_dynamics import free_response_peak, ideal_error_response, lyapunov, lyapunov_rate, valid_epsilon
from ctc.exceptions import InvalidSimulation, SimulationDiverged
from ctc.gains import Gains
from ctc.record.result import SimulationResult
from ctc.simulation import simulate
from ctc.trajectories import paper_trajectory
from ctc.two_link import closed_form
from ctc.two_link.params import TABLE1


class ZeroTorque(Controller):
    """A user-written controller: τ = 0 (the arm swings freely)."""

    kind = "zero"

    def torque(self, q, v, q_des, v_des, a_des):  # noqa: D102
        return np.zeros(self.robot.nv)


def _energy(robot, q, v) -> np.ndarray:
    """Kinetic + potential energy [J] along a record, from the closed form (independent of Pinocchio)."""
    p = TABLE1
    m = closed_form.mass_matrix(q)
    kinetic = 0.5 * np.einsum("ki,kij,kj->k", v, m, v)
    g = robot.gravity_magnitude
    z1 = -p.lc1 * np.cos(q[:, 0])
    z2 = -p.l1 * np.cos(q[:, 0]) - p.lc2 * np.cos(q[:, 0] + q[:, 1])
    return kinetic + g * (p.m1 * z1 + p.m2 * z2)


@pytest.fixture(scope="module")
def paper_run(two_link) -> SimulationResult:
    return simulate(two_link)


def test_paper_run_tracks_to_round_off(paper_run):
    """Exact model, matched start, continuous control: |e| ≤ 1e-9 rad over 10 s (paper: ~4e-3)."""
    assert paper_run.status == "completed"
    assert paper_run.steps == 10_000 and paper_run.t[-1] == pytest.approx(10.0)
    assert np.all(paper_run.max_abs_error() <= 1e-9)


def test_paper_run_stays_in_the_ranges_of_fig_2(paper_run):
    """q1 stays within [0, 1.5] rad and q2 within [0, 2] rad, as in the paper's Fig. 2."""
    assert paper_run.q[:, 0].min() >= -1e-9 and paper_run.q[:, 0].max() <= 1.5 + 1e-9
    assert paper_run.q[:, 1].min() >= -1e-9 and paper_run.q[:, 1].max() <= 2.0 + 1e-9


def test_paper_run_torques_are_gravity_dominated_like_fig_5(two_link, paper_run):
    """Peak torques are within 0–12 N m, and G(q) accounts for most of joint 1's torque."""
    peak = paper_run.max_abs_torque()
    assert 5.0 <= peak[0] <= 12.0 and peak[1] <= 12.0
    g = closed_form.gravity_vector(paper_run.q)
    residual = np.linalg.norm(paper_run.tau[:, 0] - g[:, 0]) / np.linalg.norm(paper_run.tau[:, 0])
    assert residual < 0.35


def test_sampled_control_error_grows_linearly_with_the_period(two_link):
    """Zero-order hold: max error ∝ control period (1, 2, 5, 10 ms), ~1e-3 rad at 1 ms."""
    periods = np.array([1e-3, 2e-3, 5e-3, 1e-2])
    errors = np.array([simulate(two_link, control_period=p).max_abs_error().max() for p in periods])
    slope = errors / periods
    assert 2e-4 <= errors[0] <= 3e-3
    assert np.max(slope) / np.min(slope) < 1.25
    assert np.all(np.diff(errors) > 0)


def test_control_period_equal_to_the_step_differs_from_continuous(two_link):
    """Sampled at dt holds τ over the RK4 stages, so it is not the continuous run."""
    continuous = simulate(two_link, duration=1.0)
    sampled = simulate(two_link, duration=1.0, control_period=1e-3)
    assert sampled.info.control_mode == "sampled" and continuous.info.control_mode == "continuous"
    assert np.max(np.abs(sampled.e)) > 1e3 * np.max(np.abs(continuous.e))


def test_free_swing_conserves_energy(two_link):
    """τ = 0: mechanical energy drifts by < 1e-6 of the swing's peak kinetic energy over 10 s at 1 ms."""
    run = simulate(two_link, ZeroTorque(two_link, Gains.from_values(1, 1, 2)), q0=[1.0, -0.5], v0=[0.0, 0.0])
    energy = _energy(two_link, run.q, run.v)
    kinetic = 0.5 * np.einsum("ki,kij,kj->k", run.v, closed_form.mass_matrix(run.q), run.v)
    assert kinetic.max() > 1.0  # the arm really swings
    assert np.max(np.abs(energy - energy[0])) / kinetic.max() < 1e-6


def test_rk4_converges_with_order_four(two_link):
    """Halving the step divides the final-state error by ≈ 16 (order 4)."""
    ctrl = ZeroTorque(two_link, Gains.from_values(1, 1, 2))

    def final(dt):
        r = simulate(two_link, ctrl, duration=1.0, dt=dt, q0=[2.0, 1.0], v0=[0.0, 3.0])
        return np.concatenate([r.q[-1], r.v[-1]])

    ref = final(1e-4 / 2)
    e1, e2 = np.linalg.norm(final(4e-3) - ref), np.linalg.norm(final(2e-3) - ref)
    order = np.log2(e1 / e2)
    assert 3.7 <= order <= 4.3


def test_initial_error_converges_as_eq_5_predicts(two_link):
    """Off by 0.1 rad at start, the full nonlinear arm's e(t) follows eq. (5) within 1e-6 rad."""
    run = simulate(two_link, initial_error=0.1, duration=3.0)
    assert np.allclose(run.e[0], -0.1) and np.allclose(run.e_dot[0], 0.0)
    kp, kd = np.diag([40.0, 40.0]), np.diag([12.6, 12.6])
    e_ideal, _ = ideal_error_response(kp, kd, run.e[0], run.e_dot[0], run.t)
    assert np.max(np.abs(run.e - e_ideal)) <= 1e-6
    assert np.max(np.abs(run.e[-1])) < 1e-6


def test_ideal_response_matches_the_textbook_critically_damped_solution():
    """For ζ = 1 (K_d² = 4 K_p) eq. (5) gives e(t) = e0 (1 + ω t) exp(−ω t)."""
    wn = 6.0
    t = np.linspace(0, 2, 201)
    e, _ = ideal_error_response([[wn**2]], [[2 * wn]], [0.3], [0.0], t)
    assert np.allclose(e[:, 0], 0.3 * (1 + wn * t) * np.exp(-wn * t), atol=1e-13)


@pytest.mark.parametrize("zeta", [1.0, 1.0 - 5e-13, 1.0 + 1e-7, 1.3, 4.0, 50.0])
def test_the_free_responses_peak_is_the_exact_solutions(zeta):
    """The peak of |e_h| over the rows (diagonal gains, ζ ≥ 1 to round-off) is the exact solution's, to 40 digits.

    The exact solution is written here from its poles in mpmath (critically damped: e^{λt}(e₀ + t(ė₀ − λe₀)));
    the matrix exponential's response agrees too, less closely (its 1 000 products round).
    """
    import mpmath as mp

    mp.mp.dps = 40
    rng = np.random.default_rng(int(zeta * 1e6) % 2**32)
    t = np.arange(1001) * 1e-3
    for _ in range(5):
        kp = rng.uniform(1.0, 400.0, 2)
        kd = 2.0 * zeta * np.sqrt(kp)
        e0, ed0 = rng.normal(size=2), 5.0 * rng.normal(size=2)
        got = free_response_peak(kp, kd, e0, ed0, t)
        for i in range(2):
            disc = mp.mpf(kd[i]) ** 2 - 4 * mp.mpf(kp[i])
            lam = -mp.mpf(kd[i]) / 2
            if disc <= 0:  # critically damped (within the round-off the bound allows)
                peak = max(abs(mp.e ** (lam * tt) * (e0[i] + tt * (ed0[i] - lam * e0[i]))) for tt in map(mp.mpf, t))
            else:
                l1, l2 = lam + mp.sqrt(disc) / 2, lam - mp.sqrt(disc) / 2
                a = (ed0[i] - l2 * e0[i]) / (l1 - l2)
                peak = max(abs(a * mp.e ** (l1 * tt) + (e0[i] - a) * mp.e ** (l2 * tt)) for tt in map(mp.mpf, t))
            assert abs(got[i] - float(peak)) <= 1e-14 * float(peak)
        by_expm = np.max(np.abs(ideal_error_response(np.diag(kp), np.diag(kd), e0, ed0, t)[0]), axis=0)
        np.testing.assert_allclose(got, by_expm, rtol=1e-11)


def test_lyapunov_function_decreases_along_a_run(two_link):
    """V of eq. (11), ε chosen by eq. (8), is non-increasing, and its slope matches eq. (13)."""
    run = simulate(two_link, initial_error=0.2, duration=2.0)
    kp, kd = np.diag([40.0, 40.0]), np.diag([12.6, 12.6])
    eps = valid_epsilon(kp, kd)
    assert 0 < eps < np.min(np.linalg.eigvalsh(kd))
    assert np.min(np.linalg.eigvalsh(kp + eps * kd - eps**2 * np.eye(2))) > 0
    v = lyapunov(run.e, run.e_dot, kp, kd, eps)
    assert np.all(np.diff(v) <= 1e-12 * v[0])
    slope = np.gradient(v, run.t)
    predicted = lyapunov_rate(run.e, run.e_dot, kp, kd, eps)
    assert np.max(np.abs(slope[1:-1] - predicted[1:-1])) <= 1e-3 * np.max(np.abs(predicted))


def test_controller_and_plant_use_separate_models(two_link):
    """A controller built on a mismatched model (m2 + 20 %) no longer tracks to round-off."""
    model = two_link.model.copy()
    inertia = model.inertias[2]
    model.inertias[2] = pin.Inertia(inertia.mass * 1.2, inertia.lever, inertia.inertia)
    from dataclasses import replace

    wrong = ComputedTorque(replace(two_link, model=model), Gains.from_values(40, 12.6, 2))
    run = simulate(two_link, wrong, duration=2.0)
    assert run.max_abs_error().max() > 1e-4


def test_desired_motion_is_recorded(two_link, paper_run):
    """q_des, q̇_des, q̈_d in the record are the trajectory's values at the record times."""
    s = paper_trajectory().sample(paper_run.t)
    assert np.allclose(paper_run.q_des, s.q, atol=1e-15)
    assert np.allclose(paper_run.a_des, s.a, atol=1e-15)


def test_record_round_trips_through_csv(tmp_path, paper_run):
    """record.csv holds every column with units and reads back to the same arrays."""
    path = tmp_path / "record.csv"
    path.write_text(paper_run.to_csv_text())
    header = path.read_text().splitlines()[0]
    assert "t [s]" in header and "tau_joint1 [N m]" in header and "e_dot_joint2 [rad/s]" in header
    back = SimulationResult.from_csv(path)
    for name in ("t", "q", "v", "q_des", "v_des", "a_des", "tau", "e", "e_dot"):
        assert np.array_equal(getattr(back, name), getattr(paper_run, name)), name


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"duration": -1.0}, "duration"),
        ({"duration": 1.0005}, "whole number of steps"),
        ({"control_period": 1.5e-3}, "multiple"),
        ({"control_period": -1e-3}, "control_period"),
        ({"q0": [0.0]}, "initial state"),
    ],
)
def test_bad_settings_are_refused(two_link, kwargs, message):
    """Non-positive or non-finite steps, odd periods and wrong initial states raise InvalidSimulation."""
    with pytest.raises(InvalidSimulation, match=message):
        simulate(two_link, **kwargs)


def test_divergence_stops_with_the_partial_record(two_link):
    """K_p = 1e6 with a 10 ms hold diverges: a clear error, and the record up to that point."""
    stiff = ComputedTorque(two_link, Gains.from_values(1e6, 2e3, 2))
    with pytest.raises(SimulationDiverged, match="diverged at t =") as info:
        simulate(two_link, stiff, control_period=1e-2, duration=5.0)
    partial = info.value.result
    assert partial.status == "diverged" and 0 < len(partial.t) < 5001
    assert np.all(np.isfinite(partial.q)) and np.all(np.isfinite(partial.tau))
    assert info.value.time == pytest.approx(len(partial.t) * 1e-3)


def _measured_specs(t: np.ndarray, e: np.ndarray) -> tuple[float, float]:
    """Overshoot [%] and 2 % settling time [s] of y = 1 − e/e(0), read off a simulated record."""
    y = 1.0 - e / e[0]
    overshoot = max(0.0, 100.0 * (y.max() - 1.0))
    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    k = outside[-1]  # last sample outside the band; interpolate the crossing
    a, b = abs(y[k] - 1.0) - 0.02, abs(y[k + 1] - 1.0) - 0.02
    return overshoot, t[k] + (t[k + 1] - t[k]) * a / (a - b)


@pytest.mark.parametrize(("overshoot", "settling"), [(10.0, 1.0), (4.0, 0.6), (25.0, 2.0)])
def test_simulated_step_meets_the_gains_specs(two_link, overshoot, settling):
    """Gains from (overshoot, settling time): the nonlinear arm's initial-error response meets both within 1 %."""
    from ctc.gains import gains_from_overshoot_settling

    gains = gains_from_overshoot_settling(overshoot, settling).to_gains(2)
    run = simulate(two_link, ComputedTorque(two_link, gains), initial_error=0.1, duration=3 * settling, dt=2e-4)
    for j in range(2):
        measured_os, measured_ts = _measured_specs(run.t, run.e[:, j])
        assert measured_os == pytest.approx(overshoot, rel=0.01)
        assert measured_ts == pytest.approx(settling, rel=0.01)


def test_the_error_bound_holds_where_it_is_reported_and_is_not_reported_under_sampled_control(two_link):
    """Random payloads, gains (ζ ≥ 1), motions and starts: measured max |e| ≤ the bound (continuous control).

    Under sampled control no bound is reported (the rows at the samples do not see the hold's error).
    """
    import ctc
    from ctc.trajectories import Quintic

    rng = np.random.default_rng(7)
    reported = 0
    for _ in range(12):
        plant = ctc.build_plant(two_link, payload=[ctc.Payload("link2", rng.uniform(0, 1.5), (0, 0, -0.2))])
        ctrl = ctc.make_controller("ctc", two_link, ctc.gains_from_wn_zeta(rng.uniform(3, 15), rng.uniform(1, 2)))
        motion = Quintic(q_start=[0.0, 0.0], q_end=list(rng.uniform(-1, 1, 2)), duration=rng.uniform(0.5, 1.5))
        start = rng.uniform(0, 0.05)
        for period in (None, 0.002):
            result = ctc.simulate(plant, ctrl, motion, duration=1.5, control_period=period, initial_error=start)
            bound = result.info.error_bound_rad
            if period is not None:
                assert bound is None
                continue
            assert bound is not None
            reported += 1
            assert np.all(result.max_abs_error() <= np.array(bound) * (1 + 1e-9) + 1e-15)
    assert reported == 12
