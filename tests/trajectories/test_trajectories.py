"""Desired trajectories: analytical derivatives, boundary conditions, configs, validation, limits."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pinocchio as pin
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.robot import Robot, load_robot
from ctc.trajectories import (
    TRAJECTORY_KINDS,
    Quintic,
    Sinusoid,
    Trajectory,
    Trapezoid,
    Waypoints,
    limit_violations,
    paper_trajectory,
    random_reach,
    trajectory_from_dict,
    velocity_coordinates,
)

H = 1e-5  # finite-difference step [s]
FD_TOL = 1e-6  # central differences err by H²·q'''/6 + eps·|q|/H: measured ≤ 5e-8 on these examples


def _fd_errors(traj: Trajectory, ts: np.ndarray) -> tuple[float, float]:
    """Max |v − Δq/Δt| and |a − Δv/Δt| (central differences, step H) at the times ts."""
    s, plus, minus = traj.sample(ts), traj.sample(ts + H), traj.sample(ts - H)
    v_fd = (plus.q - minus.q) / (2 * H)
    a_fd = (plus.v - minus.v) / (2 * H)
    return float(np.max(np.abs(s.v - v_fd))), float(np.max(np.abs(s.a - a_fd)))


def _away_from(ts: np.ndarray, kinks: list[float], gap: float = 1e-3) -> np.ndarray:
    """The times of ts farther than gap from every kink (where a derivative jumps)."""
    keep = np.ones(ts.shape, dtype=bool)
    for k in kinks:
        keep &= np.abs(ts - k) > gap
    return ts[keep]


def _two_joint_examples() -> dict[str, Trajectory]:
    return {
        "quintic": Quintic([0.2, -1.0], [1.4, 0.5], duration=1.7, t_start=0.3),
        "trapezoid": Trapezoid([0.0, 1.0], [2.0, 0.7], v_max=[1.0, 2.0], a_max=[2.0, 3.0], t_start=0.5),
        "sinusoid": Sinusoid([0.5, -1.2], [0.4, 1.1], phase=[0.3, -2.0], offset=[0.1, 0.2]),
        "waypoints": Waypoints([0.0, 0.8, 1.5, 3.0], [[0.0, 0.0], [1.0, -0.5], [0.3, 0.9], [0.6, 0.1]]),
    }


# ---------------------------------------------------------------- derivatives


@pytest.mark.parametrize("kind", ["quintic", "sinusoid", "waypoints"])
def test_v_and_a_match_central_differences(kind):
    """The analytical v and a equal dq/dt and dv/dt to 1e-6 at 400 seeded times, inside and outside the motion."""
    traj = _two_joint_examples()[kind]
    ts = np.random.default_rng(3).uniform(-0.5, 4.0, 400)
    if kind == "quintic":  # the jerk jumps at both ends; keep away from those two kinks
        ts = _away_from(ts, [0.3, 2.0])
    ev, ea = _fd_errors(traj, ts)
    assert ev <= FD_TOL
    assert ea <= FD_TOL


def test_trapezoid_v_and_a_match_central_differences_between_switches():
    """Away from its phase switches (where a jumps) a trapezoid's v and a match central differences to 1e-6."""
    traj = _two_joint_examples()["trapezoid"]
    t0, T = traj.t_start, traj.duration
    kinks = [t0, t0 + T, *(t0 + traj.acceleration_time), *(t0 + T - traj.acceleration_time)]
    ts = _away_from(np.random.default_rng(4).uniform(-0.5, 4.0, 400), kinks)
    assert ts.size > 300
    ev, ea = _fd_errors(traj, ts)
    assert ev <= FD_TOL
    assert ea <= FD_TOL


def test_sample_shapes_and_scalar_time():
    """A scalar time gives N = 1; an array of N times gives (N,) and (N, n) arrays."""
    for traj in _two_joint_examples().values():
        one = traj.sample(0.7)
        assert one.t.shape == (1,) and one.q.shape == one.v.shape == one.a.shape == (1, 2)
        many = traj.sample(np.linspace(0, 1, 7))
        assert many.t.shape == (7,) and many.q.shape == (7, 2) and many.n == 2


