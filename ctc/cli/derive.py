"""``ctc derive``: M, C, G and the regressor of a URDF, derived symbolically (sympy)."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_OK, Warnings, add_robot_args, robot_of

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc derive``."""
    p = sub.add_parser("derive", help="M, C, G and the regressor of a URDF, derived symbolically (sympy)")
    add_robot_args(p, "a run spec: its robot")
    add = p.add_argument
    add("--numeric", action="store_true", help="the URDF's numbers in place of the parameter symbols")
    add("--format", choices=("markdown", "latex", "python", "c"), default="markdown", help="output (default markdown)")
    add("--out", metavar="FILE", help="write to FILE (c: FILE.c and FILE.h) instead of printing")
    add("--timeout", type=float, default=60.0, help="stop a derivation that runs longer [s] (default 60)")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Derive the robot's dynamics; print them or write them."""
    import time

    from ctc.symbolic.derive import derive, within

    robot = robot_of(args)
    warn(robot.warnings)
    start = time.monotonic()
    derivation = derive(robot, numeric=args.numeric, timeout=args.timeout)
    left = None if args.timeout is None else args.timeout - (time.monotonic() - start)
    with within(left, len(derivation.dof_names), f"the {args.format} output", args.timeout):  # --timeout bounds it all
        if args.out:
            inputs = [p for p in (robot.urdf_path, args.config) if p is not None]
            written = derivation.write(args.format, args.out, inputs=inputs)
        else:
            text = derivation.text(args.format)
    if args.out:
        for path in written:
            print(f"wrote {path}")
    else:
        print(text)
    return EXIT_OK
