"""ctc: computed-torque control of robot manipulators, built on Pinocchio."""

from ctc.check import CheckReport, CheckRow, check_robot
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
from ctc.params import PAPER_GRAVITY, TABLE1, TwoLinkParams
from ctc.robot import Robot, load_robot, robot_names

__version__ = "0.1.0"

__all__ = [
    "PAPER_GRAVITY",
    "TABLE1",
    "CheckReport",
    "CheckRow",
    "CtcError",
    "InvalidConfig",
    "InvalidGain",
    "InvalidSimulation",
    "InvalidTrajectory",
    "OutputDirError",
    "Robot",
    "RobotFileError",
    "RobotNotFound",
    "SimulationDiverged",
    "TwoLinkParams",
    "__version__",
    "check_robot",
    "load_robot",
    "robot_names",
]
