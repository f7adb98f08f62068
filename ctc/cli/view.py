"""``ctc view``: a saved run replayed in meshcat (live), or written as one HTML animation."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_OK, Warnings

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc view``."""
    p = sub.add_parser("view", help="replay a saved run in meshcat (live), or write it as an HTML animation")
    add = p.add_argument
    add("result_dir", metavar="RESULT_DIR", help="a folder written by ctc simulate")
    add("--html", metavar="FILE", help="write the animation as one self-contained HTML file (no server)")
    add("--live", action="store_true", help="with --html, also show it live")
    add("--rate", type=float, default=1.0, help="playback speed (default 1: true speed)")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Write the HTML and/or show the run live."""
    from ctc.runs.saved import load_run

    saved = load_run(args.result_dir)
    warn(saved.robot.warnings)
    if args.html is not None:
        print(f"animation written to {saved.write_html(args.html, rate=args.rate)}")
    if args.html is None or args.live:
        saved.view(live=True, rate=args.rate)
    return EXIT_OK
