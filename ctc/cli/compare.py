"""``ctc compare``: several controllers on one plant, trajectory and sensor, side by side."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_FAIL, EXIT_OK, Warnings, add_robot_args, add_run_args, run_spec

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc compare``: the run flags of ``ctc simulate``, and the controllers."""
    from ctc.controller import CONTROLLERS

    p = sub.add_parser("compare", help="several controllers on the same plant, trajectory and sensor, side by side")
    add_robot_args(p)
    add = p.add_argument
    add("--controllers", default="ctc,feedforward,pd_gravity,pd", help=f"comma-separated, of {', '.join(CONTROLLERS)}")
    add("--out", default="compare", metavar="DIR", help="output folder (default compare/)")
    add_run_args(p)
    add("--no-figures", action="store_true", help="write compare.json only")
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run, controller=None)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Run each controller on the run of the flags; print the table, write compare.json (and figures)."""
    from ctc.compare import compare_run, parse_controllers, write_comparison
    from ctc.runs.run import build_run

    kinds = parse_controllers(args.controllers)
    built = build_run(run_spec(args))
    warn(built.robot.warnings)
    comparison = compare_run(built, kinds)
    written = write_comparison(args.out, comparison, figures=not args.no_figures, force=args.force)
    print(comparison.table())
    print("wrote " + ", ".join(str(p) for p in written))
    return EXIT_OK if all(s == "completed" for s in comparison.statuses.values()) else EXIT_FAIL
