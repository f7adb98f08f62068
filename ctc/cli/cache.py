"""``ctc cache``: the compiled models of engine "generated" (list them, their size, clear them)."""

from __future__ import annotations

import argparse
import time

from ctc.cli.common import EXIT_OK, Warnings, add_json

__all__ = ["add_parser", "run"]

_EPILOG = """\
the cache: $CTC_CACHE/generated (else ~/.cache/ctc/generated), one library and one integrity record
(its size and SHA-256) per model. It holds at most $CTC_CACHE_MAX_BYTES (bytes, or 500M, 2G; default
256M): after each build the least recently used models are removed until it fits.

what is loaded: only from a cache whose folders are yours and not writable by group or others, only
libraries of yours (not writable by others) whose bytes match the record written when ctc built them.
Another folder is refused (engine 'auto' runs the kernel and says why); a damaged library is built again.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc cache``."""
    p = sub.add_parser(
        "cache",
        help="list, size or clear the compiled models of engine 'generated'",
        description="The compiled models of engine 'generated': list them, their size, clear them.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "action", nargs="?", default="list", choices=("list", "size", "clear"),
        help="list the models (default), print their size against the cap, or remove them",
    )  # fmt: skip
    add_json(p)
    p.add_argument("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def _size(n: float) -> str:
    """Bytes with a binary unit: "812 B", "15.3 KiB", "256 MiB"."""
    unit = "B"
    for bigger in ("KiB", "MiB", "GiB"):
        if n < 1024:
            break
        n, unit = n / 1024, bigger
    return f"{int(n)} B" if unit == "B" else f"{n:.3g} {unit}"


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """List, size or clear the cache; print a table, a line, or JSON."""
    from ctc.engines.dynamics_writer import cache
    from ctc.runs import strict_json

    folder, cap = cache.cache_folder(), cache.max_bytes()  # a bad $CTC_CACHE_MAX_BYTES: one line, exit 2
    problem = cache.untrusted_folder()
    if problem:
        warn([problem])
    found = cache.clear(folder) if args.action == "clear" else cache.entries(folder)
    total = sum(e.size for e in found)
    if args.json:
        key = "removed" if args.action == "clear" else "entries"
        out = {"folder": str(folder), "bytes": total, "max_bytes": cap, key: [e.to_dict() for e in found]}
        print(strict_json.dumps({"warnings": warn.collected, **out}, indent=2))
        return EXIT_OK
    models = f"{len(found)} compiled model{'s' * (len(found) != 1)}"
    if args.action == "clear":
        print(f"removed {models} ({_size(total)}) from {folder}")
        return EXIT_OK
    if args.action == "list" and found:
        print(f"{'key':<32}  {'robot':<16} {'nv':>3} {'lines':>6} {'build':>7} {'size':>10}  last used")
        for e in reversed(found):  # the most recently used first
            f = e.facts
            build = f"{f['build_s']:.2f} s" if isinstance(f.get("build_s"), int | float) else "?"
            used = time.strftime("%Y-%m-%d %H:%M", time.localtime(e.last_used))
            print(
                f"{e.key:<32}  {str(f.get('robot', '?'))[:16]:<16} {f.get('nv', '?'):>3} "
                f"{f.get('source_lines', '?'):>6} {build:>7} {_size(e.size):>10}  {used}"
            )
    print(f"{models}, {_size(total)} of at most {_size(cap)} ($CTC_CACHE_MAX_BYTES), in {folder}")
    return EXIT_OK
