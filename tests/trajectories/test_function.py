"""A trajectory wrapping the user's function (issue 22): it runs in ctc.simulate, and saving it is refused by name."""

from __future__ import annotations

import numpy as np
import pytest
from trajectories.motions import smooth_motion

import ctc
from ctc.exceptions import InvalidConfig, InvalidTrajectory


def my_motion(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The user's motion: q, v, a of :func:`smooth_motion` at the times t."""
    return smooth_motion(t), smooth_motion(t, 1), smooth_motion(t, 2)


@pytest.mark.parametrize("vectorized", [True, False])
def test_a_function_trajectory_is_sampled_as_the_function_says(vectorized):
    """q, v, a are the function's at every time, whether it takes an array of times or one time."""
    if vectorized:
        traj = ctc.FunctionTrajectory(my_motion, 2)
    else:
        traj = ctc.FunctionTrajectory(lambda t: tuple(x[0] for x in my_motion(np.array([t]))), 2, vectorized=False)
    t = np.linspace(0.0, 3.0, 31)
    s = traj.sample(t)
    for got, d in zip((s.q, s.v, s.a), range(3), strict=True):
        np.testing.assert_array_equal(got, smooth_motion(t, d))


def test_computed_torque_tracks_a_consistent_function_to_round_off(two_link):
    """ctc.simulate runs it: computed torque on the exact arm tracks the analytic motion to 1e-10 rad."""
    result = ctc.simulate(two_link, None, ctc.FunctionTrajectory(my_motion, 2), duration=2.0, engine="python")
    assert float(np.max(np.abs(result.e))) <= 1e-10


def test_saving_a_function_trajectory_is_refused_naming_the_function(two_link, tmp_path):
    """A run spec (a run folder, a sweep) cannot hold a Python function: refused, naming it, not described wrongly."""
    traj = ctc.FunctionTrajectory(my_motion, 2)
    with pytest.raises(InvalidConfig, match=r"my_motion cannot be saved in a run spec") as err:
        ctc.RunSpec.from_objects(two_link, None, traj, duration=0.5)
    assert err.value.key == "trajectory"
    spec = ctc.RunSpec(trajectory=traj)
    with pytest.raises(InvalidConfig, match="my_motion"):
        spec.save(tmp_path / "config.toml")
    assert not (tmp_path / "config.toml").exists()


@pytest.mark.parametrize(
    ("function", "words"),
    [
        (lambda t: (t, t), ["expected (q, v, a)"]),
        (lambda t: (np.zeros((len(t), 3)),) * 3, ["q has shape", "expected"]),
        (lambda t: (np.zeros((len(t), 2)), np.full((len(t), 2), np.nan), np.zeros((len(t), 2))), ["v is not finite"]),
    ],
)
def test_bad_results_of_the_function_are_named(function, words):
    """Results that are not three arrays of shape (N, n), or not finite: InvalidTrajectory naming the function."""
    traj = ctc.FunctionTrajectory(function, 2)
    with pytest.raises(InvalidTrajectory) as err:
        traj.sample([0.0, 0.5])
    assert "function " in str(err.value) and "<lambda>" in str(err.value)
    for w in words:
        assert w in str(err.value)
