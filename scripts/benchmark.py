"""Benchmark ctc: controller step, paper run (vs a plain loop and MuJoCo), batch throughput, memory.

Prints a table and, with ``--out FILE``, writes the report (see ``ctc.bench.suite``): the same
command as ``ctc bench``, runnable from a checkout. Usage:
``python scripts/benchmark.py [--out FILE] [--json] [--quick] [--threads N] [--quiet]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctc.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
