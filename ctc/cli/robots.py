"""``ctc robots``: the robot names that load here."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_OK, Warnings, add_json

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc robots``."""
    p = sub.add_parser("robots", help="list the robot names that load here (slow: loads each one)")
    add_json(p)
    p.add_argument("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Print the robots as a table or JSON."""
    from ctc.robot import available_robots
    from ctc.runs import strict_json

    robots = available_robots()
    if args.json:
        print(strict_json.dumps({"warnings": warn.collected, "robots": robots}, indent=2))
        return EXIT_OK
    print(f"{'name':<28} {'nq':>4} {'nv':>4}  source")
    for r in robots:
        print(f"{r['name']:<28} {r['nq']:>4} {r['nv']:>4}  {r['source']}")
    print(f"{len(robots)} robots load here by name (--robot NAME); any URDF file loads by path")
    return EXIT_OK
