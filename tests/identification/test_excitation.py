"""Excitation motions: the Fourier trajectory kind, the optimisation of cond(W), the closed-loop check, the folder."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
import tomli_w
from identification_data import plant_acceleration

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.identification.data import IdentificationData
from ctc.identification.excitation import FourierBasis, excitation
from ctc.identification.identify import identify
from ctc.identification.output import excitation_summary_text, excite_to_folder
from ctc.runs.run import build_run
from ctc.spec.run_spec import RunSpec
from ctc.trajectories import Fourier, trajectory_from_dict

# ---------------------------------------------------------------- the Fourier kind


def example_fourier() -> Fourier:
    """Three harmonics on two joints, period 4 s."""
    return Fourier(4.0, [[0.3, -0.1], [0.05, 0.2], [0.01, 0.0]], [[0.1, 0.0], [-0.2, 0.04], [0.0, 0.03]], [0.1, -0.2])


def test_fourier_velocity_and_acceleration_are_the_derivatives():
    """The velocity and acceleration of a Fourier series are central differences of q and v (h = 1e-5 s, 1e-7)."""
    traj, h = example_fourier(), 1e-5
    t = np.linspace(0.0, 4.0, 37)
    s, up, down = traj.sample(t), traj.sample(t + h), traj.sample(t - h)
    np.testing.assert_allclose(s.v, (up.q - down.q) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(s.a, (up.v - down.v) / (2 * h), atol=1e-7)


def test_fourier_is_periodic():
    """q, v, a at t and t + T are equal (1e-12)."""
    traj = example_fourier()
    t = np.linspace(0.0, 3.0, 11)
    a, b = traj.sample(t), traj.sample(t + traj.period)
    for x, y in ((a.q, b.q), (a.v, b.v), (a.a, b.a)):
        np.testing.assert_allclose(x, y, atol=1e-12)


def test_fourier_round_trips_through_a_toml_config():
    """to_dict → TOML → trajectory_from_dict gives an equal trajectory."""
    traj = example_fourier()
    text = tomli_w.dumps({"trajectory": traj.to_dict()})
    assert trajectory_from_dict(tomllib.loads(text)["trajectory"], 2) == traj


def test_fourier_refuses_mismatched_coefficients():
    """Sine and cosine of different shapes, or a period ≤ 0, raise InvalidTrajectory naming the argument."""
    with pytest.raises(InvalidTrajectory, match="cosine: expected shape"):
        Fourier(1.0, [[0.1, 0.2]], [[0.1]])
    with pytest.raises(InvalidTrajectory, match="period"):
        Fourier(0.0, [[0.1]], [[0.1]])


def test_basis_series_start_at_rest():
    """Any free coefficients of the basis give a series with q̇(0) = q̈(0) = 0 (1e-12)."""
    basis = FourierBasis.on_grid(10.0, 5, np.linspace(0, 10, 50))
    x = np.random.default_rng(0).standard_normal((basis.size, 3))
    s = basis.trajectory(x).sample([0.0])
    assert np.max(np.abs(s.v)) <= 1e-12 and np.max(np.abs(s.a)) <= 1e-12
    np.testing.assert_allclose(basis.trajectory(x).sample(basis.t).q, basis.gq @ x, atol=1e-12)


def test_one_harmonic_is_refused(two_link):
    """One harmonic leaves no motion once the series starts at rest: InvalidConfig naming harmonics."""
    with pytest.raises(InvalidConfig, match="harmonics"):
        excitation(two_link, harmonics=1)


# ---------------------------------------------------------------- the optimised excitation


@pytest.fixture(scope="module")
def optimised(two_link):
    """The paper's arm: 5 harmonics, period 10 s, verified in closed loop."""
    return excitation(two_link, harmonics=5, period=10.0)


@pytest.mark.slow
def test_cond_is_ten_times_lower_than_random_series(optimised):
    """cond(W_b) is at least 10× below the median of 100 random series of the same harmonics and period."""
    assert len(optimised.random_conds) == 100
    assert optimised.cond * 10 <= optimised.random_median_cond


@pytest.mark.slow
def test_excitation_stays_within_the_limits_in_closed_loop(optimised):
    """Predicted and closed-loop usage of position, speed and effort limits stay ≤ 1 on every joint."""
    for usage in (optimised.predicted, optimised.closed_loop_limits):
        for key in ("position_range_fraction", "max_speed_fraction", "max_effort_fraction"):
            assert all(x is None or x <= 1.0 for x in usage[key]), (key, usage[key])
    assert optimised.closed_loop.status == "completed"
    assert np.max(np.abs(optimised.closed_loop.e)) <= 1e-8  # exact model, continuous control


@pytest.mark.slow
def test_excitation_run_identifies_the_base_parameters_exactly(optimised, two_link):
    """Its closed-loop run (with the plant acceleration) gives the base parameters to 1e-8 relative."""
    run = optimised.closed_loop
    data = IdentificationData.from_arrays(two_link, run.q, run.v, plant_acceleration(two_link, run), run.tau, t=run.t)
    ident = identify(data, two_link, consistent=False)
    scale = np.where(ident.nominal != 0, np.abs(ident.nominal), np.linalg.norm(ident.nominal))
    assert np.max(np.abs(ident.values - ident.nominal) / scale) <= 1e-8
    assert ident.cond == pytest.approx(optimised.cond, rel=0.05)  # 10 001 samples vs the 100-sample grid


@pytest.mark.slow
def test_excite_folder_config_runs_with_ctc_simulate(two_link, tmp_path):
    """excitation.toml is a run config: build_run(RunSpec.load(...)) simulates the same Fourier motion."""
    exc = excite_to_folder(two_link, tmp_path / "exc", random_trials=10, maxiter=30, figures=False)
    summary = json.loads((tmp_path / "exc" / "excitation.json").read_text())
    assert summary["cond"] == pytest.approx(exc.cond)
    run = build_run(RunSpec.load(tmp_path / "exc" / "excitation.toml"))
    assert run.trajectory == exc.trajectory
    result = run.simulate()
    assert result.status == "completed" and result.t[-1] == pytest.approx(exc.trajectory.period)
    assert (tmp_path / "exc" / "record.csv").stat().st_size > 0
    text = excitation_summary_text(exc)
    assert "random series" in text and "limit usage (closed loop)" in text
