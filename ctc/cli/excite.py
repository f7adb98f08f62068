"""``ctc excite``: an excitation trajectory (a Fourier series) optimised for identification."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_OK, Warnings, add_robot_args, add_seed, positive_int, robot_of

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc excite``."""
    p = sub.add_parser("excite", help="an excitation trajectory (Fourier series) optimised for identification")
    add_robot_args(p, "a run spec: its robot")
    add = p.add_argument
    add("--out", required=True, metavar="DIR", help="output folder")
    add("--harmonics", type=positive_int, default=5, help="harmonics of the series (default 5)")
    add("--period", type=float, default=10.0, help="period of the series [s] (default 10)")
    add_seed(p, "seed of the optimiser's starts (default 0)", default=0)
    add("--no-figures", action="store_true", help="write excitation.toml and excitation.json only")
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Optimise the excitation, write the folder, print the summary."""
    from ctc.identification.output import excitation_summary_text, excite_to_folder

    robot = robot_of(args)
    warn(robot.warnings)
    exc = excite_to_folder(
        robot, args.out, harmonics=args.harmonics, period=args.period, seed=args.seed, figures=not args.no_figures,
        force=args.force,
    )  # fmt: skip
    print(excitation_summary_text(exc))
    return EXIT_OK
