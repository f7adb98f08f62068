"""Via points that keep moving (issue 22): the C² spline, minimum-jerk, and the old quintic pieces.

The C² spline is the default of kind "waypoints"; the quintic pieces stay by name, and for every table ctc saved before.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
import tomli_w
from trajectories.motions import rest_to_rest

from ctc.trajectories import Waypoints, WaypointSpline, trajectory_from_dict

TIMES = [0.0, 0.8, 1.5, 3.0, 3.4]
POSITIONS = [[0.0, 0.0], [1.0, -0.5], [0.3, 0.9], [0.6, 0.1], [0.2, 0.4]]


def table(**keys) -> dict:
    return {"kind": "waypoints", "times": TIMES, "positions": POSITIONS, **keys}


@pytest.mark.parametrize("interpolation", [None, "spline", "minimum_jerk"])
def test_waypoints_hit_their_knots_and_the_acceleration_is_continuous(interpolation):
    """Knots hit at their times to 1e-14; q̈ has no jump across interior knots (≤ 1e-9); at rest at both ends."""
    keys = {} if interpolation is None else {"interpolation": interpolation}
    traj = trajectory_from_dict(table(**keys), 2)
    times, positions = np.array(TIMES), np.array(POSITIONS)
    np.testing.assert_allclose(traj.sample(times).q, positions, rtol=0, atol=1e-14)
    eps = 1e-12  # a continuous q̈ moves by |jerk| · 2 eps ≈ 1e-10 here; a step of q̈ would show its size
    left, right = traj.sample(times[1:-1] - eps), traj.sample(times[1:-1] + eps)
    assert float(np.max(np.abs(left.a - right.a))) <= 1e-9
    ends = traj.sample([times[0], times[-1]])
    np.testing.assert_allclose(ends.v, 0.0, atol=1e-12)
    np.testing.assert_allclose(ends.a, 0.0, atol=1e-11)


def test_the_default_keeps_moving_through_the_knots():
    """Waypoints without interpolation are the C² spline: q̈ at interior knots is not forced to zero."""
    traj = trajectory_from_dict(table(), 2)
    assert isinstance(traj, WaypointSpline) and traj.interpolation == "spline"
    knots = traj.sample(np.array(TIMES[1:-1])).a
    assert float(np.min(np.max(np.abs(knots), axis=1))) > 1.0  # [rad/s²]; the quintic pieces have 0 there


def test_a_motion_resampled_as_waypoints_keeps_its_feed_forward_acceleration():
    """A rest-to-rest motion resampled at 100 Hz as waypoints: the default's q̈ errs by < 0.1 % of its peak.

    The quintic pieces (zero acceleration at every knot) err by the peak itself (measured: 100 %; the default 0.08 %).
    """
    t = np.linspace(0.0, 1.0, 101)
    spline = trajectory_from_dict({"kind": "waypoints", "times": t.tolist(), "positions": rest_to_rest(t).tolist()}, 2)
    old = {"kind": "waypoints", "interpolation": "quintic_pieces", "times": t.tolist()}
    pieces = trajectory_from_dict({**old, "positions": rest_to_rest(t).tolist()}, 2)
    dense = np.linspace(0.0, 1.0, 4001)
    truth = rest_to_rest(dense, 2)
    peak = np.max(np.abs(truth), axis=0)
    spline_err = np.max(np.abs(spline.sample(dense).a - truth), axis=0) / peak
    pieces_err = np.max(np.abs(pieces.sample(dense).a - truth), axis=0) / peak
    assert np.all(spline_err < 1e-3), spline_err
    assert np.all(pieces_err > 0.5), pieces_err


def _jerk_energy(traj, t0: float, t1: float) -> np.ndarray:
    """∫ (d q̈/dt)² dt per joint over [t0, t1], from differences of q̈ on 2·10⁵ intervals (q̈ is continuous)."""
    t = np.linspace(t0, t1, 200_001)
    a = traj.sample(t).a
    return np.sum(np.diff(a, axis=0) ** 2, axis=0) / (t[1] - t[0])


def test_minimum_jerk_has_less_jerk_than_the_c2_spline_on_the_same_knots():
    """On the same knots (and on seeded random ones), ∫ jerk² of "minimum_jerk" is below the C² spline's."""
    rng = np.random.default_rng(22)
    cases = [(TIMES, POSITIONS)]
    for _ in range(5):
        k = int(rng.integers(2, 7))
        cases.append((np.cumsum(rng.uniform(0.3, 1.5, k)).tolist(), rng.uniform(-1.5, 1.5, (k, 3)).tolist()))
    for times, positions in cases:
        n = len(positions[0])
        c2 = trajectory_from_dict({"kind": "waypoints", "times": times, "positions": positions}, n)
        mj = trajectory_from_dict({"kind": "waypoints", "interpolation": "minimum_jerk", "times": times,
                                   "positions": positions}, n)  # fmt: skip
        j_c2, j_mj = _jerk_energy(c2, times[0], times[-1]), _jerk_energy(mj, times[0], times[-1])
        moving = np.ptp(np.array(positions), axis=0) > 0
        assert np.all(j_mj[moving] < j_c2[moving]), (j_mj, j_c2)


