"""Timing from limits (issue 22): time-optimal (TOPP-RA) and jerk-limited (Ruckig) timing of paths.

Time-optimal retiming under velocity, acceleration and torque limits is checked along the simulated run, with the
torques of the desired motion on the exact model.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import ctc
from ctc.cli import main
from ctc.exceptions import InvalidConfig
from ctc.runs.run import build_run
from ctc.trajectories import Timing, trajectory_for, trajectory_from_dict, trajectory_from_samples

#: The issue's contract.
CONTRACT = {
    "kind": "waypoints",
    "positions": [[0.0, 0.0], [0.8, 1.2], [1.5, 0.3]],
    "timing": "time_optimal",
    "velocity_limit": [3.0, 4.0],
    "acceleration_limit": [20.0, 30.0],
    "torque_limit": "urdf",
}
#: Torque-bound: the URDF's speed limits (10 rad/s), no acceleration limit, 15 and 5 N m (holding needs up to 12, 1.3).
TORQUE_BOUND = {**CONTRACT, "velocity_limit": "urdf", "torque_limit": [15.0, 5.0]}
del TORQUE_BOUND["acceleration_limit"]


def _run(table: dict, duration: float = 2.0, engine: str = "python"):
    spec = ctc.RunSpec.from_dict({"trajectory": table, "simulation": {"duration": duration, "engine": engine}})
    run = build_run(spec)
    return run, ctc.run(spec)


def _ratios(robot, result, limits: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per recorded step: |v_des|/v_max, |a_des|/a_max, |τ_des|/τ_max (τ_des by RNEA on the exact model), (N, 3, n)."""
    model, data = robot.model, robot.model.createData()
    states = zip(result.q_des, result.v_des, result.a_des, strict=True)
    tau = np.array([pin.rnea(model, data, q, v, a) for q, v, a in states])
    parts = [np.abs(result.v_des) / limits["v"], np.abs(result.a_des) / limits["a"], np.abs(tau) / limits["tau"]]
    return np.stack(parts, axis=1), tau


@pytest.mark.parametrize(
    ("table", "limits"),
    [
        (CONTRACT, {"v": [3.0, 4.0], "a": [20.0, 30.0], "tau": [50.0, 50.0]}),
        (TORQUE_BOUND, {"v": [10.0, 10.0], "a": [np.inf, np.inf], "tau": [15.0, 5.0]}),
    ],
    ids=["contract", "torque_bound"],
)
def test_time_optimal_motion_keeps_every_limit_at_every_step_with_one_active(table, limits):
    """Along the run, every limit holds at every step (1e-6) and one is active within 1 % at every instant.

    At 1 ms steps, |v_des|, |q̈_des| and |τ_des| (RNEA on the exact model) stay within 1e-6 of their limits on every
    joint; while the motion lasts, at least one of them is within 1 % of its limit (time optimality, as TOPP-RA
    states it).
    """
    run, result = _run(table)
    duration = run.trajectory.t_end
    assert 0.3 < duration < 2.0
    ratios, _ = _ratios(run.robot, result, limits)
    assert float(ratios.max()) <= 1 + 1e-6
    moving = result.t <= duration
    active = ratios[moving].reshape(int(moving.sum()), -1).max(axis=1)
    assert float(active.min()) >= 0.99, result.t[moving][np.argmin(active)]
    ends = run.trajectory.sample([0.0, duration, duration + 0.1])
    np.testing.assert_allclose(ends.v, 0.0, atol=1e-12)
    np.testing.assert_allclose(ends.q[[0, 2]], np.array(table["positions"])[[0, -1]], atol=1e-12)


def test_the_torque_limit_binds_through_the_dynamics():
    """In the torque-bound case a torque is the active limit for part of the motion, and it makes the motion slower."""
    run, result = _run(TORQUE_BOUND)
    ratios, _ = _ratios(run.robot, result, {"v": [10.0, 10.0], "a": [np.inf, np.inf], "tau": [15.0, 5.0]})
    moving = result.t <= run.trajectory.t_end
    torque_active = ratios[moving, 2].max(axis=1) >= 0.99
    assert 0.2 < float(torque_active.mean()) < 1.0
    looser = build_run(ctc.RunSpec.from_dict({"trajectory": {**TORQUE_BOUND, "torque_limit": [30.0, 10.0]}}))
    assert looser.trajectory.t_end < run.trajectory.t_end


