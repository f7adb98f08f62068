"""``ctc compare``: several controllers on one plant, trajectory and sensor, side by side."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_FAIL, EXIT_OK, Warnings, add_robot_args, add_run_args, run_spec

__all__ = ["add_parser", "run"]

#: The controllers compared when none are named.
DEFAULT_CONTROLLERS = "ctc,feedforward,pd_gravity,pd"
#: Flags that set up a run, refused beside saved RUN folders (the output flags stay).
_RUN_FLAGS: set[str] = set()


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc compare``: the run flags of ``ctc simulate``, and the controllers."""
    from ctc.names import CONTROLLER_KINDS as CONTROLLERS

    p = sub.add_parser(
        "compare",
        help="several controllers on the same plant, trajectory and sensor, side by side; or saved runs overlaid",
        description="Without RUN folders: run each of --controllers on the run of the flags. With two or more "
        "RUN folders (of ctc simulate): overlay their records as they are, nothing run.",
    )
    add = p.add_argument
    add("runs", nargs="*", metavar="RUN", help="saved run folders to overlay (no flags of a run with them)")
    add_robot_args(p)
    add("--controllers", help=f"comma-separated, of {', '.join(CONTROLLERS)} (default {DEFAULT_CONTROLLERS})")
    add("--out", default="compare", metavar="DIR", help="output folder (default compare/)")
    add_run_args(p)
    add("--no-figures", action="store_true", help="write compare.json only")
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run, controller=None)
    _RUN_FLAGS.update(
        a.dest for a in p._actions if a.dest not in {"help", "runs", "out", "no_figures", "force", "quiet"}
    )


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Run each controller on the run of the flags; print the table, write compare.json (and figures)."""
    from ctc.compare import compare_run, parse_controllers, write_comparison
    from ctc.runs.run import build_run

    if args.runs:
        from ctc.compare import compare_folders
        from ctc.exceptions import InvalidConfig

        given = [
            f"--{k.replace('_', '-')}" for k, v in vars(args).items() if k in _RUN_FLAGS and v not in (None, False)
        ]
        if given:
            raise InvalidConfig("runs", f"saved runs are compared as they are: leave out {', '.join(given)}")
        comparison = compare_folders(args.runs)
    else:
        built = build_run(run_spec(args))
        warn(built.robot.warnings)
        comparison = compare_run(built, parse_controllers(args.controllers or DEFAULT_CONTROLLERS))
    written = write_comparison(args.out, comparison, figures=not args.no_figures, force=args.force)
    print(comparison.table())
    print("wrote " + ", ".join(str(p) for p in written))
    return EXIT_OK if all(s == "completed" for s in comparison.statuses.values()) else EXIT_FAIL