def test_every_kind_provides_n_duration_t_end_and_q_des_is_constant_after_t_end():
    """Every kind has n = 2 here, t_end = t_start + duration (None for a sinusoid), and q_des constant from t_end."""
    for kind, traj in _two_joint_examples().items():
        assert traj.n == 2, kind
        if traj.t_end is None:
            assert traj.duration is None, kind
            continue
        assert traj.t_end == pytest.approx(traj.t_start + traj.duration, rel=1e-15), kind
        after = traj.sample(np.linspace(traj.t_end, traj.t_end + 2.0, 5))
        np.testing.assert_array_equal(after.q, np.broadcast_to(after.q[0], after.q.shape), err_msg=kind)
        np.testing.assert_array_equal(after.v, 0.0, err_msg=kind)


def test_a_kind_without_the_simulator_properties_cannot_be_built():
    """Trajectory declares n, duration and t_end abstract: a kind that lacks one cannot be instantiated."""

    class Incomplete(Trajectory):
        kind = "incomplete"

        @property
        def n(self) -> int:
            return 1

        def sample(self, t):
            raise NotImplementedError

        def to_dict(self):
            return {"kind": self.kind}

    with pytest.raises(TypeError, match="duration"):
        Incomplete()


# ---------------------------------------------------------------- quintic


def test_quintic_is_the_textbook_minimum_jerk_profile():
    """A quintic is q0 + Δq(10u³ − 15u⁴ + 6u⁵), at rest at both ends, constant outside, peaks 15/8·Δq/T at mid-time."""
    q0, q1, T, t0 = np.array([0.2, -1.0]), np.array([1.4, 0.5]), 1.7, 0.3
    traj = Quintic(q0, q1, duration=T, t_start=t0)
    ts = np.linspace(t0, t0 + T, 101)
    u = ((ts - t0) / T)[:, None]
    assert np.max(np.abs(traj.sample(ts).q - (q0 + (q1 - q0) * (10 * u**3 - 15 * u**4 + 6 * u**5)))) <= 1e-14
    ends = traj.sample([t0 - 1.0, t0, t0 + T, t0 + T + 1.0])
    np.testing.assert_allclose(ends.q, [q0, q0, q1, q1], atol=1e-15)
    np.testing.assert_allclose(ends.v, 0.0, atol=1e-15)
    np.testing.assert_allclose(ends.a, 0.0, atol=1e-15)
    mid = traj.sample(t0 + T / 2)
    np.testing.assert_allclose(mid.v[0], 15 / 8 * (q1 - q0) / T, rtol=1e-14)
    assert np.max(np.abs(traj.sample(np.linspace(t0, t0 + T, 2001)).v)) <= 15 / 8 * 1.5 / T + 1e-12
    assert traj.t_end == t0 + T


# ---------------------------------------------------------------- trapezoid


def _textbook_time(distance: float, v_max: float, a_max: float) -> float:
    """Time-optimal rest-to-rest time of one joint (written here independently of the module)."""
    if distance * a_max >= v_max**2:
        return distance / v_max + v_max / a_max  # accelerate v/a, cruise, brake v/a
    return 2 * math.sqrt(distance / a_max)  # triangle: accelerate to sqrt(a D), brake


def test_trapezoid_hand_computed_cases():
    """0 → 2 rad at 1 rad/s, 2 rad/s² takes 2/1 + 1/2 = 2.5 s; 0 → 0.25 rad is a triangle of 2·sqrt(0.125) s."""
    trap = Trapezoid(0.0, 2.0, v_max=1.0, a_max=2.0)
    assert trap.duration == pytest.approx(2.5, rel=1e-14)
    s = trap.sample([0.25, 0.5, 1.25, 2.0, 2.25, 2.5])
    np.testing.assert_allclose(s.q[:, 0], [0.0625, 0.25, 1.0, 1.75, 1.9375, 2.0], rtol=1e-13)
    np.testing.assert_allclose(s.v[:, 0], [0.5, 1.0, 1.0, 1.0, 0.5, 0.0], atol=1e-13)
    tri = Trapezoid(0.0, 0.25, v_max=1.0, a_max=2.0)
    assert tri.duration == pytest.approx(2 * math.sqrt(0.125), rel=1e-14)
    peak = tri.sample(tri.duration / 2).v[0, 0]
    assert peak == pytest.approx(math.sqrt(2.0 * 0.25), rel=1e-12)  # sqrt(a D) < v_max: no cruise


