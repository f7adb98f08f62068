"""Identification: regressor, base parameters, least squares, consistent fit, data files, outputs.

Known answers come from the robots' own URDF parameters (exact torques of known motions, or
closed-loop records whose plant acceleration is ABA at each row).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from identification_data import exact_data, multisine, plant_acceleration

from ctc.checks.suite import check_robot
from ctc.controller import ComputedTorque
from ctc.exceptions import InvalidConfig, InvalidData, NotIdentifiable
from ctc.gains import Gains
from ctc.identification.base_parameters import base_parameters, numeric_rank
from ctc.identification.consistent import is_consistent, theta_of
from ctc.identification.data import IdentificationData, parse_columns, read_data, to_configurations
from ctc.identification.identify import identify
from ctc.identification.least_squares import fit
from ctc.identification.output import identify_to_folder, summary_text
from ctc.identification.payload import identify_payload
from ctc.plant.friction import Friction
from ctc.plant.payload import Payload, with_payloads
from ctc.plant.perturb import dynamic_parameters as parameters_of
from ctc.plant.perturb import pseudo_inertia
from ctc.regressor import FrictionColumns, Regressor, random_states
from ctc.robot import load_robot
from ctc.simulation import simulate

PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


@pytest.fixture(scope="module")
def robots():
    """The regressor test robots: the paper's arm, ur5, panda (fingers locked), a continuous-joint pendulum."""
    return {
        "two_link": load_robot("two_link"),
        "ur5": load_robot("ur5"),
        "panda": load_robot("panda", lock=PANDA_FINGERS),
        "double_pendulum_continuous": load_robot("double_pendulum_continuous"),
    }


def closed_loop_data(robot, seed: int, duration: float = 10.0, noise: float = 0.0, noise_seed: int = 0):
    """A closed-loop run (computed torque, paper gains) of a multisine, with a = ABA(q, v, τ) per row."""
    controller = ComputedTorque(robot.copy(), Gains.from_values(40.0, 12.6, robot.nv))
    result = simulate(robot, controller, multisine(robot.nv, seed, amplitude=0.4), duration=duration, dt=1e-3)
    tau = result.tau + noise * np.random.default_rng(noise_seed).standard_normal(result.tau.shape)
    return IdentificationData.from_arrays(
        robot, result.q, result.v, plant_acceleration(robot, result), tau, t=result.t, source=f"closed loop {seed}"
    )