def test_minimum_jerk_between_two_waypoints_is_the_textbook_quintic():
    """Two waypoints: q = p0 + Δ(10u³ − 15u⁴ + 6u⁵) and ∫ jerk² = 720 Δ² / T⁵ (Flash & Hogan)."""
    p0, p1, t0, T = np.array([0.2, -1.0]), np.array([1.4, 0.5]), 0.5, 1.7
    traj = WaypointSpline([t0, t0 + T], [p0, p1], "minimum_jerk")
    t = np.linspace(t0, t0 + T, 501)
    u = ((t - t0) / T)[:, None]
    np.testing.assert_allclose(traj.sample(t).q, p0 + (p1 - p0) * (10 * u**3 - 15 * u**4 + 6 * u**5), atol=1e-13)
    np.testing.assert_allclose(_jerk_energy(traj, t0, t0 + T), 720 * (p1 - p0) ** 2 / T**5, rtol=1e-6)


def test_the_quintic_pieces_by_name_and_for_tables_saved_before():
    """Interpolation "quintic_pieces", or a table with velocities (as ctc saved waypoints before): the old pieces."""
    by_name = trajectory_from_dict(table(interpolation="quintic_pieces"), 2)
    saved = {"kind": "waypoints", "times": TIMES, "positions": POSITIONS, "velocities": by_name.to_dict()["velocities"]}
    old = trajectory_from_dict(saved, 2)
    assert isinstance(by_name, Waypoints) and old == by_name == Waypoints(TIMES, POSITIONS)
    np.testing.assert_allclose(old.sample(TIMES).a, 0.0, atol=1e-12)


@pytest.mark.parametrize("keys", [{}, {"interpolation": "minimum_jerk"}, {"interpolation": "quintic_pieces"}])
def test_waypoint_kinds_round_trip_through_toml(keys):
    """to_dict → TOML → trajectory_from_dict gives the same trajectory (its interpolation written out)."""
    traj = trajectory_from_dict(table(**keys), 2)
    back = trajectory_from_dict(tomllib.loads(tomli_w.dumps({"trajectory": traj.to_dict()}))["trajectory"], 2)
    assert back == traj and back.to_dict()["interpolation"] == keys.get("interpolation", "spline")
    np.testing.assert_array_equal(back.sample(np.linspace(-1, 4, 51)).q, traj.sample(np.linspace(-1, 4, 51)).q)


@pytest.mark.parametrize(
    ("keys", "key", "words"),
    [
        ({"interpolation": "linear"}, "trajectory.interpolation", ["unknown interpolation 'linear'", "minimum_jerk"]),
        ({"interpolation": "spline", "velocities": [[0, 0]] * 5}, "trajectory.velocities", ["quintic_pieces"]),
        ({"velocity_limit": 2.0}, "trajectory.velocity_limit", ["timing"]),
        ({"interpolation": "quintic_pieces", "timing": "time_optimal"}, "trajectory.timing", ["stop at every"]),
    ],
)
def test_waypoint_keys_that_do_not_fit_are_named(keys, key, words):
    """An unknown interpolation, velocities of a spline, a limit without a timing: refused by key."""
    from ctc.exceptions import InvalidConfig

    with pytest.raises(InvalidConfig) as err:
        trajectory_from_dict(table(**keys), 2)
    assert err.value.key == key
    for w in words:
        assert w in str(err.value)