@settings(max_examples=60, deadline=None)
@given(
    q0=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    dq=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    v_max=st.lists(st.floats(0.1, 5), min_size=3, max_size=3),
    a_max=st.lists(st.floats(0.1, 20), min_size=3, max_size=3),
    t0=st.floats(-1, 1),
)
def test_trapezoid_synchronised_within_limits(q0, dq, v_max, a_max, t0):
    """All joints start at t_start and arrive at rest at t_start + T (T: the slowest joint's optimal time).

    And |v| ≤ v_max, |a| ≤ a_max on a grid of 3001 times.
    """
    q0, q1 = np.array(q0), np.array(q0) + np.array(dq)
    traj = Trapezoid(q0, q1, v_max=v_max, a_max=a_max, t_start=t0)
    dist = np.abs(q1 - q0)  # not |dq|: q0 + dq rounds
    expected_T = max(_textbook_time(d, v, a) for d, v, a in zip(dist, v_max, a_max, strict=True))
    assert traj.duration == pytest.approx(expected_T, rel=1e-12, abs=1e-15)
    s = traj.sample(np.linspace(t0 - 0.1, t0 + traj.duration + 0.1, 3001))
    assert np.all(np.abs(s.v) <= np.array(v_max) * (1 + 1e-9))
    assert np.all(np.abs(s.a) <= np.array(a_max) * (1 + 1e-12))
    end = traj.sample([t0, t0 + traj.duration])
    np.testing.assert_allclose(end.q, [q0, q1], atol=1e-12)
    np.testing.assert_allclose(end.v, 0.0, atol=1e-12)
    if traj.duration > 1e-3:  # every moving joint is still moving just before the common end
        moving = dist > 1e-6
        near_end = traj.sample(t0 + traj.duration * (1 - 1e-3)).v[0]
        assert np.all(np.abs(near_end[moving]) > 0)


def test_trapezoid_slowest_joint_is_time_optimal_and_others_slowed():
    """The slowest joint cruises at its v_max; a faster joint keeps a_max but cruises below its v_max."""
    traj = Trapezoid([0.0, 0.0], [3.0, 0.5], v_max=[1.0, 1.0], a_max=[1.0, 1.0])
    assert traj.duration == pytest.approx(4.0, rel=1e-14)  # 3/1 + 1/1
    v = traj.sample(np.linspace(0, 4, 4001)).v
    assert np.max(np.abs(v[:, 0])) == pytest.approx(1.0, rel=1e-12)
    # joint 2: D = 0.5 = v(4 − v) → v = 2 − sqrt(3.5) (hand-solved quadratic)
    assert np.max(np.abs(v[:, 1])) == pytest.approx(2 - math.sqrt(3.5), rel=1e-9)
    assert np.allclose(traj.sample(0.05).a[0], [1.0, 1.0], rtol=1e-14)


def test_trapezoid_at_rest_is_still():
    """q_start = q_end gives duration 0 and a constant motion."""
    traj = Trapezoid([1.0, 2.0], [1.0, 2.0], v_max=1.0, a_max=1.0)
    s = traj.sample([-1.0, 0.0, 1.0])
    assert traj.duration == 0.0
    np.testing.assert_array_equal(s.q, [[1.0, 2.0]] * 3)
    np.testing.assert_array_equal(s.v, 0.0)


# ---------------------------------------------------------------- waypoints


def test_waypoints_pass_through_every_waypoint_c2():
    """Waypoints: q = p_k at t_k with the documented default v and a = 0 there; q, v, a continuous; constant outside."""
    times = np.array([0.0, 0.8, 1.5, 3.0])
    pos = np.array([[0.0, 0.0], [1.0, -0.5], [0.3, 0.9], [0.6, 0.1]])
    traj = Waypoints(times, pos)
    at = traj.sample(times)
    np.testing.assert_allclose(at.q, pos, atol=1e-14)
    slope = np.diff(pos, axis=0) / np.diff(times)[:, None]
    expected_v = np.vstack([np.zeros(2), (slope[:-1] + slope[1:]) / 2, np.zeros(2)])
    np.testing.assert_allclose(at.v, expected_v, atol=1e-13)
    np.testing.assert_allclose(at.a, 0.0, atol=1e-12)
    eps = 1e-9
    left, right = traj.sample(times[1:-1] - eps), traj.sample(times[1:-1] + eps)
    for x, y, tol in ((left.q, right.q, 1e-8), (left.v, right.v, 1e-7), (left.a, right.a, 1e-6)):
        assert np.max(np.abs(x - y)) <= tol
    out = traj.sample([-1.0, 4.0])
    np.testing.assert_array_equal(out.q, [pos[0], pos[-1]])
    np.testing.assert_array_equal(out.v, 0.0)
    assert traj.duration == 3.0 and traj.t_end == 3.0