# ---------------------------------------------------------------- regressor


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda", "double_pendulum_continuous"])
def test_regressor_times_urdf_parameters_is_rnea(robots, name):
    """Y(q, v, a) Φ_URDF = RNEA(q, v, a) on 20 random states, to 1e-12 relative."""
    robot = robots[name]
    reg = Regressor(robot)
    q, v, a = random_states(robot, 20, np.random.default_rng(3))
    data = robot.model.createData()
    for k in range(20):
        ref = pin.rnea(robot.model, data, q[k], v[k], a[k])
        got = reg.standard(q[k], v[k], a[k]) @ reg.nominal() + reg.known_torque(a[k])
        assert np.max(np.abs(got - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda", "double_pendulum_continuous"])
def test_slotine_li_regressor_is_m_qr_plus_c_vr_plus_g(robots, name):
    """‖Y(q, q̇, q̇_r, q̈_r) Φ − (M q̈_r + C(q, q̇) q̇_r + G)‖ ≤ 1e-12 (relative to 1 + ‖ref‖) on random states."""
    robot = robots[name]
    reg = Regressor(robot)
    rng = np.random.default_rng(11)
    q, v, a_r = random_states(robot, 25, rng)
    data = robot.model.createData()
    for k in range(25):
        v_r = rng.standard_normal(robot.nv)
        m = pin.crba(robot.model, data, q[k])
        c = pin.computeCoriolisMatrix(robot.model, data, q[k], v[k])
        g = pin.computeGeneralizedGravity(robot.model, data, q[k])
        ref = m @ a_r[k] + c @ v_r + g
        got = reg.mixed(q[k], v[k], v_r, a_r[k]) @ reg.nominal() + reg.known_torque(a_r[k])
        assert np.linalg.norm(got - ref) <= 1e-12 * (1.0 + np.linalg.norm(ref))


def test_pinocchio_coriolis_is_christoffel_symmetric(robots):
    """The premise of the polarisation: C(q, v) w = C(q, w) v (to 1e-13 relative) on the panda."""
    robot = robots["panda"]
    rng = np.random.default_rng(5)
    data = robot.model.createData()
    q, v, w = random_states(robot, 20, rng)
    for k in range(20):
        left = pin.computeCoriolisMatrix(robot.model, data, q[k], v[k]) @ w[k]
        right = pin.computeCoriolisMatrix(robot.model, data, q[k], w[k]) @ v[k]
        assert np.linalg.norm(left - right) <= 1e-13 * (1.0 + np.linalg.norm(left))


def test_friction_columns_are_the_plant_friction(two_link):
    """Viscous and Coulomb columns times (F_v, F_c) equal ctc.plant.friction's F(q̇) at the same ε (to 1e-15)."""
    fric = Friction(np.array([0.3, 0.2]), np.array([0.5, 0.4]), smoothing=2e-3)
    cols = FrictionColumns(("coulomb", "viscous"), smoothing=2e-3)
    assert cols.kinds == ("viscous", "coulomb")
    v = np.random.default_rng(0).normal(0, 0.01, (50, 2))
    got = cols.columns(v) @ np.concatenate([fric.viscous, fric.coulomb])
    assert np.max(np.abs(got - fric.force(v))) <= 1e-15
    assert cols.names(two_link.dof_names) == ["fv_joint1", "fv_joint2", "fc_joint1", "fc_joint2"]


def test_unknown_friction_column_is_refused():
    """A friction kind that is not viscous, coulomb or offset raises InvalidConfig listing the valid ones."""
    with pytest.raises(InvalidConfig, match="valid: viscous, coulomb, offset"):
        FrictionColumns(("stiction",))


# ---------------------------------------------------------------- base parameters


def test_two_link_has_the_six_documented_base_parameters(two_link):
    """The paper's arm: 6 base parameters of 20, grouped as documented (m2 into link 1 with l1 = 0.26 m)."""
    base = base_parameters(Regressor(two_link))
    assert base.size == base.rank == 6
    assert base.expressions == [
        "mx_link1",
        "mz_link1 - 0.26*m_link2",
        "Iyy_link1 + 0.0676*m_link2",
        "mx_link2",
        "mz_link2",
        "Iyy_link2",
    ]
    assert "m_link1" in base.unidentifiable and "Izz_link2" in base.unidentifiable


def test_panda_has_43_base_parameters(robots):
    """The panda arm (7 joints, fingers locked) has 43 base inertial parameters, as published (Gaz et al. 2019)."""
    assert base_parameters(Regressor(robots["panda"])).size == 43


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda", "double_pendulum_continuous"])
def test_base_regressor_gives_the_same_torques(robots, name):
    """Y Φ = Y_b (K Φ) for a random Φ on states not used to find the base (to 1e-12 relative)."""
    robot = robots[name]
    reg = Regressor(robot, FrictionColumns(("viscous", "coulomb", "offset")))
    base = base_parameters(reg)
    q, v, a = random_states(robot, 30, np.random.default_rng(99))
    w = reg.stacked(q, v, a)
    phi = np.random.default_rng(1).standard_normal(reg.size)
    ref = w @ phi
    assert np.max(np.abs(base.reduce(w) @ base.of(phi) - ref)) <= 1e-12 * np.max(np.abs(ref))
    assert base.size == numeric_rank(w)


# ---------------------------------------------------------------- exact recovery


@pytest.fixture(scope="module")
def noise_free(two_link):
    """Identification of the paper's arm from a noise-free closed-loop run (plant acceleration recorded)."""
    return identify(closed_loop_data(two_link, seed=3), two_link)


def test_noise_free_base_parameters_equal_the_true_ones(noise_free):
    """Noise-free simulated data: every base parameter equals K Φ_URDF to 1e-8 relative (of ‖Φ_b‖ for zeros)."""
    true = noise_free.nominal
    scale = np.where(true != 0, np.abs(true), np.linalg.norm(true))
    assert np.max(np.abs(noise_free.values - true) / scale) <= 1e-8


def test_noise_free_numeric_rank_is_the_base_count(noise_free):
    """The data's stacked base regressor has numeric rank 6 = the number of base parameters."""
    assert noise_free.rank == noise_free.base.size == 6
    assert noise_free.cond < 1e3


def test_noise_free_held_out_torque_is_exact(noise_free, two_link):
    """On another closed-loop run, the predicted torque equals the recorded one to 1e-8 relative."""
    held_out = closed_loop_data(two_link, seed=8)
    assert noise_free.validate(held_out).relative_rms <= 1e-8


def test_consistent_fit_reproduces_exact_base_parameters(noise_free):
    """On noise-free data the consistent fit's base parameters equal the least-squares ones to 1e-8 relative."""
    cons = noise_free.consistent
    assert cons is not None and cons.success
    assert np.max(np.abs(cons.base - noise_free.values)) <= 1e-8 * np.max(np.abs(noise_free.values))


# ---------------------------------------------------------------- noise: RMS, intervals, WLS


def test_held_out_torque_rms_matches_the_noise(two_link):
    """With torque noise σ = 0.05 N m, the held-out prediction RMS is within 10 % of σ on every joint."""
    sigma = 0.05
    ident = identify(exact_data(two_link, 1, noise=sigma, noise_seed=1), two_link, consistent=False)
    val = ident.validate(exact_data(two_link, 2, noise=sigma, noise_seed=2))
    assert np.all(np.abs(val.rms - sigma) <= 0.1 * sigma)


@pytest.mark.slow
def test_95_percent_intervals_cover_the_truth_95_percent_of_the_time(two_link):
    """Over 200 seeded noise draws (σ = 0.05 N m), the 95 % intervals hold the true value 93–97 % of the time."""
    first = identify(exact_data(two_link, 1, dt=0.02), two_link, consistent=False)
    w = first.base.reduce(first.regressor.stacked(first.data.q, first.data.v, first.data.a))
    clean = first.data.tau.ravel()
    covered = []
    for draw in range(200):
        y = clean + 0.05 * np.random.default_rng(draw).standard_normal(clean.shape)
        lo_hi = fit(w, y, two_link.nv).intervals(0.95)
        covered.append((lo_hi[:, 0] <= first.nominal) & (first.nominal <= lo_hi[:, 1]))
    rate = np.mean(covered, axis=0)  # (6,) per parameter
    assert 0.93 <= float(np.mean(rate)) <= 0.97
    assert np.all((rate >= 0.9) & (rate <= 0.99))


def test_wls_estimates_the_noise_of_each_joint(two_link):
    """With σ = (0.2, 0.02) N m, WLS estimates each joint's σ within 5 % and halves link 2's standard errors."""
    sigma = np.array([0.2, 0.02])
    data = exact_data(two_link, 1, noise=sigma, noise_seed=4)
    wls = identify(data, two_link, method="wls", consistent=False)
    ols = identify(data, two_link, method="ols", consistent=False)
    assert np.all(np.abs(wls.fit.noise_std - sigma) <= 0.05 * sigma)
    link2 = [i for i, n in enumerate(wls.names) if n.endswith("link2")]
    assert np.all(wls.std_errors[link2] <= 0.5 * ols.std_errors[link2])


def test_static_poses_do_not_identify_the_inertias(two_link):
    """Poses held still (v = a = 0) show gravity only: NotIdentifiable, rank 4 of 6, naming an inertia."""
    data = exact_data(two_link, 1)
    zero = np.zeros_like(data.v)
    tau = np.array([pin.computeGeneralizedGravity(two_link.model, two_link.data(), q) for q in data.q])
    with pytest.raises(NotIdentifiable, match="4 of the 6 base parameters") as err:
        identify({"q": data.q, "v": zero, "a": zero, "tau": tau}, two_link)
    assert isinstance(err.value, ValueError) and err.value.rank == 4
    assert any(name.startswith("Iyy") for name in err.value.parameters)


# ---------------------------------------------------------------- friction, payload


def test_friction_is_recovered_noise_free(two_link):
    """A plant with F_v = (0.3, 0.2), F_c = (0.5, 0.4) (ε = 1 mm/s): both recovered to 1e-6 relative."""
    fric = Friction(np.array([0.3, 0.2]), np.array([0.5, 0.4]))
    ident = identify(exact_data(two_link, 1, dt=0.002, friction=fric), two_link, friction="viscous,coulomb")
    values = dict(zip(ident.names, ident.values, strict=True))
    got = np.array([values[f"{p}_joint{i}"] for p in ("fv", "fc") for i in (1, 2)])
    true = np.concatenate([fric.viscous, fric.coulomb])
    assert np.max(np.abs(got - true) / true) <= 1e-6
    viscous, coulomb, _ = ident.friction_coefficients()
    np.testing.assert_allclose(np.concatenate([viscous, coulomb]), true, rtol=1e-6)


def test_payload_mass_and_com_are_recovered(two_link):
    """A 0.5 kg payload at (0.01, 0.02, 0.03) m on the tool: mass and the in-plane com to 1e-8; c_y not identifiable."""
    payload = Payload(**{"link": "tool", "mass": 0.5, "com": (0.01, 0.02, 0.03)})
    plant = with_payloads(two_link.model, [payload])
    est = identify_payload(exact_data(two_link, 1, model=plant), two_link, "tool")
    assert abs(est.mass - 0.5) <= 1e-8 * 0.5
    assert abs(est.com[0] - 0.01) <= 1e-8 and abs(est.com[2] - 0.03) <= 1e-8
    assert np.isnan(est.com[1])  # planar motion about y: m·c_y never enters


# ---------------------------------------------------------------- consistent fit, URDF, control


def test_log_cholesky_round_trip():
    """θ_of then back gives the same pseudo-inertia (1e-12) for a rod-like body; J ⪰ 0 ⇔ consistent."""
    params = pin.Inertia(2.0, np.array([0.1, -0.05, 0.2]), np.diag([0.03, 0.025, 0.01])).toDynamicParameters()
    j = pseudo_inertia(params)
    from ctc.identification.consistent import cholesky_factor

    u = cholesky_factor(theta_of(j))
    np.testing.assert_allclose(parameters_of(u @ u.T), params, atol=1e-12)
    assert is_consistent(params)
    bad = params.copy()
    bad[9] = 10.0  # Izz larger than Ixx + Iyy about the com: violates the triangle inequality
    assert not is_consistent(bad)


def test_consistent_fit_is_physical_when_least_squares_is_not(two_link):
    """A wrong nominal prior (link 2 mass 0.1 kg) and noise: the consistent bodies still satisfy J ⪰ 0."""
    wrong = two_link.model.copy()
    wrong.inertias[2] = pin.Inertia(0.1, np.array([0.0, 0.0, -0.3]), np.diag([1e-4, 1e-4, 1e-5]))
    import dataclasses

    prior_robot = dataclasses.replace(two_link, model=wrong)
    ident = identify(exact_data(two_link, 1, noise=0.05, noise_seed=3), prior_robot)
    for b in range(2):
        assert is_consistent(ident.consistent.standard[10 * b : 10 * b + 10])
    assert ident.consistent.misfit <= 3.0  # within 3 standard errors of the OLS base parameters


def test_identified_urdf_passes_check_and_gives_the_identified_dynamics(noise_free, tmp_path, two_link):
    """identified.urdf passes ctc check and, loaded with |g| = 9.8, predicts the identified torques (1e-9 rel)."""
    path = noise_free.to_urdf(tmp_path / "identified.urdf")
    robot = load_robot(path, gravity=9.8)
    assert check_robot(robot, samples=50).passed
    q, v, a = random_states(two_link, 10, np.random.default_rng(0))
    ref = noise_free.predict(q, v, a)
    got = np.array([pin.rnea(robot.model, robot.data(), *x) for x in zip(q, v, a, strict=True)])
    assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref))


