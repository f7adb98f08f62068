"""Benchmark ctc: controller step, paper run (vs a plain loop and MuJoCo), batch throughput, memory.

Prints a table and, with ``--json FILE``, writes the report (see ``ctc.benchmark``). The same as
``ctc bench``. Usage: ``python scripts/benchmark.py [--json FILE] [--quick] [--threads N]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctc.benchmark import format_table, run_benchmark


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the table, write the JSON; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write the report as JSON")
    parser.add_argument("--quick", action="store_true", help="tiny sizes (seconds; checks the keys, not the speed)")
    parser.add_argument("--threads", type=int, default=2, help="batch threads besides 1 and 2 (default 2)")
    args = parser.parse_args(argv)
    report = run_benchmark(quick=args.quick, threads=args.threads, progress=lambda text: print(text, file=sys.stderr))
    print(format_table(report))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