def test_waypoints_with_given_velocities():
    """Given waypoint velocities are met; FD of q still matches v to 1e-6."""
    vel = [[0.0], [2.0], [-1.0], [0.0]]
    traj = Waypoints([0.0, 1.0, 2.0, 4.0], [[0.0], [1.0], [0.5], [0.5]], velocities=vel)
    np.testing.assert_allclose(traj.sample([0.0, 1.0, 2.0, 4.0]).v, vel, atol=1e-12)
    ev, ea = _fd_errors(traj, np.random.default_rng(5).uniform(-1, 5, 300))
    assert ev <= FD_TOL and ea <= FD_TOL


# ---------------------------------------------------------------- the paper's default


def test_paper_trajectory_formula_and_ranges():
    """The paper default is 0.75(1 − cos 2t), 1 − cos 3t: q1 ∈ [0, 1.5], q2 ∈ [0, 2] (ends reached), at rest at 0."""
    traj = paper_trajectory()
    ts = np.linspace(0.0, 10.0, 100_001)
    s = traj.sample(ts)
    np.testing.assert_allclose(s.q[:, 0], 0.75 * (1 - np.cos(2 * ts)), atol=1e-12)
    np.testing.assert_allclose(s.q[:, 1], 1.0 * (1 - np.cos(3 * ts)), atol=1e-12)
    assert -1e-12 <= s.q[:, 0].min() and s.q[:, 0].max() <= 1.5 + 1e-12
    assert -1e-12 <= s.q[:, 1].min() and s.q[:, 1].max() <= 2.0 + 1e-12
    assert s.q[:, 0].max() > 1.5 - 1e-6 and s.q[:, 1].max() > 2.0 - 1e-6
    np.testing.assert_allclose(s.q[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(s.v[0], 0.0, atol=1e-12)
    assert traj.n == 2 and traj.duration is None


# ---------------------------------------------------------------- dict / TOML round trips


def test_round_trip_through_toml_for_every_kind():
    """to_dict → TOML text → trajectory_from_dict gives an equal trajectory, for every kind."""
    examples = {**_two_joint_examples(), "paper": paper_trajectory()}
    for traj in examples.values():
        text = tomli_w.dumps({"trajectory": traj.to_dict()})
        back = trajectory_from_dict(tomllib.loads(text)["trajectory"], traj.n)
        assert back == traj
        assert back != Quintic([9.0, 9.0], [8.0, 8.0], 1.0)
    assert trajectory_from_dict({"kind": "paper"}, 2) == paper_trajectory()
    joint_kinds = {"quintic", "trapezoid", "sinusoid", "waypoints", "data", "fourier", "paper"}
    assert set(TRAJECTORY_KINDS) == joint_kinds | {"task_line", "task_circle", "task_waypoints", "task_data"}


finite = st.floats(-10, 10)
pos_num = st.floats(0.01, 10)


@st.composite
def random_trajectories(draw) -> Trajectory:
    """Random valid trajectories of every kind, 1 to 4 joints."""
    n = draw(st.integers(1, 4))
    vec = st.lists(finite, min_size=n, max_size=n)
    kind = draw(st.sampled_from(["quintic", "trapezoid", "sinusoid", "waypoints"]))
    if kind == "quintic":
        return Quintic(draw(vec), draw(vec), draw(pos_num), draw(finite))
    if kind == "trapezoid":
        pvec = st.lists(pos_num, min_size=n, max_size=n)
        return Trapezoid(draw(vec), draw(vec), draw(pvec), draw(pvec), draw(finite))
    if kind == "sinusoid":
        return Sinusoid(draw(vec), draw(st.lists(pos_num, min_size=n, max_size=n)), draw(vec), draw(vec))
    k = draw(st.integers(2, 5))
    times = np.cumsum([draw(finite), *draw(st.lists(pos_num, min_size=k - 1, max_size=k - 1))])
    return Waypoints(times, draw(st.lists(vec, min_size=k, max_size=k)))


@settings(max_examples=80, deadline=None)
@given(random_trajectories())
def test_round_trip_random_parameters(traj):
    """For random valid parameters of every kind, trajectory_from_dict(t.to_dict(), t.n) == t and samples agree."""
    back = trajectory_from_dict(traj.to_dict(), traj.n)
    assert back == traj
    ts = np.linspace(-1, 5, 13)
    np.testing.assert_array_equal(back.sample(ts).q, traj.sample(ts).q)


def test_scalars_broadcast_in_configs():
    """A scalar per-joint value in a config is broadcast to the n joints."""
    traj = trajectory_from_dict({"kind": "trapezoid", "q_start": 0, "q_end": [1, 2, 3], "v_max": 1, "a_max": 2.5}, 3)
    assert traj == Trapezoid([0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [1.0] * 3, [2.5] * 3)
    sin = trajectory_from_dict({"kind": "sinusoid", "amplitude": 1, "frequency_hz": 0.5}, 3)
    assert sin.n == 3 and np.array_equal(sin.amplitude, [1.0, 1.0, 1.0])


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: Quintic([0, 0], [1, 1], duration=0.0), ["duration", "positive", "0.0"]),
        (lambda: Quintic([0, 0], [1, 1], duration=-1.0), ["duration", "positive", "-1.0"]),
        (lambda: Quintic([0, 0], [1, np.nan], duration=1.0), ["q_end", "finite"]),
        (lambda: Quintic([0, 0], [1, 1, 1], duration=1.0), ["q_end", "expected 2", "got 3"]),
        (lambda: Quintic([0, 0], [1, 1], duration=np.inf), ["duration", "finite"]),
        (lambda: Quintic([0, 0], [1, 1], duration=1.0, t_start="soon"), ["t_start", "numbers", "soon"]),
        (lambda: Trapezoid(0, 1, v_max=-1.0, a_max=1.0), ["v_max", "positive", "-1.0"]),
        (lambda: Trapezoid(0, 1, v_max=1.0, a_max=0.0), ["a_max", "positive", "0.0"]),
        (lambda: Trapezoid([0, 0], [1, 1], v_max=[1, 1, 1], a_max=1.0), ["v_max", "expected 2", "got 3"]),
        (lambda: Sinusoid(1.0, -0.5), ["frequency_hz", "≥ 0", "-0.5"]),
        (lambda: Sinusoid([1.0, np.inf], 0.5), ["amplitude", "finite"]),
        (lambda: Sinusoid([1.0, 2.0], 0.5, n=3), ["amplitude", "expected a scalar or 3", "got 2"]),
        (lambda: Waypoints([0.0, 1.0, 1.0], [[0], [1], [2]]), ["times", "strictly increasing", "times[1] = 1.0"]),
        (lambda: Waypoints([0.0], [[0]]), ["times", "at least 2", "(1,)"]),
        (lambda: Waypoints([0.0, 1.0], [[0, 1], [1, 2], [2, 3]]), ["positions", "(2, n)", "(3, 2)"]),
        (lambda: Waypoints([0.0, 1.0], [[0], [1]], velocities=[[1.0], [0.0]]), ["velocities[0]", "zeros", "1.0"]),
        (lambda: Waypoints([0.0, 1.0], [[0], [1]], velocities=[[0.0, 0.0], [0.0, 0.0]]), ["velocities", "(2, 1)"]),
        (lambda: paper_trajectory().sample([0.0, np.nan]), ["t", "finite"]),
    ],
)
def test_invalid_trajectories_name_the_parameter(make, words):
    """Bad parameters raise InvalidTrajectory (a ValueError) naming the parameter and showing expected vs got."""
    with pytest.raises(InvalidTrajectory) as err:
        make()
    assert isinstance(err.value, ValueError)
    for w in words:
        assert w in str(err.value)