def test_identified_urdf_of_friction_writes_dynamics(two_link, tmp_path):
    """With friction identified, identified.urdf's <dynamics damping friction> hold F_v and F_c (1e-6 rel)."""
    fric = Friction(np.array([0.3, 0.2]), np.array([0.5, 0.4]))
    ident = identify(exact_data(two_link, 1, dt=0.002, friction=fric), two_link, friction=("viscous", "coulomb"))
    robot = load_robot(ident.to_urdf(tmp_path / "f.urdf"), gravity=9.8)
    np.testing.assert_allclose(robot.model.damping, fric.viscous, rtol=1e-6)
    np.testing.assert_allclose(robot.model.friction, fric.coulomb, rtol=1e-6)


def test_locked_links_stay_in_the_urdf_and_the_dynamics_match(tmp_path):
    """joint2 locked (nv = 1): identified.urdf keeps link2 as the fixed part; reloaded locked, same torques (1e-9)."""
    robot = load_robot("two_link", lock=("joint2",))
    ident = identify(exact_data(robot, 1, noise=0.01, noise_seed=2), robot)
    back = load_robot(ident.to_urdf(tmp_path / "locked.urdf"), gravity=9.8, lock=("joint2",))
    assert back.model.inertias[1].mass == pytest.approx(ident.consistent.standard[0], rel=1e-12)
    unlocked = load_robot(tmp_path / "locked.urdf", gravity=9.8)
    assert unlocked.model.inertias[2].mass == pytest.approx(2.0458)  # link2's URDF inertial, untouched
    q, v, a = random_states(robot, 10, np.random.default_rng(0))
    ref = ident.predict(q, v, a, consistent=True)
    got = np.array([pin.rnea(back.model, back.data(), *x) for x in zip(q, v, a, strict=True)])
    assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref))


