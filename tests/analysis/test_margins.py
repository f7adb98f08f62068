"""Margins of the sampled loop: against python-control's own computation and a brute-force delay search."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from analysis_runs import at_instants

from ctc.analysis.loop import JointLoop
from ctc.analysis.margins import closed_loop_tf, loop_gain, margins


def _tf_by_hand(loop: JointLoop):
    """L(z) as a transfer function written out: z^-d (K_p T²/2 (z + 1) + K_d T (z − 1)) / (z − 1)² (ZOH of 1/s²)."""
    t = loop.period
    num = np.polyadd(np.polymul([loop.kp * t * t / 2], [1.0, 1.0]), np.polymul([loop.kd * t], [1.0, -1.0]))
    den = np.polymul(np.polymul([1.0, -1.0], [1.0, -1.0]), [1.0] + [0.0] * loop.delay_periods)
    return ct.tf(num, den, t)


@pytest.mark.parametrize(("kp", "kd", "period", "delay"), [(400.0, 28.0, 0.01, 2), (100.0, 14.0, 0.02, 1)])
def test_margins_are_python_controls_on_the_same_transfer_function(kp, kd, period, delay):
    """Gain and phase margins and crossovers equal control.stability_margins of L written out by hand (poly method)."""
    loop = JointLoop(kp, kd, period, delay)
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(_tf_by_hand(loop), method="poly")
    got = margins(loop)
    assert got.gain_margin_db == pytest.approx(20 * math.log10(gm), rel=1e-6)
    assert got.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert (got.phase_crossover_rad_s, got.gain_crossover_rad_s) == pytest.approx((wpc, wgc), rel=1e-6)
    assert got.delay_margin_s == pytest.approx(pm * math.pi / 180 / wgc, rel=1e-6)


def test_the_poles_of_one_plus_l_are_those_of_the_state_matrix():
    """The roots of 1 + L(z) (python-control) are the eigenvalues of A_cl but the estimator realisation's pole at 0."""
    loop = JointLoop(900.0, 40.0, 0.005, 2, 0.01, "difference", 0.6)
    lam = np.sort_complex(loop.poles())
    ref = np.sort_complex(ct.poles(closed_loop_tf(loop)))
    extra = lam[np.argmin(np.abs(lam))]
    assert abs(extra) < 1e-12
    assert np.allclose(np.sort_complex(np.delete(lam, np.argmin(np.abs(lam)))), ref, atol=1e-9)


def test_the_stable_gain_range_ends_where_the_scaled_loop_turns_unstable():
    """The scaled loop k L stays stable just inside the upper end of the gain range and not just past it."""
    loop = JointLoop(400.0, 28.0, 0.01, 2)
    hi = margins(loop).gain_range[1]
    assert loop.with_gains(0.999 * hi * loop.kp, 0.999 * hi * loop.kd).stable
    assert not loop.with_gains(1.001 * hi * loop.kp, 1.001 * hi * loop.kd).stable
    assert margins(loop).gain_margin_db == pytest.approx(20 * math.log10(hi), rel=1e-9)


def test_the_loop_gain_is_strictly_proper():
    """L(z) has no direct term (the loop is well posed: the command of an instant does not feed back on itself)."""
    assert np.allclose(loop_gain(JointLoop(400.0, 28.0, 0.01)).D, 0.0)


@pytest.mark.parametrize(("kp", "kd", "period"), [(400.0, 28.0, 0.01), (2500.0, 60.0, 0.004)])
def test_the_delay_margin_is_the_brute_force_one_to_a_period(simulate_regulation, kp, kd, period):
    """Adding whole periods of delay in ctc simulate: stable up to floor(DM/T) periods, unstable past ceil(DM/T)."""
    loop = JointLoop(kp, kd, period)
    dm = margins(loop).delay_margin_s
    assert dm is not None
    m = dm / period
    assert 0.1 < m - math.floor(m) < 0.9  # the case is not at a whole number of periods
    for extra, stable in ((math.floor(m), True), (math.ceil(m), False)):
        res = simulate_regulation("two_link", kp, kd, period, delay=extra, duration=4.0)
        e = np.abs(at_instants(res.e[:, 0], period))
        late = e[-len(e) // 4 :].max() if res.status == "completed" else math.inf
        assert bool(late < 0.1 * e[0]) == stable, (extra, late)
