"""The ``ctc`` command: a thin layer that parses, calls the library, prints and writes.

Exit codes: 0 success, 1 a check or run that failed on its own terms, 2 bad
input (any :class:`ctc.exceptions.CtcError`, printed as one line, no traceback).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from ctc.exceptions import CtcError

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


def _add_robot_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        default="two_link",
        help="URDF file, 'two_link' (the paper's arm, default) or an example-robot-data name",
    )
    p.add_argument("--gravity", type=float, default=None, help="gravity magnitude along -z [m/s^2]")
    p.add_argument(
        "--lock",
        default="",
        help="comma-separated joints to lock at their reference value (e.g. the Panda's fingers)",
    )
    p.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="folder searched for package:// mesh paths (repeatable)",
    )


def _load(args: argparse.Namespace):
    from ctc.robot import load_robot

    lock = [j for j in args.lock.split(",") if j.strip()] if args.lock else []
    return load_robot(args.robot, gravity=args.gravity, lock=[j.strip() for j in lock], package_dirs=args.package_dir)


def _cmd_check(args: argparse.Namespace) -> int:
    from ctc.check import check_robot

    robot = _load(args)
    report = check_robot(robot, samples=args.samples, seed=args.seed, paper_params=args.paper_params or None)
    print(report.to_json() if args.json else report.table())
    return EXIT_OK if report.passed else EXIT_FAIL


def _cmd_robots(args: argparse.Namespace) -> int:
    import json

    from ctc.robot import available_robots

    robots = available_robots()
    if args.json:
        print(json.dumps(robots, indent=2))
        return EXIT_OK
    print(f"{'name':<28} {'nq':>4} {'nv':>4}  source")
    for r in robots:
        print(f"{r['name']:<28} {r['nq']:>4} {r['nv']:>4}  {r['source']}")
    print(f"{len(robots)} robots load here by name (--robot NAME); any URDF file loads by path")
    return EXIT_OK


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ctc`` command."""
    from ctc import __version__

    parser = argparse.ArgumentParser(prog="ctc", description="Computed-torque control of robot manipulators.")
    parser.add_argument("--version", action="version", version=f"ctc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("check", help="check the robot's dynamics: Sec. 2 properties (and the closed form)")
    _add_robot_args(p)
    p.add_argument(
        "--samples",
        type=_positive_int,
        default=None,
        help="number of sampled states (default 500 for the properties, 1000 for the closed form)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--paper-params",
        action="store_true",
        help="also compare with the paper's closed form and Table 1 (default for 'two_link')",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("robots", help="list the robot names that load here (slow: loads each one)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_robots)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ctc`` command; return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except CtcError as err:
        print(f"ctc {args.command}: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"ctc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
