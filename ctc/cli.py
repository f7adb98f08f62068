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


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {value}")
    return value


def _parse_floats(text: str) -> list[float]:
    """One number or a comma-separated list of numbers ("6", "6,7.5"), one per joint.

    Only the syntax is checked here (NaN, inf or signs are left to the library, which names the spec).
    """
    items = [item.strip() for item in text.split(",")]
    if not items or any(not item for item in items):
        raise argparse.ArgumentTypeError(f"expected a number or a comma-separated list of numbers, got {text!r}")
    try:
        return [float(item) for item in items]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or a comma-separated list of numbers, got {text!r}"
        ) from None


#: The spec pairs of ``ctc gains``: (flag dests) -> library function name.
_GAIN_SPECS = {
    ("wn", "zeta"): "gains_from_wn_zeta",
    ("overshoot", "settling_time"): "gains_from_overshoot_settling",
    ("rise_time", "zeta"): "gains_from_rise_time",
    ("bandwidth", "zeta"): "gains_from_bandwidth",
    ("kp", "kd"): "response_specs",
}


def _cmd_gains(args: argparse.Namespace) -> int:
    import json

    from ctc import gains
    from ctc.exceptions import InvalidGain

    given = tuple(
        d
        for d in ("wn", "overshoot", "settling_time", "rise_time", "bandwidth", "zeta", "kp", "kd")
        if getattr(args, d) is not None
    )
    pair = next((p for p in _GAIN_SPECS if set(p) == set(given)), None)
    if pair is None:
        flags = " ".join("--" + d.replace("_", "-") for d in given) or "none"
        valid = "; ".join(" with ".join("--" + d.replace("_", "-") for d in p) for p in _GAIN_SPECS)
        raise InvalidGain("options", flags, f"give exactly one of: {valid}")
    func = getattr(gains, _GAIN_SPECS[pair])
    result = func(*(getattr(args, d) for d in pair))
    specs = result if isinstance(result, gains.ResponseSpecs) else result.specs()
    print(json.dumps(specs.as_dict()) if args.json else specs.table())
    return EXIT_OK


def _add_gains_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "gains",
        help="PD gains kp, kd from time-domain specs of the error dynamics (eqs. 5-7), or the specs of given gains",
        description="Each option takes one number or one per joint, comma-separated (--wn 6,7). "
        "Frequencies in rad/s (MATLAB's jointSpaceMotionModel uses Hz). Give one pair: --wn with --zeta, "
        "--overshoot with --settling-time, --rise-time with --zeta, --bandwidth with --zeta, or --kp with --kd.",
    )
    add = p.add_argument
    add("--wn", type=_parse_floats, help="natural frequency [rad/s]")
    add("--zeta", type=_parse_floats, help="damping ratio (> 0)")
    add("--overshoot", type=_parse_floats, help="step overshoot [%%] (0 means zeta = 1)")
    add("--settling-time", type=_parse_floats, help="2%% settling time [s]")
    add("--rise-time", type=_parse_floats, help="10-90%% rise time [s]")
    add("--bandwidth", type=_parse_floats, help="-3 dB bandwidth of the closed loop [rad/s]")
    add("--kp", type=_parse_floats, help="proportional gain [1/s^2] (with --kd: print its specs)")
    add("--kd", type=_parse_floats, help="derivative gain [1/s]")
    add("--json", action="store_true", help="print JSON (lists per joint) instead of a table")
    p.set_defaults(func=_cmd_gains)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ctc`` command."""
    from ctc import __version__

    parser = argparse.ArgumentParser(prog="ctc", description="Computed-torque control of robot manipulators.")
    parser.add_argument("--version", action="version", version=f"ctc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("check", help="cross-check the robot's dynamics (closed form, Sec. 2 properties)")
    _add_robot_args(p)
    p.add_argument("--samples", type=_positive_int, default=1000, help="number of sampled states (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--paper-params",
        action="store_true",
        help="also compare with the paper's closed form and Table 1 (default for 'two_link')",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_check)
    _add_gains_parser(sub)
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
