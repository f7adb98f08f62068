"""``ctc export``: the run's control law as a C library (ctc_law.h/.c, CMakeLists.txt, README.md), or ``--check``.

::

    ctc export --config results/config.toml --out law/    # a run folder's config, or the usual simulate flags
    ctc export --controller adaptive --control-period 0.001 --out law/
    ctc export --check results/                            # compile and replay the record: the worst difference
    ctc export --config task_run/config.toml --out law/    # a task-space law: ctc_law_task_step takes x_des too
"""

from __future__ import annotations

import argparse

from ctc.cli.common import EXIT_FAIL, EXIT_OK, Warnings, add_robot_args, add_run_args, run_spec

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc export``."""
    from ctc.names import CONTROLLER_KINDS as EXPORTED_KINDS

    p = sub.add_parser(
        "export",
        help="write the controller's law as a C library (C99, libm only), or --check it against a run",
        epilog="The law, its units, joint order and provenance: the README.md written with it. "
        "--check RUN exports RUN's config.toml, compiles it with gcc -std=c99 -Wall -Wextra -Werror -pedantic "
        "and replays RUN's record through ctc_law_step (exit 0: equal to 1e-12, 1: different).",
    )
    add_robot_args(p, "TOML run spec (a run folder's config.toml; flags override it)")
    add = p.add_argument
    add("--out", metavar="DIR", help="the export folder (default ctc_law/; with --check: a temporary folder)")
    add("--controller", metavar="KIND", help=f"controller: {', '.join(EXPORTED_KINDS)} (default ctc)")
    add_run_args(p)
    add("--check", metavar="RUN", help="a run folder: export its config, compile it and replay its record")
    add("--quiet", action="store_true", help="no warnings")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Export the law of the flags (or check a run folder); print what was written or the worst difference."""
    from ctc.export import check_run, law_of_run, write_export
    from ctc.export.law import check_kind
    from ctc.runs.run import build_run

    if args.controller is not None:
        check_kind(args.controller)
    if args.check is not None:
        check = check_run(args.check, out=args.out)
        print(check.line())
        return EXIT_OK if check.passed else EXIT_FAIL
    spec = run_spec(args)
    check_kind(spec.controller.kind)  # before the run is built
    built = build_run(spec)
    warn(built.robot.warnings)
    law = law_of_run(built, config=args.config)
    written = write_export(law, args.out or "ctc_law")
    mode = f"period {law.period:g} s" if law.sampled else f"continuous control (period taken as dt = {law.period:g} s)"
    task = "" if law.task is None else f", frame {law.task.frame!r}, axes {', '.join(law.task.axis_names)}"
    print(f"law {law.kind!r} of {built.robot.name}: nq = {law.nq}, nv = {law.nv}{task}, {mode}")
    print("wrote " + ", ".join(str(p) for p in written))
    return EXIT_OK
