"""Desired joint trajectories q_des(t) with analytical v_des(t) and a_des(t) (issues 3, 22).

One module per kind: :mod:`~ctc.trajectories.quintic`, :mod:`~ctc.trajectories.trapezoid`,
:mod:`~ctc.trajectories.sinusoid` (and the paper's default), :mod:`~ctc.trajectories.spline` (waypoints:
C² or minimum-jerk splines), :mod:`~ctc.trajectories.waypoints` (waypoints: quintic pieces),
:mod:`~ctc.trajectories.data` (splines through samples: tables read by :mod:`~ctc.trajectories.table`, or
arrays), :mod:`~ctc.trajectories.function` (a user's function), :mod:`~ctc.trajectories.fourier`
(excitation motions for identification). Timings from limits: :mod:`~ctc.trajectories.timing` (the keys),
:mod:`~ctc.trajectories.topp` (TOPP-RA), :mod:`~ctc.trajectories.jerk` (Ruckig). The base in
:mod:`~ctc.trajectories.base`; the default motion of any robot in :mod:`~ctc.trajectories.reach`; configs in
:mod:`~ctc.trajectories.config` (the ``--trajectory`` flag's file in :mod:`~ctc.trajectories.flag`); limit
checks in :mod:`~ctc.trajectories.limits`. All values are in the robot's velocity coordinates (n = nv).
"""

from ctc.trajectories.base import Trajectory, TrajectorySample
from ctc.trajectories.config import TRAJECTORY_KINDS, trajectory_for, trajectory_from_dict
from ctc.trajectories.data import DataTrajectory, read_trajectory, trajectory_from_samples
from ctc.trajectories.fourier import Fourier
from ctc.trajectories.function import FunctionTrajectory
from ctc.trajectories.limits import limit_violations
from ctc.trajectories.quintic import Quintic
from ctc.trajectories.reach import random_reach, velocity_coordinate_limits, velocity_coordinates
from ctc.trajectories.sinusoid import Sinusoid, paper_trajectory
from ctc.trajectories.spline import INTERPOLATIONS, WaypointSpline
from ctc.trajectories.timing import TIMINGS, Timing
from ctc.trajectories.trapezoid import Trapezoid
from ctc.trajectories.waypoints import Waypoints

__all__ = [
    "INTERPOLATIONS",
    "TIMINGS",
    "TRAJECTORY_KINDS",
    "DataTrajectory",
    "Fourier",
    "FunctionTrajectory",
    "Quintic",
    "Sinusoid",
    "Timing",
    "Trajectory",
    "TrajectorySample",
    "Trapezoid",
    "WaypointSpline",
    "Waypoints",
    "limit_violations",
    "paper_trajectory",
    "random_reach",
    "read_trajectory",
    "trajectory_for",
    "trajectory_from_dict",
    "trajectory_from_samples",
    "velocity_coordinate_limits",
    "velocity_coordinates",
]
