"""The first use of engine "generated": writing a model's C and compiling it, timed in a fresh folder.

Engine "generated" (:mod:`ctc.engines.dynamics_writer`) pays this once per model (its library is then
loaded from the cache); the paper-run figures of :mod:`ctc.bench.suite` are taken after it.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from ctc.engines.dynamics_writer.library import compile_library
from ctc.engines.dynamics_writer.writer import c_source
from ctc.exceptions import KernelUnavailable
from ctc.robot import Robot

__all__ = ["first_use"]


def first_use(robots: dict[str, Robot]) -> dict[str, dict]:
    """Per robot: the C writer's time, writing and compiling together (no cache), the C's and library's sizes.

    Returns:
        {robot key: {"generate_s", "generate_and_compile_s", "c_lines", "library_kb"}}, or
        {robot key: {"generate_and_compile_s": None, "note": why}} when the model cannot be generated.
    """
    out: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="ctc-bench-generated-") as tmp:
        for key, robot in robots.items():
            library = Path(tmp) / f"{key}.so"
            try:
                start = time.perf_counter()
                source = c_source(robot.model)
                generate = time.perf_counter() - start
                start = time.perf_counter()
                compile_library(robot.model, library)  # writes the C again, then compiles it
                total = time.perf_counter() - start
            except KernelUnavailable as err:
                out[key] = {"generate_and_compile_s": None, "note": str(err)}
                continue
            out[key] = {
                "generate_s": generate,
                "generate_and_compile_s": total,
                "c_lines": source.count("\n"),
                "library_kb": library.stat().st_size / 1024,
            }
    return out