@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test_computed_torque_with_the_identified_model_tracks_as_well_as_with_the_true_one(two_link, noise):
    """CTC with a model identified from a run (torque noise 0 or 1 mN m) tracks within 1.1× of the true model's max |e|.

    Held-out multisine, controller sampled at 1 ms, every joint.
    """
    ident = identify(closed_loop_data(two_link, seed=3, noise=noise, noise_seed=5), two_link)
    gains = Gains.from_values(40.0, 12.6, two_link.nv)
    held_out = multisine(two_link.nv, 7, amplitude=0.4)
    runs = [
        simulate(two_link, ComputedTorque(model, gains), held_out, duration=10.0, control_period=1e-3)
        for model in (two_link.copy(), ident.identified_robot())
    ]
    ratio = runs[1].max_abs_error() / runs[0].max_abs_error()
    assert np.all(ratio <= 1.1)


# ---------------------------------------------------------------- data files


def write_csv(path, header, table):
    """A CSV with the given header names and rows."""
    np.savetxt(path, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    return path


def test_csv_with_positions_and_torques_only_is_identified_by_filtering(two_link, tmp_path):
    """A 1 kHz CSV of t, positions and torques only: filtered derivatives give the base parameters to 1e-4."""
    data = exact_data(two_link, 1, dt=1e-3)
    header = ["time [s]", "pos_joint1", "pos_joint2", "effort_joint1", "effort_joint2"]
    path = write_csv(tmp_path / "real_robot.csv", header, np.column_stack([data.t, data.q, data.tau]))
    ident = identify(path, two_link, consistent=False)
    assert ident.data.derivatives.startswith("filtered") and ident.data.cutoff_hz > 0
    true = ident.nominal
    scale = np.where(true != 0, np.abs(true), np.linalg.norm(true))
    assert np.max(np.abs(ident.values - true) / scale) <= 1e-4


def test_the_cutoff_given_is_the_cutoff_used_for_a_csv_and_by_the_cli(two_link, tmp_path, capsys):
    """cutoff_hz / --cutoff reaches the filter of a CSV (it was dropped: the default stood whatever was given)."""
    data = exact_data(two_link, 1, dt=1e-3)
    header = ["time [s]", "pos_joint1", "pos_joint2", "effort_joint1", "effort_joint2"]
    path = write_csv(tmp_path / "log.csv", header, np.column_stack([data.t, data.q, data.tau]))
    default = read_data(path, two_link).cutoff_hz
    given = read_data(path, two_link, cutoff_hz=3.5)
    assert given.cutoff_hz == 3.5 != default and "cut-off 3.5 Hz" in given.derivatives
    assert identify(path, two_link, consistent=False, cutoff_hz=3.5).data.cutoff_hz == 3.5
    from ctc.cli import main

    out = tmp_path / "out"
    argv = ["identify", str(path), "--out", str(out), "--cutoff", "3.5", "--no-figures", "--no-consistent"]
    assert main(argv) == 0
    assert json.loads((out / "identified.json").read_text())["data"]["cutoff_hz"] == 3.5


def test_run_folder_with_recorded_accelerations_is_exact(two_link, tmp_path):
    """A run folder whose record.csv has a_* columns is identified without filtering, exactly (1e-8)."""
    data = closed_loop_data(two_link, seed=3, duration=5.0)
    names = two_link.dof_names
    header = ["t [s]", *(f"q_{n} [rad]" for n in names), *(f"v_{n} [rad/s]" for n in names)]
    header += [*(f"a_des_{n} [rad/s^2]" for n in names), *(f"tau_{n} [N m]" for n in names)]
    header += [f"a_{n} [rad/s^2]" for n in names]
    table = np.column_stack([data.t, data.q, data.v, np.zeros_like(data.a), data.tau, data.a])
    write_csv(tmp_path / "record.csv", header, table)
    ident = identify(tmp_path, two_link, consistent=False)
    assert ident.data.derivatives == "recorded"
    scale = np.where(ident.nominal != 0, np.abs(ident.nominal), np.linalg.norm(ident.nominal))
    assert np.max(np.abs(ident.values - ident.nominal) / scale) <= 1e-8


def test_columns_mapping_reads_other_names(two_link, tmp_path):
    """--columns q=enc_{},tau=cur_{},t=stamp maps a file's own names to the robot's joints."""
    data = exact_data(two_link, 1, duration=2.0)
    header = ["stamp", "enc_joint1", "enc_joint2", "cur_joint1", "cur_joint2", "v_joint1", "v_joint2"]
    header += ["a_joint1", "a_joint2"]
    path = write_csv(tmp_path / "x.csv", header, np.column_stack([data.t, data.q, data.tau, data.v, data.a]))
    read = read_data(path, two_link, columns=parse_columns("q=enc_{},tau=cur_{},t=stamp"))
    np.testing.assert_array_equal(read.tau, data.tau)
    assert read.derivatives == "recorded"


def test_missing_torque_column_names_the_joint_and_the_file(two_link, tmp_path):
    """A CSV without a torque column for joint2 raises InvalidData naming the file, the column and the joint."""
    table = np.column_stack([np.arange(30.0), np.ones((30, 3))])
    path = write_csv(tmp_path / "bad.csv", ["t", "q_joint1", "q_joint2", "tau_joint1"], table)
    with pytest.raises(InvalidData, match="no torque column for joint 'joint2'") as err:
        read_data(path, two_link)
    assert err.value.joint == "joint2" and err.value.column == "tau_joint2" and str(path) in str(err.value)


def test_time_that_does_not_increase_is_refused(two_link, tmp_path):
    """Time going back at a row raises InvalidData naming the row."""
    table = np.column_stack([np.r_[0.0, 1.0, 0.5], np.ones((3, 4))])
    path = write_csv(tmp_path / "t.csv", ["t", "q_joint1", "q_joint2", "tau_joint1", "tau_joint2"], table)
    with pytest.raises(InvalidData, match="time does not increase at row 2"):
        read_data(path, two_link)


def test_continuous_joint_angles_are_unwrapped(robots, tmp_path):
    """A continuous joint turning 3 full turns: its cos/sin record gives the filtered speed to 1e-3 rad/s."""
    robot = robots["double_pendulum_continuous"]
    t = np.arange(0.0, 6.0, 1e-3)
    x = np.column_stack([np.pi * t, 0.2 * np.sin(t)])  # joint 1 turns at π rad/s
    header = ["t", *(f"q_{n}" for n in robot.dof_names), *(f"tau_{n}" for n in robot.dof_names)]
    path = write_csv(tmp_path / "turns.csv", header, np.column_stack([t, x, np.zeros_like(x)]))
    data = read_data(path, robot)  # joint angles and torques only: filtered derivatives
    assert data.derivatives.startswith("filtered")
    assert data.q.shape[1] == 4
    assert np.max(np.abs(data.v[:, 0] - np.pi)) <= 1e-3
    assert to_configurations(robot, x).shape == (len(t), 4)


# ---------------------------------------------------------------- outputs


def test_output_folder_holds_json_urdf_and_figures(two_link, tmp_path):
    """The output folder holds identified.json (names, values, errors, nominal values), identified.urdf, figures."""
    fitting = exact_data(two_link, 1, noise=0.02, noise_seed=1)
    held_out = exact_data(two_link, 2, noise=0.02, noise_seed=2)
    ident, val = identify_to_folder(fitting, two_link, tmp_path / "out", validate=held_out)
    out = tmp_path / "out"
    doc = json.loads((out / "identified.json").read_text())
    assert doc["base_parameters"] == 6 and doc["rank"] == 6 and doc["cond"] == pytest.approx(ident.cond)
    first = doc["parameters"][1]
    assert first["expression"] == "mz_link1 - 0.26*m_link2"
    assert set(first) >= {"name", "value", "std_error", "interval", "nominal", "relative_error"}
    assert doc["validation"]["rms_total_nm"] == pytest.approx(val.rms_total)
    for name in ("identified.urdf", "torque_fit.png", "residuals.png", "parameters.png", "torque_validation.png"):
        assert (out / name).stat().st_size > 0
    text = summary_text(ident, val)
    assert "cond(W)" in text and "validation on" in text


def test_import_ctc_does_not_load_scipy():
    """Importing ctc does not load scipy (the identify extra): it is imported when identification runs."""
    code = "import sys, ctc; print('scipy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False"]


def test_tuple_of_arrays_and_base_map(two_link):
    """Identify accepts (q, v, a, tau); base_map K maps the URDF's standard parameters to the nominal base values."""
    data = exact_data(two_link, 1)
    ident = identify((data.q, data.v, data.a, data.tau), two_link, consistent=False)
    np.testing.assert_allclose(ident.base_map @ ident.regressor.nominal(), ident.nominal, rtol=1e-15, atol=0)
    assert ident.base_map.shape == (6, 20)
