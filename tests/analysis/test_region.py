"""The stability region in (K_p, K_d) and its boundary, checked in ctc simulate on two nonlinear robots."""

from __future__ import annotations

import numpy as np
import pytest
from analysis_runs import Q_STAR, at_instants
from urdf_text import arm

from ctc.analysis.loop import CoupledLoop, JointLoop, Sampling, gravity_stiffness
from ctc.analysis.region import kp_factor_limit, kp_limit, stability_region
from ctc.robot import RobotSpec


def test_the_kp_limit_of_the_plain_sampled_loop_is_jurys_bound():
    """Without delay, lag or estimate the limit is Jury's K_p = 2 K_d / T (6000 at K_d = 30, T = 0.01).

    A_cl = [[1 − K_p T²/2, T − K_d T²/2], [−K_p T, 1 − K_d T]] has det = 1 − K_d T + K_p T²/2 and
    p(1) = K_p T² > 0, p(−1) = 4 − 2 K_d T > 0 (K_d T < 2): the roots leave the unit disc at det = 1.
    """
    assert kp_limit(JointLoop(100.0, 30.0, 0.01)) == pytest.approx(2 * 30.0 / 0.01, rel=1e-9)


def test_the_region_is_stable_below_the_limit_and_unstable_above_it():
    """On the region's grid, the points of the loop's K_d row are stable below the K_p limit and unstable above it."""
    loop = JointLoop(400.0, 40.0, 0.005, 2)
    region = stability_region(loop, kd_max=80.0, n=41)
    row = int(np.argmin(np.abs(region.kd - 40.0)))
    limit = kp_limit(loop.with_gains(400.0, float(region.kd[row])))
    assert np.array_equal(region.stable[row], region.kp < limit)
    assert region.stable[0].sum() == 0  # K_d = 0: no damping, never asymptotically stable


@pytest.mark.parametrize("robot", ["two_link", "arm"])
def test_gains_at_97_and_103_percent_of_the_limit_converge_and_diverge(simulate_regulation, tmp_path, robot):
    """K_p at 0.97 and 1.03 of the predicted limit (K_d = 40, T = 5 ms, d = 2) converges / diverges in ctc simulate.

    The limit is the coupled loop's (gravity stiffness at q*) factor on K_p, checked on the paper's arm and on
    another (tests/urdf_text.py's two rods), with gravity, at q* = (0.3, 0.5) rad from a 1e-4 rad error, over 7 s
    (ρ ≈ 1 ∓ 0.003: a factor ≈ 100 down or up).
    """
    if robot == "arm":
        path = tmp_path / "arm.urdf"
        path.write_text(arm())
        robot = str(path)
    kd, period = 40.0, 0.005
    stiffness = gravity_stiffness(RobotSpec(robot).load().model, np.array(Q_STAR))
    start = np.array([100.0, 100.0])
    factor = kp_factor_limit(CoupledLoop(start, np.array([kd, kd]), stiffness, Sampling(period, 2)))
    for scale, converges in ((0.97, True), (1.03, False)):
        kp = (scale * factor * start).tolist()
        res = simulate_regulation(robot, kp, kd, period, delay=2, duration=7.0)
        for j in range(2):
            e = np.abs(at_instants(res.e[:, j], period))
            late = e[-len(e) // 10 :].max() if res.status == "completed" else np.inf
            assert (late < 0.1 * 1e-4) if converges else (late > 10 * 1e-4), (scale, j, late)
