"""ctc: computed-torque control of robot manipulators, built on Pinocchio."""

from ctc import sweep  # the sub-package, callable: ctc.sweep(spec, ...) is ctc.sweep.sweep
from ctc.checks.report import CheckReport, CheckRow
from ctc.checks.suite import check_robot
from ctc.controller import PD, AdaptiveComputedTorque, ComputedTorque, Controller, PDGravity, make_controller
from ctc.exceptions import (
    CtcError,
    InvalidConfig,
    InvalidData,
    InvalidGain,
    InvalidSimulation,
    InvalidTrajectory,
    NotIdentifiable,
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
from ctc.identification import Excitation, Identification, IdentificationData
from ctc.identification.excitation import excitation
from ctc.identification.identify import identify
from ctc.identification.payload import PayloadEstimate, identify_payload
from ctc.result import SimulationResult
from ctc.robot import Robot, load_robot, robot_names
from ctc.runs.config import RunConfig, load_config
from ctc.simulation import simulate
from ctc.sweep import SweepResult
from ctc.trajectories import (
    Fourier,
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
from ctc.two_link.params import PAPER_GRAVITY, TABLE1, TwoLinkParams
from ctc.version import __version__

__all__ = [
    "PAPER_GRAVITY",
    "PD",
    "TABLE1",
    "AdaptiveComputedTorque",
    "CheckReport",
    "CheckRow",
    "ComputedTorque",
    "Controller",
    "CtcError",
    "DiagonalGains",
    "Excitation",
    "Fourier",
    "Gains",
    "Identification",
    "IdentificationData",
    "InvalidConfig",
    "InvalidData",
    "InvalidGain",
    "InvalidSimulation",
    "InvalidTrajectory",
    "NotIdentifiable",
    "OutputDirError",
    "PDGravity",
    "PayloadEstimate",
    "Quintic",
    "ResponseSpecs",
    "Robot",
    "RobotFileError",
    "RobotNotFound",
    "RunConfig",
    "SimulationDiverged",
    "SimulationResult",
    "Sinusoid",
    "SweepResult",
    "Trajectory",
    "TrajectorySample",
    "Trapezoid",
    "TwoLinkParams",
    "Waypoints",
    "__version__",
    "check_robot",
    "excitation",
    "gains_from_bandwidth",
    "gains_from_overshoot_settling",
    "gains_from_rise_time",
    "gains_from_wn_zeta",
    "identify",
    "identify_payload",
    "load_config",
    "load_robot",
    "make_controller",
    "paper_trajectory",
    "random_reach",
    "response_specs",
    "robot_names",
    "simulate",
    "sweep",
    "trajectory_from_dict",
]
