"""Desired joint trajectories q_des(t) with analytical v_des(t) and a_des(t) (issue 3).

One module per kind: :mod:`~ctc.trajectories.quintic`, :mod:`~ctc.trajectories.trapezoid`,
:mod:`~ctc.trajectories.sinusoid` (and the paper's default), :mod:`~ctc.trajectories.waypoints`,
:mod:`~ctc.trajectories.fourier` (excitation motions for identification);
the base in :mod:`~ctc.trajectories.base`; the default motion of any robot in
:mod:`~ctc.trajectories.reach`; configs in :mod:`~ctc.trajectories.config`; limit checks in
:mod:`~ctc.trajectories.limits`. All values are in the robot's velocity coordinates (n = nv).
"""

from ctc.trajectories.base import Trajectory, TrajectorySample
from ctc.trajectories.config import TRAJECTORY_KINDS, trajectory_for, trajectory_from_dict
from ctc.trajectories.fourier import Fourier
from ctc.trajectories.limits import limit_violations
from ctc.trajectories.quintic import Quintic
from ctc.trajectories.reach import random_reach, velocity_coordinate_limits, velocity_coordinates
from ctc.trajectories.sinusoid import Sinusoid, paper_trajectory
from ctc.trajectories.trapezoid import Trapezoid
from ctc.trajectories.waypoints import Waypoints

__all__ = [
    "TRAJECTORY_KINDS",
    "Fourier",
    "Quintic",
    "Sinusoid",
    "Trajectory",
    "TrajectorySample",
    "Trapezoid",
    "Waypoints",
    "limit_violations",
    "paper_trajectory",
    "random_reach",
    "trajectory_for",
    "trajectory_from_dict",
    "velocity_coordinate_limits",
    "velocity_coordinates",
]