QUINTIC = {"kind": "quintic", "q_start": 0.0, "q_end": [1.0, 2.0], "duration": 2.0}


@pytest.mark.parametrize(
    ("d", "n", "key", "words"),
    [
        ({"kind": "spline"}, 2, "trajectory.kind", ["unknown trajectory kind 'spline'", "quintic", "waypoints"]),
        ({"q_end": 1.0}, 2, "trajectory.kind", ["missing", "paper"]),
        ({"kind": "sinusoid", "amplitde": 1.0, "frequency_hz": 1.0}, 2, "trajectory.amplitde", ["amplitude", "offset"]),
        ({**QUINTIC, "duration": "2 s"}, 2, "trajectory.duration", ["expected a number", "str"]),
        ({**QUINTIC, "duration": True}, 2, "trajectory.duration", ["expected a number", "bool"]),
        ({k: v for k, v in QUINTIC.items() if k != "duration"}, 2, "trajectory.duration", ["missing", "required"]),
        ({**QUINTIC, "q_end": [1.0, 2.0, 3.0]}, 2, "trajectory.q_end", ["expected 2 values", "got 3"]),
        ({**QUINTIC, "q_end": [1.0, "x"]}, 2, "trajectory.q_end", ["list of 2 numbers"]),
        ({"kind": "paper"}, 3, "trajectory.kind", ["two-link", "expected n = 2", "got 3"]),
        ({"kind": "paper", "duration": 1.0}, 2, "trajectory.duration", ["unknown key"]),
        ({"kind": "waypoints", "times": [0, 1], "positions": [[0, 0], [1]]}, 2, "trajectory.positions[1]", ["got 1"]),
        ({"kind": "waypoints", "times": "0 1", "positions": [0, 1]}, 2, "trajectory.times", ["list"]),
        ([1, 2], 2, "trajectory", ["table"]),
    ],
)
def test_invalid_configs_name_the_key(d, n, key, words):
    """Bad configs raise InvalidConfig whose key path names the key, with the reason and the valid choices."""
    with pytest.raises(InvalidConfig) as err:
        trajectory_from_dict(d, n)
    assert err.value.key == key
    assert key in str(err.value)
    for w in words:
        assert w in str(err.value)