PATH_S = np.linspace(0.0, 2.0, 201)  # the path's parameter, sampled at 100 per unit


def _path(s: np.ndarray, d: int = 0) -> np.ndarray:
    """q(s) = [0.5 s + 0.25 sin πs, 0.5 (1 − cos(πs/2))] and its d-th derivative in s (d ≤ 2).

    Its demand varies along it: |dq₁/ds| = |0.5 + 0.25π cos πs| runs from 0.29 to 1.29.
    """
    if d == 0:
        return np.column_stack([0.5 * s + 0.25 * np.sin(np.pi * s), 0.5 * (1 - np.cos(np.pi * s / 2))])
    if d == 1:
        return np.column_stack([0.5 + 0.25 * np.pi * np.cos(np.pi * s), 0.25 * np.pi * np.sin(np.pi * s / 2)])
    return np.column_stack([-0.25 * np.pi**2 * np.sin(np.pi * s), 0.125 * np.pi**2 * np.cos(np.pi * s / 2)])


def _uniform_duration(robot, v_max, a_max, tau_max) -> float:
    """The least time of the path at one constant path speed c that keeps the limits at 20 001 points of it.

    v = q' c, q̈ = q'' c², τ = RNEA(q, q' c, q'' c²) = A c² + g (RNEA is quadratic in a common speed scale).
    The jumps to and from c at the ends are not counted: the fastest uniform timing there can be.
    """
    s = np.linspace(0.0, 2.0, 20_001)
    q, d1, d2 = _path(s), _path(s, 1), _path(s, 2)
    model, data = robot.model, robot.model.createData()
    zero = np.zeros(2)
    g = np.array([pin.rnea(model, data, x, zero, zero) for x in q])
    A = np.array([pin.rnea(model, data, x, v, a) for x, v, a in zip(q, d1, d2, strict=True)]) - g
    with np.errstate(divide="ignore"):
        c2 = [
            (np.asarray(v_max) / np.abs(d1)) ** 2,
            np.asarray(a_max) / np.abs(d2),
            (np.asarray(tau_max) - np.sign(A) * g) / np.abs(A),
        ]
    return 2.0 / np.sqrt(min(float(np.min(x)) for x in c2))


def test_time_optimal_is_faster_than_any_uniform_speed_within_the_limits(two_link):
    """A data path retimed time-optimally beats the same path at any uniform speed within the limits.

    The fastest uniform speed is held back everywhere by the path's hardest place; the retimed motion stays on the path.
    """
    limits = {"v": [2.0, 2.0], "a": [30.0, 30.0], "tau": [15.0, 5.0]}
    timing = Timing.of("time_optimal", velocity_limit=limits["v"], acceleration_limit=limits["a"],
                       torque_limit=limits["tau"])  # fmt: skip
    traj = trajectory_for(trajectory_from_samples(PATH_S, _path(PATH_S), timing=timing), two_link)
    uniform = _uniform_duration(two_link, limits["v"], limits["a"], limits["tau"])
    assert traj.t_end < uniform, (traj.t_end, uniform)  # measured 0.924 s against 1.285 s
    s = traj.sample(np.linspace(0.0, traj.t_end, 4001))
    dense = np.linspace(0.0, 2.0, 200_001)
    along = dense[np.searchsorted(_path(dense)[:, 1], s.q[:, 1]).clip(0, len(dense) - 1)]  # q₂ rises along s
    np.testing.assert_allclose(s.q[:, 0], _path(along)[:, 0], atol=1e-4)  # 1e-5 of ds per 1e-5 step of s


