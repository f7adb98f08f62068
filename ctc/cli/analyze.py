"""``ctc analyze``: the sampled, delayed computed-torque loop of a run, exactly: poles, margins, specs, figures."""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_OK, Warnings, add_json, add_robot_args, add_run_args, run_spec

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc analyze``."""
    from ctc.names import CONTROLLER_KINDS as CONTROLLERS

    p = sub.add_parser(
        "analyze",
        help="the sampled loop of a run per joint: poles, stability, margins, bandwidth, specs, Bode/Nyquist/region",
        description="Every joint's error loop under sampled computed torque (zero-order hold, the delay, the "
        "actuator lag, the velocity estimate of the run) as an exact discrete-time system: its poles and "
        "spectral radius, gain/phase/delay margins, bandwidth, the step-response specs next to the continuous "
        "design's, the K_p limit; what the linear analysis leaves out; the model-error margin. Takes --config "
        "or the flags of simulate; needs a control period.",
    )
    add_robot_args(p)
    p.add_argument("--controller", choices=sorted(CONTROLLERS), help="controller (default ctc)")
    add_run_args(p)
    add_json(p)
    p.add_argument("--out", metavar="DIR", help="write bode.png, nyquist.png and region.png for each joint here")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Analyse the run of the flags; print the table (or JSON), write the figures."""
    from ctc.analysis.report import analyze
    from ctc.runs import strict_json
    from ctc.runs.run import build_run

    built = build_run(run_spec(args))
    warn(built.robot.warnings)
    result = analyze(built)
    files: list[str] = []
    if args.out:
        from ctc.analysis.plots import write_figures

        files = [str(f) for f in write_figures(result, args.out)]
    if args.json:
        print(strict_json.dumps({"warnings": warn.collected, **result.as_dict(), "files": files}))
    else:
        print(result.table())
        if files:
            print("wrote " + ", ".join(files))
    return EXIT_OK
