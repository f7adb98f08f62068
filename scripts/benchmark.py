"""Benchmark ctc: controller step, paper run (vs a plain loop and MuJoCo), anchors, batch throughput, memory.

Prints a table, ending with issue 25's goals (each key, its value, its bound, met or not) and, with
``--out FILE``, writes the report (see ``ctc.bench.suite``): the same command as ``ctc bench``,
runnable from a checkout. Usage:
``python scripts/benchmark.py [--out FILE] [--json] [--quick] [--threads N] [--quiet]``.

The report written with ``--out`` also holds ``export.<robot>``: ``step_ns`` of the exported C law's
``ctc_law_step``, ``python_api_ns`` of the same law through ctc's API, both as ratios to one C++
``pinocchio::rnea`` (:mod:`ctc.export.timing`). ``--export-only [--quick] [--out FILE]`` measures
those alone and prints them as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctc.cli import main


def _export_part(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    """The flags this script reads itself (``--export-only``, and ``--out``, ``--quick`` it shares with ctc bench)."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--export-only", action="store_true")
    parser.add_argument("--out")
    parser.add_argument("--quick", action="store_true")
    known, _ = parser.parse_known_args(argv)
    return known, [a for a in argv if a != "--export-only"]


def _export_entries(quick: bool) -> dict:
    from ctc.export.timing import export_timing

    return {"export": export_timing(quick=quick)}


if __name__ == "__main__":
    flags, rest = _export_part(sys.argv[1:])
    if flags.export_only:
        entries = _export_entries(flags.quick)
        text = json.dumps(entries, indent=2)
        print(text)
        if flags.out:
            Path(flags.out).write_text(text + "\n")
        sys.exit(0)
    code = main(["bench", *rest])
    if code == 0 and flags.out:  # the exported law's entries join the report
        report = json.loads(Path(flags.out).read_text())
        report.update(_export_entries(flags.quick))
        Path(flags.out).write_text(json.dumps(report, indent=2) + "\n")
    sys.exit(code)
