"""Motions from data (issue 22): splines through samples, and what happens outside their span.

Degree-5 splines through positions, Hermite splines of given v and a, smoothing, continuous joints, records as
trajectories.
"""

from __future__ import annotations

import math
import tomllib
import warnings

import numpy as np
import pytest
from trajectories.motions import SIXTH, motion_csv, rest_to_rest, smooth_motion, write_csv

import ctc
from ctc.exceptions import InvalidTrajectory
from ctc.robot import load_robot
from ctc.trajectories import DataTrajectory, FunctionTrajectory, read_trajectory, trajectory_from_samples

H = 0.01  # 100 Hz
#: Degree-5 interpolation errs by C_j h^(6-j) max|f^(6)| in q, v, a. C_0 is the Lagrange remainder of the degree-5
#: polynomial through six equispaced points on its end interval, (1/2)(1/2)(3/2)(5/2)(7/2)(9/2)/6! = 0.0205; SciPy's
#: not-a-knot quintic spline meets it (0.0136 measured here). C_1, C_2: 1.5x the constants measured on this motion at
#: h = 0.02, 0.01, 0.005 s (0.101, 0.487), whose order the halving test below pins independently.
C = (0.5 * 0.5 * 1.5 * 2.5 * 3.5 * 4.5 / math.factorial(6), 0.15, 0.75)


def _errors(h: float) -> list[np.ndarray]:
    t = np.arange(0.0, 2.0 + h / 2, h)
    traj = trajectory_from_samples(t, smooth_motion(t))
    dense = np.linspace(0.0, 2.0, 40_001)
    s = traj.sample(dense)
    return [np.max(np.abs(x - smooth_motion(dense, d)), axis=0) for d, x in enumerate((s.q, s.v, s.a))]


def test_spline_of_100_hz_samples_meets_the_degree_5_error_bound():
    """q, v, a of the spline through 100 Hz samples err by at most C_j h^(6-j) max|f^(6)| (j = 0, 1, 2) per joint."""
    for d, err in enumerate(_errors(H)):
        assert np.all(err <= C[d] * H ** (6 - d) * SIXTH), (d, err)


def test_spline_error_falls_with_the_order_of_degree_5_interpolation():
    """Halving h divides the error in q, v, a by 2^6, 2^5, 2^4 (within 15 %): the derivatives are one spline's."""
    coarse, fine = _errors(0.02), _errors(0.01)
    for d in range(3):
        ratio = coarse[d] / fine[d]
        assert np.all(np.abs(ratio / 2 ** (6 - d) - 1) <= 0.15), (d, ratio)


@pytest.mark.parametrize("engine", ["python", "kernel"])
def test_computed_torque_on_the_exact_plant_tracks_the_spline_to_round_off(two_link, engine):
    """Computed torque on the exact two-link arm, started on the spline, tracks it to 1e-10 rad (q̈_des is q_des's)."""
    t = np.arange(0.0, 2.0 + H / 2, H)
    result = ctc.simulate(two_link, None, trajectory_from_samples(t, smooth_motion(t)), duration=2.0, engine=engine)
    assert float(np.max(np.abs(result.e))) <= 1e-10


def test_the_tracking_check_fails_on_an_inconsistent_feed_forward(two_link):
    """The check above can fail: the spline's q and v with a from second differences of the samples errs ≥ 1e-7."""
    t = np.arange(0.0, 2.0 + H / 2, H)
    spline = trajectory_from_samples(t, smooth_motion(t))
    second_differences = np.gradient(np.gradient(smooth_motion(t), t, axis=0), t, axis=0)

    def motion(ts):
        s = spline.sample(ts)
        a = np.column_stack([np.interp(ts, t, second_differences[:, i]) for i in range(2)])
        return s.q, s.v, a

    result = ctc.simulate(two_link, None, FunctionTrajectory(motion, 2), duration=2.0, engine="python")
    assert float(np.max(np.abs(result.e))) >= 1e-7


