"""The benchmark's memory figures: peak RSS of a workload, each measured in a fresh child process.

The child runs :func:`ctc.bench.suite.child_workload` ("import", "paper_run" or "batch") and prints
its own peak RSS, so that one workload's allocations do not hide in another's high-water mark.
"""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any

_CHILD = """
import json, sys
from ctc.bench import suite as benchmark
print(json.dumps(benchmark.child_workload(sys.argv[1], sys.argv[2] == "quick", int(sys.argv[3]))))
"""


def peak_rss_mb() -> float:
    """This process's peak resident set size [MB] (VmHWM; ru_maxrss where /proc is missing)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / (1024 * 1024 if sys.platform == "darwin" else 1024)


def memory(quick: bool, threads: int = 2) -> dict[str, Any]:
    """Peak RSS [MB] of the two-link paper run (10 s, sampled, kernel) and of the batch, each in a fresh child."""

    def child(name: str) -> float:
        proc = subprocess.run(
            [sys.executable, "-c", _CHILD, name, "quick" if quick else "full", str(threads)],
            capture_output=True,
            text=True,
            check=True,
        )
        return json.loads(proc.stdout.splitlines()[-1])["rss_mb"]

    return {
        "paper_run_rss_mb": child("paper_run"),
        "batch_rss_mb": child("batch"),
        "baseline_rss_mb": child("import"),
        "note": "peak RSS (VmHWM) of a child process; baseline: import ctc and load the two-link arm only",
    }