def test_unknown_key_lists_valid_keys():
    """An unknown key's error carries the valid keys of that kind."""
    with pytest.raises(InvalidConfig) as err:
        trajectory_from_dict({"kind": "sinusoid", "amplitde": 1.0}, 2)
    assert set(err.value.valid) == {"kind", "amplitude", "frequency_hz", "phase", "offset"}


def test_invalid_values_in_config_name_the_parameter():
    """A well-typed but invalid value in a config raises InvalidTrajectory naming the parameter."""
    with pytest.raises(InvalidTrajectory, match=r"duration.*-1\.0"):
        trajectory_from_dict({**QUINTIC, "duration": -1.0}, 2)


# ---------------------------------------------------------------- random_reach


INERTIAL = '<inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>'
TIGHT_URDF = f"""<robot name="tight">
  <link name="base"/>
  <link name="l1">{INERTIAL}</link>
  <link name="l2">{INERTIAL}</link>
  <link name="l3">{INERTIAL}</link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-0.05" upper="0.1" velocity="0.01" effort="10"/></joint>
  <joint name="wrist" type="continuous"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/>
    <limit velocity="0.5" effort="10"/></joint>
  <joint name="slide" type="prismatic"><parent link="l2"/><child link="l3"/><axis xyz="1 0 0"/>
    <limit lower="-0.02" upper="0.01" velocity="0.001" effort="10"/></joint>
</robot>
"""
# trajectory coordinates (nv = 3): shoulder [rad], wrist angle [rad], slide [m]
TIGHT_LOWER = np.array([-0.05, -np.inf, -0.02])
TIGHT_UPPER = np.array([0.1, np.inf, 0.01])
TIGHT_V = np.array([0.01, 0.5, 0.001])


@pytest.fixture
def tight_robot(tmp_path) -> Robot:
    """Three joints (revolute, continuous, prismatic) with tight position and speed limits."""
    path = tmp_path / "tight.urdf"
    path.write_text(TIGHT_URDF)
    return load_robot(str(path))


def _check_reach(traj: Quintic, x0, lower, upper, v_limit, margin) -> None:
    s = traj.sample(np.linspace(-0.1, traj.duration + 0.1, 4001))
    span = np.where(np.isfinite(upper - lower), upper - lower, 0.0)
    limited = np.isfinite(lower)
    goal = traj.q_end
    assert np.all(goal[limited] >= lower[limited] + margin * span[limited] - 1e-15)
    assert np.all(goal[limited] <= upper[limited] - margin * span[limited] + 1e-15)
    assert np.all(np.abs(goal[~limited] - x0[~limited]) <= np.pi)
    assert np.all((s.q >= lower - 1e-15) & (s.q <= upper + 1e-15))
    assert np.all(np.abs(s.v) <= 0.9 * v_limit * (1 + 1e-12))  # documented: peak at most 90 % of the limit
    np.testing.assert_allclose(s.q[0], x0, atol=1e-15)
    np.testing.assert_allclose(s.v[0], 0.0, atol=1e-15)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_random_reach_two_link_within_limits(two_link, seed):
    """On the two-link arm (±π rad, 10 rad/s) the reach starts at q_ref = 0 at rest and stays inside the limits."""
    traj = random_reach(two_link, seed=seed)
    pi = np.array([np.pi, np.pi])
    _check_reach(traj, np.zeros(2), -pi, pi, np.array([10.0, 10.0]), 0.1)
    assert traj.duration == 2.0  # 15/8 · 2π·0.8 / 2 s < 9 rad/s: no lengthening needed
    assert traj == random_reach(two_link, seed=seed)
    assert traj != random_reach(two_link, seed=seed + 10)


