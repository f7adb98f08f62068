"""``ctc sweep``: many runs of a spec (a grid, random or Latin-hypercube design), or one case replayed."""

from __future__ import annotations

import argparse
import sys

from ctc.cli.common import EXIT_FAIL, EXIT_INTERRUPTED, EXIT_OK, Warnings, positive_int

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc sweep``."""
    from ctc.names import EXECUTORS

    p = sub.add_parser("sweep", help="many runs of a spec: a grid, random or Latin-hypercube sweep of its settings")
    add = p.add_argument
    add("spec", metavar="SPEC.toml", help="the sweep spec: base run spec, overrides, [sweep] kind and axes")
    add("--out", default="sweep", metavar="DIR", help="the sweep's folder (default sweep/); with --replay, the run's")
    add("--executor", choices=EXECUTORS, default="threads", help="where the cases run (default threads)")
    scheduler_help = (
        "an existing dask cluster (--executor dask); it is trusted with pickles: its scheduler and workers run "
        "the code ctc sends and ctc unpickles what they return, so give only a cluster you trust (tls:// on a "
        "shared network)"
    )
    add("--scheduler", metavar="tcp://HOST:PORT", help=scheduler_help)
    add("--workers", type=positive_int, help="threads, processes or LocalCluster workers (default: all cores)")
    add("--replay", metavar="CASE", help="run one case (id, unique id prefix or index) and write its run folder")
    force_help = (
        "start anew a folder of another sweep's spec, or write beside files no sweep wrote (never over "
        "files of a sweep's names: summary.json, results.parquet, spec.json, parts/, the figures)"
    )
    add("--force", action="store_true", help=force_help)
    add("--no-figures", action="store_true", help="no heat map / CDF / scatter figures")
    add("--quiet", action="store_true", help="no progress, no summary, no warnings")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Run the sweep (or replay one case) and print what it found."""
    from ctc.sweeps import replay, sweep

    if args.replay is not None:
        done = replay(args.spec, args.replay, args.out, figures=not args.no_figures, force=args.force)
        if not args.quiet:
            print(f"case {done.case.id} (index {done.case.index}): {done.case.values}, status {done.result.status}")
            if done.written is not None:
                print("wrote " + ", ".join(str(p) for p in done.written.files))
        return EXIT_OK if done.diverged is None else EXIT_FAIL
    try:
        result = sweep(
            args.spec, args.out, args.executor, workers=args.workers, scheduler=args.scheduler, force=args.force,
            progress=not args.quiet, figures=not args.no_figures,
        )  # fmt: skip
    except KeyboardInterrupt:
        print(f"ctc sweep: interrupted; the cases done are in {args.out}: the same command resumes", file=sys.stderr)
        return EXIT_INTERRUPTED
    if not args.quiet:
        counts, best = result.counts, result.best
        print(f"{result.summary['cases']} cases: " + ", ".join(f"{n} {s}" for s, n in counts.items()))
        if best is not None:
            values = ", ".join(f"{k} = {best[k]!r}" for k in result.spec.keys)
            print(f"best ({result.summary['criterion']['meaning']}): {best['id']}, {values}: {best['value']:.4g}")
        print("wrote " + ", ".join(str(p) for p in result.files))
    return EXIT_OK
