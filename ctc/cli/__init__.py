"""The ``ctc`` command: a thin layer that parses, calls the library, prints and writes.

One module per command (:mod:`.check`, :mod:`.gains`, :mod:`.simulate`, :mod:`.compare`, :mod:`.derive`,
:mod:`.identify`, :mod:`.excite`, :mod:`.sweep`, :mod:`.view`, :mod:`.robots`, :mod:`.bench`, :mod:`.cache`),
each with ``add_parser(sub)`` and ``run(args, warn)``; the flags they share, and the one road from flags to
a run spec and a robot, in :mod:`.common`; the parser and :func:`main` in :mod:`.app`.

Exit codes: 0 success, 1 a check or run that failed on its own terms (a diverged
run: its partial record is written), 2 bad input (any :class:`ctc.exceptions.CtcError`,
printed as one line, no traceback), 130 interrupted by Ctrl-C or SIGTERM (what was done is written),
141 stdout closed by its reader (``ctc ... --json | head``: no traceback).

Warnings (the robot's, the run's, and Python warnings raised meanwhile) are printed once each
as ``ctc COMMAND: warning: ...`` on stderr, none with ``--quiet``. ``--json`` means the same in every
command that has it: the answer as JSON on stdout instead of a table, the warnings in its
``warnings`` list, and on exit 2 ``{"error": ..., "exit_code": 2, "warnings": [...]}`` on stdout besides
the one error line on stderr.
"""

from __future__ import annotations

from ctc.cli.app import build_parser, main

__all__ = ["build_parser", "main"]