@pytest.mark.parametrize("seed", [0, 7, 42])
def test_random_reach_tight_robot_lengthened_to_speed_limits(tight_robot, seed):
    """With tight limits the reach stays inside them and is lengthened until the worst joint peaks at 90 % of limit."""
    assert tight_robot.nq == 4 and tight_robot.nv == 3
    traj = random_reach(tight_robot, duration=2.0, seed=seed, margin=0.2)
    _check_reach(traj, np.zeros(3), TIGHT_LOWER, TIGHT_UPPER, TIGHT_V, 0.2)
    assert traj.duration > 2.0
    peak = np.max(np.abs(traj.sample(np.linspace(0, traj.duration, 20001)).v) / TIGHT_V)
    assert peak == pytest.approx(0.9, rel=1e-6)


def test_random_reach_starts_from_continuous_joint_angle(tight_robot):
    """A continuous joint at (cos 2.5, sin 2.5) starts at 2.5 rad, and pin.integrate maps the start back to q_ref."""
    q_ref = np.array([0.03, math.cos(2.5), math.sin(2.5), -0.01])
    robot = Robot(model=tight_robot.model, name="tight", source="test", q_ref=q_ref)
    traj = random_reach(robot, seed=3)
    np.testing.assert_allclose(traj.q_start, [0.03, math.atan2(math.sin(2.5), math.cos(2.5)), -0.01], atol=1e-14)
    model = robot.model
    np.testing.assert_allclose(pin.integrate(model, pin.neutral(model), traj.q_start), q_ref, atol=1e-14)
    assert abs(traj.q_end[1] - 2.5) <= np.pi
    np.testing.assert_allclose(velocity_coordinates(robot, q_ref), traj.q_start, atol=0)


def test_random_reach_refuses_a_start_outside_the_limits(tight_robot):
    """A reference configuration outside the position limits is refused, naming the joint."""
    robot = Robot(model=tight_robot.model, name="tight", source="test", q_ref=np.array([0.5, 1.0, 0.0, 0.0]))
    with pytest.raises(InvalidTrajectory, match=r"shoulder.*0\.5.*\[-0\.05, 0\.1\]"):
        random_reach(robot)
    with pytest.raises(InvalidTrajectory, match="margin"):
        random_reach(tight_robot, margin=0.5)
    with pytest.raises(InvalidTrajectory, match="duration"):
        random_reach(tight_robot, duration=0.0)


# ---------------------------------------------------------------- limit_violations


def test_limit_violations_finds_planted_violations():
    """A planted excursion above, below and over speed is reported per joint, with the name, worst value and time."""
    traj = Quintic([0.0, 0.0], [1.2, -0.5], duration=1.0)  # joint 0 ends 0.2 above 1.0; peak speed 15/8·1.2 = 2.25
    s = traj.sample(np.linspace(0, 2, 201))
    msgs = limit_violations(s, lower=[-1.0, -0.4], upper=[1.0, 1.0], v_limit=[2.0, np.inf], names=["hip", "knee"])
    assert len(msgs) == 3
    above = next(m for m in msgs if "above the upper" in m)
    assert above.startswith("joint 0 (hip)") and "1.2" in above and "limit 1" in above
    below = next(m for m in msgs if "below the lower" in m)
    assert below.startswith("joint 1 (knee)") and "-0.5" in below and "-0.4" in below
    speed = next(m for m in msgs if "speed" in m)
    assert speed.startswith("joint 0 (hip)") and "2.25" in speed and "t = 0.5 s" in speed


