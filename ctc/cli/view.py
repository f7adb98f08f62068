"""``ctc view``: a saved run replayed in meshcat (live), or written as one HTML animation."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_OK, Warnings

__all__ = ["add_geometry", "add_parser", "run"]


def add_geometry(p: argparse.ArgumentParser) -> None:
    """The ``--geometry`` flag of ``view`` and ``simulate`` (checked by the library: a bad value is one error line)."""
    from ctc.names import GEOMETRY_KINDS

    geometry_help = (
        "what the animation draws of the robot: visual (default; without visual geometry, collision, then "
        "skeleton), collision, or skeleton (joints, axes, frames)"
    )
    p.add_argument("--geometry", default=GEOMETRY_KINDS[0], metavar="|".join(GEOMETRY_KINDS), help=geometry_help)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc view``."""
    p = sub.add_parser("view", help="replay a saved run in meshcat (live), or write it as an HTML animation")
    add = p.add_argument
    add("result_dir", metavar="RESULT_DIR", help="a folder written by ctc simulate")
    add("--html", metavar="FILE", help="write the animation as one self-contained HTML file (no server)")
    add("--live", action="store_true", help="with --html, also show it live")
    add("--rate", type=float, default=1.0, help="playback speed (default 1: true speed)")
    add_geometry(p)
    package_help = "folder searched first for the meshes (the package itself or the folder holding it; repeatable)"
    add("--package-dir", action="append", default=[], metavar="DIR", help=package_help)
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Write the HTML and/or show the run live."""
    from ctc.runs.saved import load_run
    from ctc.viz.geometry import check_geometry

    geometry = check_geometry(args.geometry)
    saved = load_run(args.result_dir, package_dirs=args.package_dir)
    warn(saved.robot.warnings)
    if args.html is not None:
        print(f"animation written to {saved.write_html(args.html, rate=args.rate, geometry=geometry)}")
    if args.html is None or args.live:
        saved.view(live=True, rate=args.rate, geometry=geometry)
    return EXIT_OK
