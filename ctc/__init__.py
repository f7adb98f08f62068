"""ctc: computed-torque control of robot manipulators, built on Pinocchio.

The public names below are imported when first used (PEP 562), so ``import ctc`` (and the ``ctc``
command, which imports only what its sub-command needs) does not pay for every sub-package.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ctc.checks.report import CheckReport, CheckRow
    from ctc.checks.suite import check_robot
    from ctc.controller import (
        PD,
        AdaptiveComputedTorque,
        ComputedTorque,
        Controller,
        PDGravity,
        TaskSpace,
        make_controller,
    )
    from ctc.controller.spec import ControllerSpec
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
    from ctc.plant.disturbance import Disturbance
    from ctc.record.result import SimulationResult
    from ctc.robot import Robot, RobotSpec, load_robot, robot_names
    from ctc.runs.saved import load_run, run
    from ctc.simulation import simulate
    from ctc.spec.run_spec import RunSpec, SimulationSpec
    from ctc.sweeps import SweepResult, sweep
    from ctc.trajectories import (
        Fourier,
        FunctionTrajectory,
        Quintic,
        Sinusoid,
        Trajectory,
        TrajectorySample,
        Trapezoid,
        Waypoints,
        paper_trajectory,
        random_reach,
        trajectory_from_dict,
        trajectory_from_samples,
    )
    from ctc.two_link.params import PAPER_GRAVITY, TABLE1, TwoLinkParams
    from ctc.version import __version__

#: The module that defines each public name.
_HOME: dict[str, str] = {
    "__version__": "ctc.version",
    "AdaptiveComputedTorque": "ctc.controller",
    "build_plant": "ctc.plant.plant",
    "check_robot": "ctc.checks.suite",
    "CheckReport": "ctc.checks.report",
    "CheckRow": "ctc.checks.report",
    "ComputedTorque": "ctc.controller",
    "Controller": "ctc.controller",
    "ControllerSpec": "ctc.controller.spec",
    "CtcError": "ctc.exceptions",
    "DiagonalGains": "ctc.gains",
    "Disturbance": "ctc.plant.disturbance",
    "Excitation": "ctc.identification",
    "excitation": "ctc.identification.excitation",
    "Fourier": "ctc.trajectories",
    "FunctionTrajectory": "ctc.trajectories",
    "Gains": "ctc.gains",
    "gains_from_bandwidth": "ctc.gains",
    "gains_from_overshoot_settling": "ctc.gains",
    "gains_from_rise_time": "ctc.gains",
    "gains_from_wn_zeta": "ctc.gains",
    "Identification": "ctc.identification",
    "IdentificationData": "ctc.identification",
    "identify": "ctc.identification.identify",
    "identify_payload": "ctc.identification.payload",
    "InvalidConfig": "ctc.exceptions",
    "InvalidData": "ctc.exceptions",
    "InvalidGain": "ctc.exceptions",
    "InvalidSimulation": "ctc.exceptions",
    "InvalidTrajectory": "ctc.exceptions",
    "load_robot": "ctc.robot",
    "load_run": "ctc.runs.saved",
    "make_controller": "ctc.controller",
    "NotIdentifiable": "ctc.exceptions",
    "OutputDirError": "ctc.exceptions",
    "PAPER_GRAVITY": "ctc.two_link.params",
    "paper_trajectory": "ctc.trajectories",
    "Payload": "ctc.plant.payload",
    "PayloadEstimate": "ctc.identification.payload",
    "PD": "ctc.controller",
    "PDGravity": "ctc.controller",
    "Plant": "ctc.plant.plant",
    "PlantSpec": "ctc.plant.plant",
    "Quintic": "ctc.trajectories",
    "random_reach": "ctc.trajectories",
    "response_specs": "ctc.gains",
    "ResponseSpecs": "ctc.gains",
    "Robot": "ctc.robot",
    "robot_names": "ctc.robot",
    "RobotFileError": "ctc.exceptions",
    "RobotNotFound": "ctc.exceptions",
    "RobotSpec": "ctc.robot",
    "run": "ctc.runs.saved",
    "RunInfo": "ctc.record.info",
    "RunSpec": "ctc.spec.run_spec",
    "Sensor": "ctc.plant.sensor",
    "simulate": "ctc.simulation",
    "SimulationDiverged": "ctc.exceptions",
    "SimulationResult": "ctc.record.result",
    "SimulationSpec": "ctc.spec.run_spec",
    "Sinusoid": "ctc.trajectories",
    "sweep": "ctc.sweeps.runner",
    "SweepResult": "ctc.sweeps",
    "TaskSpace": "ctc.controller",
    "TABLE1": "ctc.two_link.params",
    "Trajectory": "ctc.trajectories",
    "trajectory_from_dict": "ctc.trajectories",
    "trajectory_from_samples": "ctc.trajectories",
    "TrajectorySample": "ctc.trajectories",
    "Trapezoid": "ctc.trajectories",
    "TwoLinkParams": "ctc.two_link.params",
    "Waypoints": "ctc.trajectories",
}


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use (then cached in the package)."""
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'ctc' has no attribute {name!r}")
    module = importlib.import_module(home)
    value = getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The public names (:data:`__all__`) beside the module's own."""
    return sorted({*globals(), *__all__})


__all__ = [
    "PAPER_GRAVITY",
    "PD",
    "TABLE1",
    "AdaptiveComputedTorque",
    "CheckReport",
    "CheckRow",
    "ComputedTorque",
    "Controller",
    "ControllerSpec",
    "CtcError",
    "DiagonalGains",
    "Disturbance",
    "Excitation",
    "Fourier",
    "FunctionTrajectory",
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
    "Payload",
    "PayloadEstimate",
    "Plant",
    "PlantSpec",
    "Quintic",
    "ResponseSpecs",
    "Robot",
    "RobotFileError",
    "RobotNotFound",
    "RobotSpec",
    "RunInfo",
    "RunSpec",
    "Sensor",
    "SimulationDiverged",
    "SimulationResult",
    "SimulationSpec",
    "Sinusoid",
    "SweepResult",
    "TaskSpace",
    "Trajectory",
    "TrajectorySample",
    "Trapezoid",
    "TwoLinkParams",
    "Waypoints",
    "__version__",
    "build_plant",
    "check_robot",
    "excitation",
    "gains_from_bandwidth",
    "gains_from_overshoot_settling",
    "gains_from_rise_time",
    "gains_from_wn_zeta",
    "identify",
    "identify_payload",
    "load_robot",
    "load_run",
    "make_controller",
    "paper_trajectory",
    "random_reach",
    "response_specs",
    "robot_names",
    "run",
    "simulate",
    "sweep",
    "trajectory_from_dict",
    "trajectory_from_samples",
]
