"""ctc: computed-torque control of robot manipulators, built on Pinocchio."""

from ctc.check import CheckReport, CheckRow, check_robot
from ctc.config import RunConfig, load_config
from ctc.controller import PD, ComputedTorque, Controller, PDGravity, make_controller
from ctc.exceptions import (
    CtcError,
    InvalidConfig,
    InvalidGain,
    InvalidSimulation,
    InvalidTrajectory,
    OutputDirError,
    RobotFileError,
    RobotNotFound,
    SimulationDiverged,
)
from ctc.gains import (
    DiagonalGains,
    Gains,
    ResponseSpecs,
    gains_from_bandwidth,
    gains_from_overshoot_settling,
    gains_from_rise_time,
    gains_from_wn_zeta,
    response_specs,
)
from ctc.params import PAPER_GRAVITY, TABLE1, TwoLinkParams
from ctc.result import SimulationResult
from ctc.robot import Robot, load_robot, robot_names
from ctc.simulation import simulate
from ctc.trajectories import (
    Quintic,
    Sinusoid,
    Trajectory,
    TrajectorySample,
    Trapezoid,
    Waypoints,
    paper_trajectory,
    random_reach,
    trajectory_from_dict,
)

__version__ = "0.1.0"

__all__ = [
    "PAPER_GRAVITY",
    "PD",
    "TABLE1",
    "CheckReport",
    "CheckRow",
    "ComputedTorque",
    "Controller",
    "CtcError",
    "DiagonalGains",
    "Gains",
    "InvalidConfig",
    "InvalidGain",
    "InvalidSimulation",
    "InvalidTrajectory",
    "OutputDirError",
    "PDGravity",
    "Quintic",
    "ResponseSpecs",
    "Robot",
    "RobotFileError",
    "RobotNotFound",
    "RunConfig",
    "SimulationDiverged",
    "SimulationResult",
    "Sinusoid",
    "Trajectory",
    "TrajectorySample",
    "Trapezoid",
    "TwoLinkParams",
    "Waypoints",
    "__version__",
    "check_robot",
    "gains_from_bandwidth",
    "gains_from_overshoot_settling",
    "gains_from_rise_time",
    "gains_from_wn_zeta",
    "load_config",
    "load_robot",
    "make_controller",
    "paper_trajectory",
    "random_reach",
    "response_specs",
    "robot_names",
    "simulate",
    "trajectory_from_dict",
]
