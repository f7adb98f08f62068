"""The parser of the ``ctc`` command and :func:`main` (see :mod:`ctc.cli` for exit codes and ``--json``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from ctc.cli import (
    analyze,
    bench,
    cache,
    check,
    compare,
    derive,
    excite,
    export,
    gains,
    identify,
    robots,
    simulate,
    sweep,
    view,
)
from ctc.cli.common import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, EXIT_USAGE, Warnings
from ctc.exceptions import CtcError

__all__ = ["build_parser", "main"]

#: The commands in the order ``ctc --help`` lists them.
COMMANDS = (
    check,
    gains,
    simulate,
    analyze,
    compare,
    derive,
    export,
    identify,
    excite,
    sweep,
    view,
    robots,
    bench,
    cache,
)


class _UsageError(Exception):
    """An argparse error, raised instead of exiting so that ``main`` can also answer in JSON."""

    def __init__(self, parser: argparse.ArgumentParser, message: str) -> None:
        super().__init__(message)
        self.parser, self.message = parser, message


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors reach :func:`main` (its sub-parsers are of this class too)."""

    def error(self, message: str) -> NoReturn:
        """Raise the usage error (``main`` prints it as argparse does and exits with 2)."""
        raise _UsageError(self, message)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ctc`` command."""
    from ctc.version import __version__

    parser = _Parser(prog="ctc", description="Computed-torque control of robot manipulators.")
    parser.add_argument("--version", action="version", version=f"ctc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def _json_error(message: str, code: int, warn: Warnings | None = None) -> None:
    from ctc.runs import strict_json

    print(strict_json.dumps({"error": message, "exit_code": code, "warnings": warn.collected if warn else []}))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ctc`` command; return its exit code.

    SIGTERM is taken as Ctrl-C while the command runs (exit 130, what was done is written).

    Raises:
        SystemExit: 2 for a command line that argparse refuses (usage and one error line on stderr;
            with ``--json`` also the JSON error on stdout), 0 after ``--help``/``--version``.
    """
    from ctc.runs.interrupts import sigterm_as_ctrl_c

    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as err:
        err.parser.print_usage(sys.stderr)
        print(f"{err.parser.prog}: error: {err.message}", file=sys.stderr)
        if "--json" in argv:
            _json_error(f"{err.parser.prog}: {err.message}", EXIT_USAGE)
        raise SystemExit(EXIT_USAGE) from None
    func: Callable[[argparse.Namespace, Warnings], int] = args.func
    as_json = bool(getattr(args, "json", False))
    warn = Warnings(args.command, quiet=getattr(args, "quiet", False), collect=as_json)
    try:
        with sigterm_as_ctrl_c(), warn.capturing():
            return func(args, warn)
    except CtcError as err:
        print(f"ctc {args.command}: error: {err}", file=sys.stderr)
        if as_json:
            _json_error(str(err), EXIT_USAGE, warn)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"ctc {args.command}: interrupted", file=sys.stderr)
        if as_json:
            _json_error("interrupted", EXIT_INTERRUPTED, warn)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stdout's reader left (`ctc ... --json | head`): stop quietly, as a killed writer would
        _silence_stdout()
        return EXIT_BROKEN_PIPE


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's last flush does not report the broken pipe again."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