def test_given_velocities_and_accelerations_are_met_and_c2(tmp_path, two_link):
    """With v_ and a_ columns, q, v, a equal the table's at its rows (1e-12) and q̈ is continuous between them."""
    t = np.arange(0.0, 1.0 + 0.05 / 2, 0.05)  # 20 Hz: the Hermite spline takes the given derivatives as they are
    f = [smooth_motion(t, d) for d in range(3)]
    traj = read_trajectory(str(motion_csv(tmp_path / "m.csv", t, f[0], v=f[1], a=f[2])), two_link)
    s = traj.sample(t)
    for got, want in zip((s.q, s.v, s.a), f, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    eps = 1e-9
    left, right = traj.sample(t[1:-1] - eps), traj.sample(t[1:-1] + eps)
    assert float(np.max(np.abs(left.a - right.a))) <= 1e-6  # jerk · 2 eps ≪ 1e-6; a step would be O(1)


def test_smoothing_spline_stays_within_its_stated_tolerance():
    """With smoothing σ the RMS deviation from noisy samples is at most σ, and a_des is 10x closer to the truth."""
    t = np.arange(0.0, 2.0 + H / 2, H)
    truth = smooth_motion(t)
    noisy = truth + np.random.default_rng(7).normal(0.0, 1e-4, truth.shape)
    sigma = 1.2e-4
    smooth = trajectory_from_samples(t, noisy, smoothing=sigma)
    rms = np.sqrt(np.mean((smooth.sample(t).q - noisy) ** 2, axis=0))
    assert np.all(rms <= sigma * (1 + 1e-9)), rms
    inner = (t > 0.2) & (t < 1.8)
    a_smooth = np.max(np.abs(smooth.sample(t).a - smooth_motion(t, 2))[inner])
    a_interp = np.max(np.abs(trajectory_from_samples(t, noisy).sample(t).a - smooth_motion(t, 2))[inner])
    assert a_smooth < a_interp / 10


def test_outside_the_span_the_motion_holds_its_ends_at_rest_and_says_so_once():
    """Samples at rest at both ends: beyond them q_des holds the end (v = a = 0), with one UserWarning."""
    t = np.linspace(0.0, 1.0, 101)
    traj = trajectory_from_samples(t + 0.5, rest_to_rest(t))  # spans [0.5, 1.5] s
    with pytest.warns(UserWarning, match=r"span \[0\.5, 1\.5\] s.*holds") as caught:
        s = traj.sample(np.array([0.0, 0.25, 1.5, 1.75, 2.0]))
        traj.sample(np.array([0.1, 3.0]))
    assert len([w for w in caught if issubclass(w.category, UserWarning)]) == 1
    np.testing.assert_allclose(s.q[:2], 0.0, atol=1e-12)  # rest_to_rest(0) = 0
    np.testing.assert_allclose(s.q[2:], 0.0, atol=1e-12)  # and (1 - cos 2π)² = 0
    np.testing.assert_array_equal(s.v[[0, 1, 3, 4]], 0.0)
    np.testing.assert_array_equal(s.a[[0, 1, 3, 4]], 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        traj.sample(np.linspace(0.5, 1.5, 11))  # inside: no warning


def test_a_moving_end_is_not_held():
    """Samples that end while moving refuse times beyond them: a table shorter than the run (the joint named)."""
    t = np.arange(0.0, 1.0 + H / 2, H)
    traj = trajectory_from_samples(t, smooth_motion(t))
    traj.sample(np.linspace(0.0, 1.0, 11))
    with pytest.raises(InvalidTrajectory, match=r"shorter than the run.*ends at t = 1 s.*joint 0.*t = 1\.5 s"):
        traj.sample([0.5, 1.5])


def test_samples_round_trip_through_a_run_spec_inline(two_link):
    """trajectory_from_samples saves its samples in the run spec: reloaded it is equal and runs the same record."""
    t = np.arange(0.0, 0.5 + H / 2, H)
    traj = trajectory_from_samples(t, smooth_motion(t))
    spec = ctc.RunSpec.from_objects(two_link, None, traj, duration=0.5, engine="python")
    again = ctc.RunSpec.from_dict(tomllib.loads(spec.to_toml()))
    assert again.trajectory == traj
    a, b = ctc.run(spec), ctc.run(again)
    np.testing.assert_array_equal(a.q, b.q)


CONTINUOUS_URDF = """<robot name="wheel">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
  </inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="0.5"/>
  <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="spin" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit velocity="20" effort="10"/></joint>
  <joint name="tilt" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="20" effort="10"/></joint>
</robot>
"""


@pytest.mark.parametrize("columns", ["angle", "cos_sin"])
def test_a_continuous_joint_is_unwrapped(tmp_path, columns):
    """A continuous joint turning 2.2 turns, wrapped to (−π, π] or as (cos, sin), is read as one unwrapped angle."""
    urdf = tmp_path / "wheel.urdf"
    urdf.write_text(CONTINUOUS_URDF)
    robot = load_robot(str(urdf))
    t = np.linspace(0.0, 2.0, 201)
    spin = 2.2 * 2 * np.pi * (t / 2.0) ** 2  # accelerating: up to 13.8 rad
    tilt = 0.3 * np.sin(t)
    if columns == "angle":
        header, cols = ["t [s]", "q_spin [rad]", "tilt"], [t, np.arctan2(np.sin(spin), np.cos(spin)), tilt]
    else:
        header, cols = ["t", "q_spin[0] [1]", "q_spin[1] [1]", "q_tilt [rad]"], [t, np.cos(spin), np.sin(spin), tilt]
    traj = read_trajectory(str(write_csv(tmp_path / "wheel.csv", header, cols)), robot)
    np.testing.assert_allclose(traj.sample(t).q, np.column_stack([spin, tilt]), atol=1e-12)
    assert float(np.max(traj.sample(t).q[:, 0])) > 4 * np.pi


def test_a_ctc_record_is_a_trajectory(tmp_path, two_link):
    """A run folder's record read as a trajectory gives the run's q, v and plant's a at its rows (Hermite spline)."""
    result = ctc.run(ctc.RunSpec.from_dict({"simulation": {"duration": 0.5, "engine": "python"}}), out=tmp_path / "r",
                     figures=False)  # fmt: skip
    traj = read_trajectory(str(tmp_path / "r" / "record.parquet"), two_link)
    s = traj.sample(result.t)
    np.testing.assert_allclose(s.q, result.q, atol=1e-12)
    np.testing.assert_allclose(s.v, result.v, atol=1e-12)
    np.testing.assert_allclose(s.a, result.a, atol=1e-12)
    assert isinstance(traj, DataTrajectory) and traj.file == str(tmp_path / "r" / "record.parquet")
