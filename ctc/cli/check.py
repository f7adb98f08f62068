"""``ctc check``: the Sec. 2 properties of a robot's dynamics (and the paper's closed form)."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_FAIL, EXIT_OK, Warnings, add_json, add_robot_args, add_seed, positive_int, spec_of

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc check``."""
    p = sub.add_parser("check", help="check the robot's dynamics: Sec. 2 properties (and the closed form)")
    add_robot_args(p, "a run spec: its robot, and the (2.4), (2.6) rows of its [plant]")
    add = p.add_argument
    samples_help = "number of sampled states (default 500 for the properties, 1000 for the closed form)"
    add("--samples", type=positive_int, help=samples_help)
    add_seed(p, "random seed, a whole number >= 0 (default 0)", default=0)
    paper_help = "also compare with the paper's closed form and Table 1 (default for 'two_link')"
    add("--paper-params", action="store_true", help=paper_help)
    add_json(p)
    add("--quiet", action="store_true", help="no warnings on stderr")
    add("--symbolic", action="store_true", help="also derive M, C, G, Y symbolically (sympy) and compare")
    add("--timeout", type=float, default=60.0, help="of the symbolic derivation [s] (default 60)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Check the robot (with ``--config``, also its plant); print the table or the JSON."""
    from ctc.checks.suite import check_robot
    from ctc.runs import strict_json

    plant = None
    if args.config:
        from ctc.runs.run import build_run

        built = build_run(spec_of(args))
        robot, plant = built.robot, built.plant
    else:
        robot = spec_of(args).robot.load()
    warn(robot.warnings)
    report = check_robot(
        robot, samples=args.samples, seed=args.seed, paper_params=args.paper_params or None, plant=plant
    )
    if args.symbolic:
        from ctc.symbolic.check import symbolic_rows

        report.rows.extend(symbolic_rows(robot, samples=args.samples or 500, seed=args.seed, timeout=args.timeout))
    if args.json:
        print(strict_json.dumps({"warnings": warn.collected, **report.to_dict()}, indent=2))
    else:
        print(report.table())
    return EXIT_OK if report.passed else EXIT_FAIL
