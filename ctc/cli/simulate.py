"""``ctc simulate``: one closed-loop run of a spec (default: the paper's), written as a run folder."""

from __future__ import annotations

import argparse

from ctc.cli.common import (
    EXIT_FAIL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    ProgressBar,
    Warnings,
    add_robot_args,
    add_run_args,
    positive_int,
    run_spec,
    say,
)
from ctc.cli.view import add_geometry

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc simulate``."""
    from ctc.names import CONTROLLER_KINDS as CONTROLLERS
    from ctc.names import RECORD_FORMATS, TRAJECTORY_KINDS

    motion = (
        "The desired motion: --trajectory FILE (a TOML [trajectory] table, or a .csv/.parquet table of t [s] and "
        "q_<joint> [rad] columns: a ctc record is one), or the [trajectory] of --config; default the paper's on "
        f"the two-link arm, a seeded reach on others. Kinds: {', '.join(TRAJECTORY_KINDS)}; waypoints and data "
        "paths take timing = time_optimal (TOPP-RA) or jerk_limited (Ruckig, waypoints). Every kind's keys, "
        "units and a TOML example: README.md, section 'Trajectories'."
    )
    p = sub.add_parser(
        "simulate", help="simulate the closed loop (default: the paper's run) and write results", epilog=motion
    )
    add_robot_args(p)
    add = p.add_argument  # a setting a spec file can hold defaults to None: the file's value stands
    add("--out", default="results", metavar="DIR", help="output folder (default results/)")
    add("--controller", choices=sorted(CONTROLLERS), help="controller (default ctc)")
    add_run_args(p)
    add("--no-figures", action="store_true", help="write data only (scripted use)")
    record_help = "record file format: parquet (default: pandas, MATLAB, polars read it), csv (text, ~50x slower), npz"
    add("--record", choices=RECORD_FORMATS, default=RECORD_FORMATS[0], help=record_help)
    add("--record-every", type=positive_int, default=1, metavar="N", help="record every N-th step (long runs)")
    add("--html", metavar="FILE", help="also write the meshcat animation as one self-contained HTML file")
    add("--view", action="store_true", help="then show the run in a local meshcat viewer (Enter to stop)")
    add("--rate", type=float, default=1.0, help="playback speed of --view/--html (default 1: true speed)")
    add_geometry(p)
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    add("--quiet", action="store_true", help="no progress bar, no summary, no warnings")
    add("--progress", action="store_true", help="draw the progress bar even when stderr is not a terminal")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Build the run of the flags, simulate it into its folder, print the summary."""
    from ctc.runs.run import build_run
    from ctc.runs.saved import simulate_to_folder
    from ctc.runs.summary import round_off_hint, summary_line, summary_table, unmodelled_line

    if args.view:
        from ctc.runs.targets import require

        require("animation", "leave out --view")
    built = build_run(run_spec(args))
    warn(built.robot.warnings)
    warn(built.stability_warnings())
    bar = ProgressBar(not args.quiet, args.progress)
    done = simulate_to_folder(
        built, args.out, progress=bar, figures=not args.no_figures, html=args.html, rate=args.rate, force=args.force,
        record=args.record, record_every=args.record_every, geometry=args.geometry,
    )  # fmt: skip
    result, written = done.result, done.written
    warn(result.warnings)
    warn(written.warnings)
    status = EXIT_OK if done.diverged is None else EXIT_FAIL
    if written.ctrl_c_held and result.status != "interrupted":
        say("simulate", f"interrupted while writing the results; finished writing them first, in {written.folder}")
        status = EXIT_INTERRUPTED
    if done.diverged is not None:
        say("simulate", f"error: {done.diverged}; partial record in {written.folder}")
    if result.status == "interrupted":
        where = f"t = {result.t[-1]:.4g} s" if len(result.t) else "the start"
        say("simulate", f"interrupted at {where}; partial record in {written.folder}")
        status = EXIT_INTERRUPTED
    if not args.quiet:
        if written.summary["max_abs_error"] is not None:
            print(summary_table(written.summary, result.v_names))
        print(summary_line(written.summary))
        print(unmodelled_line(written.summary))
        hint = round_off_hint(written.summary)
        if hint:
            print(hint)
        print("wrote " + ", ".join(str(p) for p in written.files))
    if args.view and len(result.t):
        from ctc.viz.viewer import desired_of, view_arrays

        q_des, target = desired_of(result)
        view_arrays(
            built.robot, result.t, result.q, q_des, live=True, rate=args.rate, geometry=args.geometry, target=target
        )
    return status
