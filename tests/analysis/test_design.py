"""Gains designed for the sampled, delayed loop meet the overshoot and settling specs in ctc simulate."""

from __future__ import annotations

import json

import numpy as np
import pytest
from analysis_runs import Q_STAR

from ctc.analysis.design import design_sampled_gains
from ctc.analysis.loop import JointLoop, gravity_stiffness
from ctc.exceptions import InvalidGain
from ctc.gains import gains_from_overshoot_settling
from ctc.robot import RobotSpec


def _measured(t: np.ndarray, e: np.ndarray) -> tuple[float, float]:
    """(overshoot [%], 2 % settling [s]) of y = 1 − e/e(0) from a record, by hand."""
    y = 1.0 - e / e[0]
    out = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    i = out[-1]
    d0, d1 = abs(y[i] - 1.0), abs(y[i + 1] - 1.0)
    return 100.0 * max(0.0, y.max() - 1.0), t[i] + (d0 - 0.02) * (t[i + 1] - t[i]) / (d0 - d1)


@pytest.mark.parametrize(
    ("overshoot", "settling", "period", "delay", "lag", "fc"),
    [(5.0, 0.3, 0.005, 2, 0.0, None), (10.0, 0.5, 0.01, 1, 0.01, 20.0)],
)
@pytest.mark.slow
def test_designed_gains_meet_the_specs_in_simulation_within_2_percent(
    simulate_regulation, overshoot, settling, period, delay, lag, fc
):
    """The sampled design's overshoot and settling, simulated on the two-link arm from 1e-3 rad, are the specs ± 2 %.

    The continuous design's gains, run the same way, miss them by more than 5 % (on one spec or both).
    """
    from ctc.plant.sensor import Sensor

    sensor = None if fc is None else Sensor(velocity="difference", velocity_filter_hz=fc)
    stiffness = gravity_stiffness(RobotSpec("two_link").load().model, np.array(Q_STAR))  # K_g at q*, (2, 2)
    design = design_sampled_gains(overshoot, settling, JointLoop.of(1.0, 1.0, period, delay, lag, sensor), stiffness)
    kp, kd = design.gains.kp.tolist(), design.gains.kd.tolist()
    res = simulate_regulation("two_link", kp, kd, period, delay=delay, lag=lag, filter_hz=fc, duration=3.0, error=1e-3)
    for j in range(2):
        os_sim, ts_sim = _measured(res.t, res.e[:, j])
        assert os_sim == pytest.approx(overshoot, rel=0.02)
        assert ts_sim == pytest.approx(settling, rel=0.02)
    cont = gains_from_overshoot_settling(overshoot, settling)
    res = simulate_regulation("two_link", float(cont.kp[0]), float(cont.kd[0]), period, delay=delay, lag=lag,
                              filter_hz=fc, duration=3.0, error=1e-3)  # fmt: skip
    os_c, ts_c = _measured(res.t, res.e[:, 0])
    assert abs(os_c / overshoot - 1) > 0.05 or abs(ts_c / settling - 1) > 0.05


def test_specs_no_gains_meet_at_this_period_are_refused_with_the_fastest_reachable():
    """A settling time the period cannot reach is an InvalidGain naming the period and the fastest settling."""
    with pytest.raises(InvalidGain, match=r"no gains meet .*\(T = 0\.005 s, 2 periods of delay.*fastest settling"):
        design_sampled_gains(5.0, 0.03, JointLoop(1.0, 1.0, 0.005, 2))


@pytest.mark.slow
def test_ctc_gains_designs_for_the_control_period(capsys):
    """`ctc gains --overshoot 5 --settling-time 0.3 --control-period 0.005 --delay-periods 2`: sampled specs met."""
    from ctc.cli import main

    argv = ["gains", "--overshoot", "5", "--settling-time", "0.3", "--control-period", "0.005", "--delay-periods", "2"]
    assert main([*argv, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    sampled = out["sampled"]
    assert sampled["overshoot_percent"] == pytest.approx([5.0, 5.0], abs=1e-4)
    assert sampled["settling_time_s"] == pytest.approx([0.3, 0.3], rel=1e-5)
    assert out["kp"][0] < sampled["continuous_kp"][0]  # the delay asks for slower gains
    assert main(["gains", "--overshoot", "5", "--settling-time", "0.03", "--control-period", "0.005",
                 "--delay-periods", "2"]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no gains meet" in err[0]
    assert main(["gains", "--wn", "5", "--zeta", "1", "--control-period", "0.005"]) == 2
    assert "--overshoot with --settling-time" in capsys.readouterr().err
