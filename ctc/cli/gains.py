"""``ctc gains``: PD gains from time-domain specs of the error dynamics (eqs. 5-7), or the specs of gains."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_OK, Warnings, add_json, add_robot_args, parse_floats, robot_of

__all__ = ["add_parser", "run"]

#: The spec pairs: (flag dests) -> library function name.
SPEC_PAIRS = {
    ("wn", "zeta"): "gains_from_wn_zeta",
    ("overshoot", "settling_time"): "gains_from_overshoot_settling",
    ("rise_time", "zeta"): "gains_from_rise_time",
    ("bandwidth", "zeta"): "gains_from_bandwidth",
    ("kp", "kd"): "response_specs",
}


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc gains``."""
    p = sub.add_parser(
        "gains",
        help="PD gains kp, kd from time-domain specs of the error dynamics (eqs. 5-7), or the specs of given gains",
        description="Each option takes one number or one per joint, comma-separated (--wn 6,7). "
        "Frequencies in rad/s (MATLAB's jointSpaceMotionModel uses Hz). Give one pair: --wn with --zeta, "
        "--overshoot with --settling-time, --rise-time with --zeta, --bandwidth with --zeta, or --kp with --kd. "
        "Rows are the robot's joints (--robot, default the paper's arm): one number is every joint's.",
    )
    add_robot_args(p, "a run spec: its robot names the rows")
    add = p.add_argument
    add("--wn", type=parse_floats, help="natural frequency [rad/s]")
    add("--zeta", type=parse_floats, help="damping ratio (> 0)")
    add("--overshoot", type=parse_floats, help="step overshoot [%%] (0 means zeta = 1)")
    add("--settling-time", type=parse_floats, help="2%% settling time [s]")
    add("--rise-time", type=parse_floats, help="10-90%% rise time [s]")
    add("--bandwidth", type=parse_floats, help="-3 dB bandwidth of the closed loop [rad/s]")
    add("--kp", type=parse_floats, help="proportional gain [1/s^2] (with --kd: print its specs)")
    add("--kd", type=parse_floats, help="derivative gain [1/s]")
    add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Print the gains and specs of the one pair given."""
    import numpy as np

    import ctc.gains as gains
    from ctc.exceptions import InvalidGain
    from ctc.runs import strict_json

    given = tuple(
        d
        for d in ("wn", "overshoot", "settling_time", "rise_time", "bandwidth", "zeta", "kp", "kd")
        if getattr(args, d) is not None
    )
    pair = next((p for p in SPEC_PAIRS if set(p) == set(given)), None)
    if pair is None:
        flags = " ".join("--" + d.replace("_", "-") for d in given) or "none"
        valid = "; ".join(" with ".join("--" + d.replace("_", "-") for d in p) for p in SPEC_PAIRS)
        raise InvalidGain("options", flags, f"give exactly one of: {valid}")
    func = getattr(gains, SPEC_PAIRS[pair])
    result = func(*(getattr(args, d) for d in pair))
    specs = result if isinstance(result, gains.ResponseSpecs) else result.specs()
    robot = robot_of(args)
    warn(robot.warnings)
    if specs.kp.size not in (1, robot.nv):
        flag = next(d for d in pair if np.size(getattr(args, d)) == specs.kp.size)
        reason = f"{specs.kp.size} values for the {robot.nv} joints of {robot.name}: give one number or {robot.nv}"
        raise InvalidGain("--" + flag.replace("_", "-"), getattr(args, flag), reason)
    specs = specs.for_joints(robot.nv)
    if args.json:
        print(strict_json.dumps({"warnings": warn.collected, "joints": robot.dof_names, **specs.as_dict()}))
    else:
        print(specs.table(robot.dof_names))
    return EXIT_OK