def test_limits_below_the_torque_that_holds_the_arm_are_refused_naming_the_joint(tmp_path, capsys):
    """A torque limit below gravity's at the path's end, where the arm holds still: one line naming the joint."""
    toml = tmp_path / "motion.toml"
    toml.write_text('[trajectory]\nkind = "waypoints"\npositions = [[0.0, 0.0], [0.8, 1.2], [1.5, 0.3]]\n'
                    'timing = "time_optimal"\ntorque_limit = [5.0, 5.0]\n')  # fmt: skip
    code = main(["simulate", "--trajectory", str(toml), "--out", str(tmp_path / "o"), "--no-figures", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert "infeasible limits" in err and "path's end" in err and "'joint1'" in err and "torque limit 5" in err


def test_toppra_s_own_failure_is_one_line(tmp_path, capsys):
    """TOPP-RA's own failure (an uncontrollable path) is one line with the limits, exit 2.

    Up past the horizontal and back with 6 N m where holding takes 11.9 N m (the ends hang, holding with none):
    with 8 N m the arm swings through in 1.10 s; with 6 it cannot.
    """
    toml = tmp_path / "motion.toml"
    toml.write_text('[trajectory]\nkind = "waypoints"\npositions = [[0.0, 0.0], [1.5, 0.3], [0.0, 0.0]]\n'
                    'timing = "time_optimal"\ntorque_limit = [6.0, 5.0]\n')  # fmt: skip
    code = main(["simulate", "--trajectory", str(toml), "--out", str(tmp_path / "o"), "--no-figures", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert "infeasible limits: TOPP-RA finds no motion" in err and "torque [6, 5]" in err
    swing = trajectory_from_dict({"kind": "waypoints", "positions": [[0.0, 0.0], [1.5, 0.3], [0.0, 0.0]],
                                  "timing": "time_optimal", "torque_limit": [8.0, 5.0]}, 2)  # fmt: skip
    assert 0.5 < trajectory_for(swing, ctc.load_robot("two_link")).t_end < 2.0


JERK = {
    "kind": "waypoints",
    "positions": [[0.0, 0.0], [0.8, 1.2], [1.5, 0.3]],
    "timing": "jerk_limited",
    "velocity_limit": [3.0, 4.0],
    "acceleration_limit": [20.0, 30.0],
    "jerk_limit": [200.0, 300.0],
}


def test_jerk_limited_motion_keeps_its_limits_and_stops_at_every_waypoint(two_link):
    """Ruckig's motion: |v|, |q̈|, |jerk| within their limits; at rest at every waypoint, which it reaches together."""
    traj = trajectory_for(trajectory_from_dict(JERK, 2), two_link)
    t = np.linspace(0.0, traj.t_end, 20_001)
    s = traj.sample(t)
    assert np.all(np.abs(s.v) <= np.array(JERK["velocity_limit"]) * (1 + 1e-9))
    assert np.all(np.abs(s.a) <= np.array(JERK["acceleration_limit"]) * (1 + 1e-9))
    jerk = np.diff(s.a, axis=0) / np.diff(t)[:, None]
    assert np.all(np.abs(jerk) <= np.array(JERK["jerk_limit"]) * (1 + 1e-6))
    stops = traj.motion.starts
    at = traj.sample(stops)
    np.testing.assert_allclose(at.q, JERK["positions"], atol=1e-9)
    np.testing.assert_allclose(at.v, 0.0, atol=1e-9)
    assert float(np.max(np.abs(s.v))) > 0.9 * 3.0  # not slow: some joint near its speed limit


@pytest.mark.parametrize(
    ("keys", "key"),
    [
        ({"timing": "fastest"}, "trajectory.timing"),
        ({"acceleration_limit": "urdf"}, "trajectory.acceleration_limit"),
        ({"velocity_limit": [3.0, -1.0]}, "trajectory.velocity_limit"),
        ({"jerk_limit": 100.0}, "trajectory.jerk_limit"),
        ({"velocity_limit": [3.0, 4.0, 5.0]}, "trajectory.velocity_limit"),
    ],
)
def test_timing_keys_that_do_not_fit_are_named(two_link, keys, key):
    """Timing keys that do not fit are refused by key.

    An unknown timing, acceleration limits "from the URDF" (it has none), negative limits, a jerk limit for TOPP-RA,
    limits of the wrong length.
    """
    with pytest.raises(InvalidConfig) as err:
        trajectory_for(trajectory_from_dict({**CONTRACT, **keys}, None), two_link)
    assert err.value.key == key


def test_jerk_limited_needs_its_limits_and_refuses_a_torque_limit():
    """Jerk-limited timing without a jerk limit, or with a torque limit, is refused by key."""
    no_jerk = {k: v for k, v in JERK.items() if k != "jerk_limit"}
    with pytest.raises(InvalidConfig, match=r"jerk_limit.*required"):
        trajectory_from_dict(no_jerk, 2)
    with pytest.raises(InvalidConfig, match="torque_limit"):
        trajectory_from_dict({**JERK, "torque_limit": "urdf"}, 2)
