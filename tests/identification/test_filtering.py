"""Identification from positions and torques only: parallel filtering, decimation, default cut-off, torque timing.

The claims of :mod:`ctc.identification.filtering`, each checked against what it replaced: base
parameters unbiased with Coulomb friction (filtering τ alone left 4 % median, 40 % worst), 95 %
intervals that hold the truth ~95 % of the time (48 % before), the cut-off stated with its origin,
and held torques aligned half a step.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from identification_data import (
    computed_torque_log,
    exact_data,
    positions_and_torques,
    relative_errors,
    true_base,
)
from scipy.integrate import quad
from scipy.signal import butter, sosfreqz

from ctc.identification.filtering import FILTER_ORDER, LowPass, align_torque, noise_bandwidth_factor
from ctc.identification.identify import identify
from ctc.identification.output import identify_to_folder, summary_text
from ctc.plant.friction import Friction

FRICTION = Friction(np.array([0.3, 0.2]), np.array([0.5, 0.4]))


# ---------------------------------------------------------------- item 8: parallel filtering


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_coulomb_friction_leaves_no_bias_from_positions_and_torques(two_link, seed):
    """Noise-free 1 kHz t, q, τ with F_v, F_c (ε = 1 mm/s): every base parameter within 1e-3 (was 4 % median, 40 %)."""
    data = exact_data(two_link, seed, dt=1e-3, friction=FRICTION)
    ident = identify(positions_and_torques(data), two_link, friction="viscous,coulomb", consistent=False)
    assert ident.data.lowpass is not None  # the derivatives were estimated, not given
    assert np.max(relative_errors(ident.values, true_base(ident, FRICTION))) <= 1e-3


def test_parallel_filter_is_one_linear_filter_on_w_and_y(two_link):
    """F(W Φ) = (F W) Φ to 1e-12 at every kept row, edges included, and every n_d-th sample is kept."""
    lowpass = LowPass(fs=100.0, cutoff_hz=6.0)
    rng = np.random.default_rng(0)
    w = rng.standard_normal((300 * 2, 4))  # white columns: every frequency, edge transients included
    phi = rng.standard_normal(4)
    w_f, y_f = lowpass.parallel(w, w @ phi, nv=2)
    assert lowpass.decimation == 10  # ⌈100 / (2 · 0.898 · 6)⌉ = ⌈9.28⌉
    assert w_f.shape == (30 * 2, 4) and y_f.shape == (30 * 2,)
    np.testing.assert_allclose(y_f, w_f @ phi, rtol=0, atol=1e-12 * np.max(np.abs(y_f)))
    column = lowpass.apply(w.reshape(300, 2, 4)[:, 1, 2])  # joint 2, column 3, filtered alone
    np.testing.assert_allclose(w_f.reshape(30, 2, 4)[:, 1, 2], column[::10], rtol=0, atol=1e-14)


# ---------------------------------------------------------------- item 9: honest intervals


def test_noise_bandwidth_factor_is_the_integral_of_the_filters_response():
    """The noise bandwidth c = ∫|H|⁴ d(f/f_c) of the zero-phase filter: closed form = scipy's response, to 1e-4."""
    fs, fc = 1000.0, 10.0
    sos = butter(FILTER_ORDER, fc, fs=fs, output="sos")

    def h4(f):
        return np.abs(sosfreqz(sos, worN=[f], fs=fs)[1][0]) ** 4  # forward and backward: |H|² twice

    numeric = quad(h4, 0.0, fs / 2, limit=400, points=[fc, 2 * fc])[0] / fc
    assert abs(noise_bandwidth_factor() - numeric) <= 1e-4
    assert noise_bandwidth_factor() == pytest.approx(0.8979, abs=1e-4)


@pytest.mark.parametrize(("fs", "fc"), [(100.0, 6.0), (1000.0, 6.0), (200.0, 30.0)])
def test_decimated_filtered_white_noise_is_white(fs, fc):
    """White noise through F, every n_d-th sample: autocorrelation |ρ_1..3| ≤ 0.08 (it was ~1 − (π f_c/f_s)²)."""
    lowpass = LowPass(fs=fs, cutoff_hz=fc)
    noise = np.random.default_rng(7).standard_normal(60_000 * lowpass.decimation)
    kept = lowpass.apply(noise[:, None])[:: lowpass.decimation, 0]
    kept = kept - kept.mean()
    rho = [float(kept[:-lag] @ kept[lag:] / (kept @ kept)) for lag in (1, 2, 3)]
    assert max(abs(r) for r in rho) <= 0.08, rho
    full = lowpass.apply(noise[:, None])[:, 0]
    assert float(full[:-1] @ full[1:] / (full @ full)) >= 0.6  # undecimated rows: strongly correlated


