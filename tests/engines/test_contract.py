"""The engines' contract: the health test of a row, the naming of a divergence, windows of a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ctc.controller import ComputedTorque
from ctc.engines.contract import DesiredGrid, LoopInput, divergence, unhealthy
from ctc.gains import Gains
from ctc.joints import entry_names
from ctc.robot import Robot, load_robot

INF, NAN = math.inf, math.nan


def row(q: list[float], v: list[float], tau: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.array(q), np.array(v), np.array(tau)


@pytest.mark.parametrize(
    ("q", "v", "tau", "v_bound", "tau_bound", "cause"),
    [
        ([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], 1e3, INF, None),
        ([NAN, 1.0], [0.0, 1.0], [0.0, 1.0], 1e3, INF, "non_finite"),
        ([0.0, 1.0], [1.0, NAN], [0.0, 1.0], 1e3, INF, "non_finite"),
        ([0.0, 1.0], [INF, 1.0], [0.0, 1.0], INF, INF, "non_finite"),  # not hidden by an infinite bound
        ([0.0, 1.0], [0.0, 1.0], [-INF, INF], INF, INF, "non_finite"),  # inf − inf in a sum is NaN: caught too
        ([0.0, 1.0], [0.0, -2000.0], [0.0, 1.0], 1e3, INF, "v_bound"),
        ([0.0, 1.0], [0.0, 2000.0], [0.0, -5.0], 1e3, 2.0, "tau_bound"),  # τ is tested before v, as in C++
        ([0.0, 1.0], [0.0, 1e3], [0.0, 2.0], 1e3, 2.0, None),  # a bound is inclusive
        ([1e308, 1e308], [0.0, 1.0], [0.0, 1.0], 1e3, INF, None),  # a sum that overflows is not a divergence
        ([], [], [], 1e3, INF, None),
    ],
)
def test_unhealthy_tests_in_the_kernels_order(q, v, tau, v_bound, tau_bound, cause):
    """unhealthy() names the first failed test like the kernel: non-finite entries, then |τ|, then |v|."""
    assert unhealthy(*row(q, v, tau), v_bound, tau_bound) == cause


def _input(robot: Robot, v_bound: float = 1e3, tau_bound: float = INF) -> LoopInput:
    n, nq, nv = 4, robot.nq, robot.nv
    grid = DesiredGrid(t=np.arange(2 * n + 1) * 5e-4, q=np.zeros((2 * n + 1, nq)), v=np.zeros((2 * n + 1, nv)),
                       a=np.zeros((2 * n + 1, nv)))  # fmt: skip
    ctrl = ComputedTorque(robot, Gains.from_values(40.0, 12.6, nv))
    return LoopInput(robot.model, ctrl, grid, grid.q[0], grid.v[0], 1e-3, n, 0, v_bound, tau_bound)


def test_divergence_names_every_quantity_and_joint(two_link):
    """The message lists the non-finite quantities by joint, then the bounds passed with their values."""
    inp = _input(two_link, v_bound=1e3, tau_bound=50.0)
    q, v, tau = row([NAN, 0.0], [0.0, 1861.0], [60.0, 1.0])
    failed = divergence(inp, 7, {"q": q, "v": v, "tau": tau, "e": -q, "e_dot": -v}, "non_finite")
    assert failed.message == (
        "q not finite at joint1; |tau| > 50 N m at joint1 (60 N m); |v| > 1000 rad/s at joint2 (1861 rad/s)"
    )
    assert (failed.step, failed.cause, failed.joint) == (7, "non_finite", "joint1")
    np.testing.assert_array_equal(failed.v, v)
    assert failed.v is not v  # the row is copied out of the record


def test_entry_names_name_each_cos_sin_pair():
    """A continuous joint's two configuration entries are name[0], name[1]; its one velocity is name."""
    robot = load_robot("double_pendulum_continuous")
    assert robot.nq == 4 and robot.nv == 2
    q_names, v_names = entry_names(robot.model, "q"), entry_names(robot.model, "v")
    assert q_names == [f"{v_names[0]}[0]", f"{v_names[0]}[1]", f"{v_names[1]}[0]", f"{v_names[1]}[1]"]
    assert robot.config_names == q_names and robot.dof_names == v_names


def test_window_is_the_grids_piece(two_link):
    """DesiredGrid.window(k0, steps) holds the desired samples 2·k0..2·(k0+steps) as views of the grid."""
    inp = _input(two_link)
    part = inp.grid.window(1, 2)
    assert part.q.shape == (5, 2) and np.shares_memory(part.q, inp.grid.q)
    np.testing.assert_array_equal(part.t, inp.grid.t[2:7])
