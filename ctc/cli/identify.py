"""``ctc identify``: the robot's base parameters (and friction), or a payload, from a run folder or a CSV log."""

from __future__ import annotations

import argparse
from typing import Any

from ctc.cli.common import EXIT_OK, Warnings, add_robot_args, robot_of
from ctc.exceptions import InvalidConfig

__all__ = ["add_parser", "run"]

TIMING_HELP = (
    "when a logged torque acts: 'sampled' (default: tau_k at t_k, as the positions; torque sensors, "
    "motor currents, ctc's continuous-control runs; no shift is made unless asked, since a wrong "
    "half-step shift costs as much as a missing one) or 'held' (tau_k applied over [t_k, t_k+1), "
    "as a sampled controller logs its commands: shifted half a step, (tau_k-1 + tau_k)/2, when "
    "accelerations are estimated from positions; no shift with recorded accelerations)"
)
PAYLOAD_HELP = (
    "identify a payload on LINK instead: its mass and centre of mass from the torque the robot "
    "does not explain (the robot's own inertias and friction known: the URDF's, or the run's "
    "[plant]); writes payload.json"
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc identify``."""
    p = sub.add_parser("identify", help="identify the robot's base parameters (and friction) from a run or a CSV")
    p.add_argument("source", metavar="RUN_DIR_OR_CSV", help="a ctc run folder, or a CSV of time, positions, torques")
    add_robot_args(p, "a run spec: its robot")
    add = p.add_argument
    add("--out", required=True, metavar="DIR", help="output folder")
    add("--friction", help="friction columns: comma-separated of viscous, coulomb, offset")
    add("--method", choices=("ols", "wls"), default="ols", help="least squares (default ols)")
    add("--validate", metavar="OTHER_RUN", help="torque prediction on a run not used for fitting")
    add("--columns", help="CSV column mapping, e.g. q=enc_{},tau=cur_{},t=stamp")
    add(
        "--cutoff",
        type=float,
        metavar="HZ",
        help="cut-off of the low-pass that derives velocities and accelerations and filters the regressor "
        "and torques alike (default: 10x the motion's bandwidth, at most 0.4x the sampling rate)",
    )
    add("--torque-timing", default="sampled", metavar="{sampled,held}", help=TIMING_HELP)
    add("--payload", metavar="LINK", help=PAYLOAD_HELP)
    add(
        "--coulomb-smoothing",
        type=float,
        metavar="EPS",
        help="ε of the Coulomb column tanh(v/ε) (0: sign); with --payload, of the known Coulomb friction",
    )
    add("--no-consistent", action="store_true", help="skip the physically consistent fit")
    add("--no-figures", action="store_true", help="write identified.json and identified.urdf only")
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Identify (the robot, or a payload with ``--payload``), write the folder, print the summary."""
    from ctc.identification.data import parse_columns
    from ctc.identification.filtering import check_torque_timing

    timing = check_torque_timing(args.torque_timing)
    if args.payload is not None:
        for flag, value in (("--friction", args.friction), ("--validate", args.validate)):
            if value is not None:
                raise InvalidConfig("--payload", f"{flag} does not apply: the robot's own friction is known")
    robot = robot_of(args)
    warn(robot.warnings)
    options: dict[str, Any] = {"method": args.method, "torque_timing": timing}
    for key, value in (("cutoff_hz", args.cutoff), ("coulomb_smoothing", args.coulomb_smoothing)):
        if value is not None:
            options[key] = value
    if args.columns:
        options["columns"] = parse_columns(args.columns)
    if args.payload is not None:
        from ctc.identification.output import payload_summary_text, payload_to_folder

        est = payload_to_folder(args.source, robot, args.out, args.payload, force=args.force, **options)
        print(payload_summary_text(est))
        return EXIT_OK
    from ctc.identification.output import identify_to_folder, summary_text

    options["consistent"] = not args.no_consistent
    if args.friction is not None:
        options["friction"] = args.friction
    ident, validation = identify_to_folder(
        args.source, robot, args.out, validate=args.validate, figures=not args.no_figures, force=args.force, **options
    )
    print(summary_text(ident, validation))
    return EXIT_OK
