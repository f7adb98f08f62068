"""``ctc identify``: the robot's base parameters (and friction) from a run folder or a CSV log."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_OK, Warnings, add_robot_args, robot_of

__all__ = ["add_parser", "run"]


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
    add("--cutoff", type=float, metavar="HZ", help="low-pass cut-off of the differentiation filter")
    add("--coulomb-smoothing", type=float, metavar="EPS", help="ε of the Coulomb column tanh(v/ε) (0: sign)")
    add("--no-consistent", action="store_true", help="skip the physically consistent fit")
    add("--no-figures", action="store_true", help="write identified.json and identified.urdf only")
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Identify, write the folder, print the summary."""
    from ctc.identification.data import parse_columns
    from ctc.identification.output import identify_to_folder, summary_text

    robot = robot_of(args)
    warn(robot.warnings)
    options: dict[str, object] = {"method": args.method, "consistent": not args.no_consistent}
    for key, value in (
        ("friction", args.friction),
        ("cutoff_hz", args.cutoff),
        ("coulomb_smoothing", args.coulomb_smoothing),
    ):
        if value is not None:
            options[key] = value
    if args.columns:
        options["columns"] = parse_columns(args.columns)
    ident, validation = identify_to_folder(
        args.source, robot, args.out, validate=args.validate, figures=not args.no_figures, force=args.force, **options
    )
    print(summary_text(ident, validation))
    return EXIT_OK