def test_limit_violations_empty_when_inside_and_checks_lengths():
    """A motion inside its limits gives no message; limits of the wrong length are refused."""
    s = paper_trajectory().sample(np.linspace(0, 10, 1001))
    assert limit_violations(s, lower=[-0.1, -0.1], upper=[1.6, 2.1], v_limit=np.inf) == []
    assert limit_violations(s, lower=-np.inf, upper=np.inf, v_limit=[1.6, 3.1]) == []
    with pytest.raises(InvalidTrajectory, match=r"upper.*expected a scalar or 2"):
        limit_violations(s, lower=0.0, upper=[1.0, 2.0, 3.0], v_limit=np.inf)


def _violations_one_by_one(s, lower, upper, v_limit) -> list[tuple[int, str, int]]:
    """(joint, which limit, samples outside) by comparing every sample, the test's own way (no early exits)."""
    found = []
    for i in range(s.n):
        q, speed = s.q[:, i], np.abs(s.v[:, i])
        for which, bad in (("below", q < lower[i]), ("above the upper", q > upper[i]), ("speed", speed > v_limit[i])):
            if bad.any():
                found.append((i, which, int(bad.sum())))
    return found


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_limit_violations_are_those_of_every_sample_compared(seed):
    """The messages are those of comparing each sample with its limits, whatever the samples and limits.

    NaN and ±inf among the samples, ±inf among the limits: one message per joint and limit crossed, with the
    count of samples outside.
    """
    rng = np.random.default_rng(seed)
    n, rows = int(rng.integers(1, 6)), int(rng.integers(1, 40))
    q, v = rng.normal(size=(rows, n)), 2 * rng.normal(size=(rows, n))
    q[rng.random((rows, n)) < 0.03], v[rng.random((rows, n)) < 0.03] = np.nan, np.inf
    lower, upper = rng.choice([-np.inf, -1.0, -3.0], n), rng.choice([np.inf, 1.0, 3.0], n)
    v_limit = rng.choice([np.inf, 1.0, 5.0], n)
    s = Quintic(np.zeros(n), np.ones(n), 1.0).sample(np.arange(rows) * 0.1)
    s = type(s)(t=s.t, q=q, v=v, a=v)
    msgs = limit_violations(s, lower, upper, v_limit)
    expected = _violations_one_by_one(s, lower, upper, v_limit)
    assert len(msgs) == len(expected)
    for msg, (i, which, count) in zip(msgs, expected, strict=True):
        assert msg.startswith(f"joint {i}:") and which in msg and f"outside at {count} of {rows} samples" in msg


@pytest.mark.parametrize("t_start", [-0.5, 0.0, 0.3, 3.0])
def test_quintic_rows_at_rest_and_moving_are_the_formula_of_each_time_alone(t_start):
    """Times before, during and after the motion: every row is, bit for bit, the sample of its time alone.

    Before the start q = q_start and after the end q = q_end exactly, with v = a = 0; the same unsorted.
    """
    traj = Quintic([0.1, -2.0, 3.0], [1.3, 0.5, -4.0], duration=1.7, t_start=t_start)
    ts = np.linspace(-1.0, 4.0, 1001)
    for times in (ts, ts[::-1].copy(), np.random.default_rng(2).permutation(ts)):
        s = traj.sample(times)
        alone = [traj.sample(np.array([t])) for t in times]
        for name in ("q", "v", "a"):
            assert np.concatenate([getattr(x, name) for x in alone]).tobytes() == getattr(s, name).tobytes()
        before, after = times < t_start, times > t_start + 1.7
        assert np.all(s.q[before] == traj.q_start) and np.all(s.q[after] == traj.q_end)
        assert not np.any(s.v[before | after]) and not np.any(s.a[before | after])


@pytest.mark.parametrize(
    ("q_end", "v_max", "a_max"),
    [([1e308, -1e308], [1e-300, 1.0], [1e-300, 1.0]), ([1.0, 1.0], [1e308, 1.0], [1e-308, 1.0])],
)
def test_a_trapezoid_whose_motion_time_overflows_is_refused_naming_its_limits(q_end, v_max, a_max):
    """Finite limits whose motion time (or its square) leaves double range: one InvalidTrajectory naming them.

    (Was an OverflowError traceback, or a joint silently left still.)
    """
    with pytest.raises(InvalidTrajectory, match=r"trapezoid: .*v_max .*a_max .*motion time"):
        Trapezoid([0.0, 0.0], q_end, v_max, a_max)