@pytest.mark.slow
def test_95_percent_intervals_of_filtered_data_hold_the_truth_95_percent_of_the_time(two_link):
    """100 noise seeds (σ = 0.05 N m, t, q, τ at 100 Hz, viscous and Coulomb columns): coverage 90–99 % (was 48 %).

    And the spread of the estimates over the seeds is what the standard errors say (ratio 0.8–1.25
    per parameter; measured 0.85–1.02). Before: biased by the Coulomb column, and s²(WᵀW)⁻¹ of
    correlated rows (without friction columns the spread was 2.7–3.2 standard errors).
    """
    covered, values, errors = [], [], []
    for noise_seed in range(100):
        data = exact_data(two_link, 1, dt=0.01, friction=FRICTION, noise=0.05, noise_seed=noise_seed)
        ident = identify(positions_and_torques(data), two_link, friction="viscous,coulomb", consistent=False)
        true = true_base(ident, FRICTION)
        lo, hi = ident.intervals.T
        covered.append((lo <= true) & (true <= hi))
        values.append(ident.values)
        errors.append(ident.std_errors)
    coverage = float(np.mean(covered))
    assert 0.90 <= coverage <= 0.99, coverage
    spread = np.std(values, axis=0) / np.mean(errors, axis=0)  # (r,)
    assert np.all((spread >= 0.8) & (spread <= 1.25)), spread


# ---------------------------------------------------------------- the default cut-off, stated


def test_default_cutoff_is_chosen_from_the_bandwidth_and_said_so(two_link, tmp_path):
    """Default: f_c = 10 × the motion's bandwidth (its top harmonic 0.5 Hz, + window leakage), said in json and text."""
    data = exact_data(two_link, 1, dt=0.005)
    ident, _ = identify_to_folder(positions_and_torques(data), two_link, tmp_path / "d", figures=False)
    filt = json.loads((tmp_path / "d" / "identified.json").read_text())["data"]["filter"]
    assert filt["cutoff"] == "chosen from the data's bandwidth"
    assert 0.5 <= filt["bandwidth_hz"] <= 0.7  # 5 harmonics of 1/10 s: power up to 0.5 Hz
    assert filt["cutoff_hz"] == pytest.approx(10 * filt["bandwidth_hz"])
    assert f"cut-off {filt['cutoff_hz']:.4g} Hz, chosen from the data's bandwidth" in summary_text(ident)
    given, _ = identify_to_folder(positions_and_torques(data), two_link, tmp_path / "g", figures=False, cutoff_hz=3.5)
    doc = json.loads((tmp_path / "g" / "identified.json").read_text())["data"]
    assert doc["filter"]["cutoff"] == "given" and doc["cutoff_hz"] == 3.5
    assert "cut-off 3.5 Hz, given" in summary_text(given)
    assert doc["fitted_samples"] == len(range(0, doc["samples"], doc["filter"]["decimation"]))


# ---------------------------------------------------------------- item 10: torque timing


def test_held_torque_is_the_mean_of_the_two_half_steps():
    """Held samples of a ramp τ = 2 t, aligned: the ramp at t_k − Δt/2 exactly (a delay of half a step)."""
    t = np.arange(0.0, 1.0, 0.01)
    tau = np.column_stack([2.0 * t, -t])
    aligned = align_torque(tau, "held")
    np.testing.assert_allclose(aligned[1:], np.column_stack([2.0, -1.0]) * (t[1:, None] - 0.005), atol=1e-15)
    assert align_torque(tau, "sampled") is tau


@pytest.mark.parametrize(("sampled_control", "right", "wrong"), [(True, "held", "sampled"), (False, "sampled", "held")])
def test_torque_timing_matches_the_log_or_costs_a_half_step(two_link, sampled_control, right, wrong):
    """A zero-order-hold controller's log needs "held", a continuous one "sampled": 1e-4 against ≥ 1e-2 otherwise.

    t, q, τ at 500 Hz of a closed-loop run; the wrong timing misplaces τ by Δt/2 either way.
    """
    log = computed_torque_log(two_link, 2e-3, sampled=sampled_control)
    errors = {}
    for timing in (right, wrong):
        ident = identify(log, two_link, consistent=False, torque_timing=timing)
        errors[timing] = float(np.max(relative_errors(ident.values, ident.nominal)))
    assert errors[right] <= 1e-4 and errors[wrong] >= 1e-2, errors


def test_held_timing_shifts_only_estimated_accelerations(two_link):
    """With recorded accelerations "held" makes no shift (a warning says so): the exact fit stays exact (1e-8)."""
    data = exact_data(two_link, 1)
    arrays = {"t": data.t, "q": data.q, "v": data.v, "a": data.a, "tau": data.tau}
    with pytest.warns(UserWarning, match="torque timing 'held' makes no shift"):
        ident = identify(arrays, two_link, consistent=False, torque_timing="held")
    assert ident.data.torque_shift_s == 0.0 and ident.data.torque_timing == "held"
    assert np.max(relative_errors(ident.values, ident.nominal)) <= 1e-8
    filtered = identify(positions_and_torques(data), two_link, consistent=False, torque_timing="held")
    assert filtered.data.torque_shift_s == pytest.approx(0.005)  # Δt/2 at 100 Hz


def test_unknown_torque_timing_is_refused_naming_the_valid_ones(two_link):
    """torque_timing="bogus" raises InvalidConfig (a ValueError) listing sampled, held, before reading any data."""
    from ctc.exceptions import InvalidConfig

    with pytest.raises(InvalidConfig, match=r"unknown torque timing 'bogus' \(valid: sampled, held\)") as err:
        identify("/no/such/file.csv", two_link, torque_timing="bogus")
    assert isinstance(err.value, ValueError) and err.value.key == "torque_timing"
