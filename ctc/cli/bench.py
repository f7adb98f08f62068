"""``ctc bench``: controller step, paper run (vs a plain loop and MuJoCo), batch throughput, memory."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ctc.cli.common import EXIT_OK, Warnings, add_json, positive_int
from ctc.exceptions import CtcError

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc bench``: ``--out FILE`` writes the report; ``--json`` prints it instead of the table."""
    p = sub.add_parser("bench", help="benchmark: controller step, paper run vs a plain loop and MuJoCo, batch, memory")
    add = p.add_argument
    add("--out", metavar="FILE", help="also write the report as JSON to FILE")
    add_json(p)
    add("--quick", action="store_true", help="tiny sizes (seconds; checks the keys, not the speed)")
    add("--threads", type=positive_int, default=2, help="batch threads besides 1 and 2 (default 2)")
    add("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Run the benchmark; print the table (or the JSON), write the report."""
    from ctc.bench.suite import format_table, run_benchmark
    from ctc.runs import strict_json

    progress = None if args.quiet else (lambda text: print(f"ctc bench: {text}", file=sys.stderr))
    report = run_benchmark(quick=args.quick, threads=args.threads, progress=progress)
    if args.json:
        print(strict_json.dumps({"warnings": warn.collected, **report}, indent=2))
    else:
        print(format_table(report))
    if args.out:
        try:
            Path(args.out).write_text(strict_json.dumps(report, indent=2) + "\n")
        except OSError as err:
            raise CtcError(f"cannot write {args.out}: {err}") from err
        if not args.json:
            print(f"wrote {args.out}")
    return EXIT_OK
