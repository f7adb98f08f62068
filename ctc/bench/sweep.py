"""The sweep benchmark (``ctc bench``'s ``sweep`` keys): executors against each other and against one-by-one runs.

The workload: one-second runs of the paper's arm, a grid of K_p × payload mass (2000 cases: 50 × 40,
each payload one plant model, so one kernel batch per chunk of its cases), computed torque with the
nominal model. Measured in this process, one sweep after another, after a warm-up sweep (the
threads and kernel-alone sweeps three times in turn, their medians; the others once):

- ``threads_1``, ``threads_2``: :func:`ctc.sweep` on 1 and 2 threads (wall and CPU time per case; CPU
  time counts every thread of this process);
- ``kernel_1``: the kernel's own stepping, the same inputs as one :func:`~ctc.engines.kernel.run_batch`
  per model on one thread, nothing else: ``overhead_share`` = (threads_1 − kernel_1) / kernel_1, what a
  sweep adds per case (building inputs, figures, rows, parts) relative to the kernel's run;
- ``simulate_kernel``, ``simulate_python``: one-by-one ``build_run(cfg).simulate()`` calls in a Python loop
  (what a user writes without sweeps), with the kernel engine and with the Python engine (subsets);
- ``dask_1``, ``dask_2``: a LocalCluster of 1 and 2 single-threaded workers (started before timing; CPU
  time summed over the workers);
- ``memory``: the peak RSS of a large sweep in a fresh child process (:func:`sweep_memory`).

The ratios are ``slower / faster`` (above 1: the second is faster). The machine's cores are shared:
``free_cores`` is the usable cores less what the rest of the machine kept busy (/proc/stat) during the
2-thread and 2-worker sweeps, and the 2-vs-1 goals are judged only when two were free
(``two_cores_free``): a busy core halves a two-thread speed-up.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from ctc.bench.report import busy_cpu_s

__all__ = ["FULL", "QUICK", "SweepSizes", "bench_spec", "sweep_bench", "sweep_memory"]


@dataclass(frozen=True)
class SweepSizes:
    """How much to measure.

    Attributes:
        kp_values: K_p values of the grid.
        payload_values: payload masses of the grid.
        duration: each case's simulated time [s].
        simulate_cases: cases run one by one with ``simulate`` (kernel engine).
        python_cases: cases run one by one in the Python engine.
        memory_cases: cases of the memory sweep.
        memory_duration: their simulated time [s].
    """

    kp_values: int
    payload_values: int
    duration: float
    simulate_cases: int
    python_cases: int
    memory_cases: int
    memory_duration: float


#: Timings of the threads and kernel-alone sweeps (the median is kept): one sweep's overhead share moves
#: by ±5 % of a case from one sweep to the next on a shared machine.
REPEATS = 3

FULL = SweepSizes(50, 40, 1.0, 200, 8, 100_000, 1.0)
QUICK = SweepSizes(5, 4, 0.05, 4, 2, 2000, 0.05)


def bench_spec(kp_values: int, payload_values: int, duration: float) -> dict[str, Any]:
    """The benchmark's spec: K_p in [10, 160] [1/s²] × a payload of 0..1 kg on link2, ``duration`` seconds each."""
    import numpy as np

    return {
        "duration": duration,
        "plant": {"payload": {"link": "link2", "mass": 0.0, "com": [0.0, 0.0, -0.2]}},
        "sweep": {
            "controller.kp": [float(x) for x in np.geomspace(10.0, 160.0, kp_values)],
            "plant.payload.mass": [float(x) for x in np.linspace(0.0, 1.0, payload_values)],
        },
    }


def _cpu() -> float:
    use = resource.getrusage(resource.RUSAGE_SELF)
    return use.ru_utime + use.ru_stime


def _timed(fn: Callable[[], object], cpu: Callable[[], float] = _cpu) -> dict[str, Any]:
    """Wall and CPU time of ``fn()``, and how many cores the rest of the machine kept busy meanwhile."""
    busy, wall, spent = busy_cpu_s(), time.perf_counter(), cpu()
    fn()
    wall, spent, busy_after = time.perf_counter() - wall, cpu() - spent, busy_cpu_s()
    others = None if busy is None or busy_after is None else max(0.0, (busy_after - busy - spent) / wall)
    return {"wall_s": wall, "cpu_s": spent, "others_busy_cores": others}


def _per_case(t: dict[str, Any], n: int) -> dict[str, Any]:
    return {**t, "wall_ms_per_case": 1e3 * t["wall_s"] / n, "cpu_ms_per_case": 1e3 * t["cpu_s"] / n}


def _kernel_only(spec: Any) -> dict[str, Any]:
    """The kernel's stepping alone: the sweep's own inputs, one batch per model, one thread."""
    from ctc.engines import kernel
    from ctc.memo import Memo
    from ctc.sweeps.cases import CaseSet
    from ctc.sweeps.prepare import prepare

    memo = Memo()
    batches: dict[int, list] = {}
    for case in CaseSet(spec):
        inp = prepare(case.spec(spec.base), memo).inp
        batches.setdefault(id(inp.plant), []).append(inp)
    return _timed(lambda: [kernel.run_batch(b, threads=1) for b in batches.values()])


def _one_by_one(spec: Any, count: int, engine: str) -> dict[str, Any]:
    from ctc.exceptions import SimulationDiverged
    from ctc.runs.run import build_run
    from ctc.sweeps.cases import CaseSet

    cases = CaseSet(spec)
    step = max(1, len(cases) // count)
    chosen = [cases[i] for i in range(0, len(cases), step)][:count]

    def run() -> None:
        for case in chosen:
            try:
                build_run(case.spec(spec.base).with_values({"simulation.engine": engine})).simulate()
            except SimulationDiverged:
                pass

    return _per_case(_timed(run), len(chosen))


def _dask(spec: Any, workers: int) -> dict[str, Any]:
    from ctc.sweeps import sweep
    from ctc.sweeps.executors.dask import DaskExecutor

    executor = DaskExecutor(workers=workers)
    try:

        def cluster_cpu() -> float:
            return sum(executor.client.run(_cpu).values())

        sweep(spec, executor=executor)  # warm-up: workers import ctc and load the robot
        return _timed(lambda: sweep(spec, executor=executor), cluster_cpu)
    finally:
        executor.close()


_CHILD = """
import json, sys, tempfile
from ctc.bench.memory import peak_rss_mb
from ctc.bench.sweep import bench_spec
from ctc.sweeps import sweep
n_kp, n_m, duration, workers = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
with tempfile.TemporaryDirectory() as out:
    result = sweep(bench_spec(n_kp, n_m, duration), out=out, workers=workers, figures=False)
    facts = {"rss_mb": peak_rss_mb(), "cases": result.table.num_rows, "wall_s": result.summary["wall_time_s"]}
    print(json.dumps(facts))
"""


def sweep_memory(cases: int, duration: float, workers: int = 2) -> dict[str, Any]:
    """Peak RSS [MB] of a sweep of about ``cases`` cases of ``duration`` s into a folder, in a fresh child process.

    The grid is K_p × payload (100 payload masses, ``cases / 100`` gains); figures are left out.
    """
    n_m = min(100, cases)
    n_kp = max(1, cases // n_m)
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(n_kp), str(n_m), str(duration), str(workers)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return {**json.loads(proc.stdout.splitlines()[-1]), "duration_s": duration}


def sweep_bench(quick: bool = False, progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The ``sweep`` part of the benchmark report (see the module docstring); ``quick``: tiny sizes, the same keys."""
    from ctc.engines.kernel import usable_cores
    from ctc.sweeps import sweep
    from ctc.sweeps.spec import as_spec

    say = progress or (lambda text: None)
    sizes = QUICK if quick else FULL
    spec = as_spec(bench_spec(sizes.kp_values, sizes.payload_values, sizes.duration))
    n = spec.n
    say(f"sweep: {n} cases of {sizes.duration:g} s, warm-up")
    sweep(spec, workers=2)
    out: dict[str, Any] = {"cases": n, "case_duration_s": sizes.duration, "sizes": asdict(sizes)}
    say("sweep: threads 1 and 2, the kernel alone (each timed 3 times in turn, medians)")
    timings: dict[str, list[dict[str, Any]]] = {"threads_1": [], "threads_2": [], "kernel_1": []}
    for _ in range(REPEATS):  # interleaved: a drift of the shared machine hits all three alike
        timings["threads_1"].append(_timed(lambda: sweep(spec, workers=1)))
        timings["threads_2"].append(_timed(lambda: sweep(spec, workers=2)))
        timings["kernel_1"].append(_kernel_only(spec))
    for key, runs in timings.items():
        out[key] = _per_case(sorted(runs, key=lambda r: r["wall_s"])[len(runs) // 2], n)
    say("sweep: one-by-one simulate (kernel, Python engine)")
    out["simulate_kernel"] = _one_by_one(spec, sizes.simulate_cases, "kernel")
    out["simulate_python"] = _one_by_one(spec, sizes.python_cases, "python")
    say("sweep: dask LocalCluster, 1 and 2 workers")
    out["dask_1"] = _per_case(_dask(spec, 1), n)
    out["dask_2"] = _per_case(_dask(spec, 2), n)
    say(f"sweep: memory of {sizes.memory_cases} cases of {sizes.memory_duration:g} s (child process)")
    out["memory"] = sweep_memory(sizes.memory_cases, sizes.memory_duration)
    wall = {k: out[k]["wall_ms_per_case"] for k in ("threads_1", "threads_2", "kernel_1", "dask_1", "dask_2")}
    out["ratios"] = {
        "threads_2_vs_1": wall["threads_1"] / wall["threads_2"],
        "threads_2_vs_simulate_kernel": out["simulate_kernel"]["wall_ms_per_case"] / wall["threads_2"],
        "threads_2_vs_simulate_python": out["simulate_python"]["wall_ms_per_case"] / wall["threads_2"],
        "dask_2_vs_1": wall["dask_1"] / wall["dask_2"],
        "dask_2_over_threads_2": wall["dask_2"] / wall["threads_2"],
    }
    out["overhead_share"] = (wall["threads_1"] - wall["kernel_1"]) / wall["kernel_1"]
    out["overhead_ms_per_case"] = wall["threads_1"] - wall["kernel_1"]
    usable = usable_cores()
    others = [out[k]["others_busy_cores"] for k in ("threads_2", "dask_2")]
    free = None if None in others else max(0.0, usable - max(others))
    out["machine"] = {"usable_cores": usable, "load_average": list(os.getloadavg())}
    out.update(free_cores=free, two_cores_free=None if free is None else free >= 1.9)
    out["goals"] = {
        "threads_2_vs_1 >= 1.8": out["ratios"]["threads_2_vs_1"] >= 1.8,
        "threads_2_vs_simulate >= 15 (kernel engine)": out["ratios"]["threads_2_vs_simulate_kernel"] >= 15,
        "threads_2_vs_simulate >= 15 (Python engine)": out["ratios"]["threads_2_vs_simulate_python"] >= 15,
        "dask_2_vs_1 >= 1.5": out["ratios"]["dask_2_vs_1"] >= 1.5,
        "dask_2 within 1.3x of threads_2": out["ratios"]["dask_2_over_threads_2"] <= 1.3,
        "overhead <= 10 % of a case": out["overhead_share"] <= 0.10,
        "memory < 400 MB": out["memory"]["rss_mb"] < 400,
    }
    return out


if __name__ == "__main__":
    print(json.dumps(sweep_bench(quick="--quick" in sys.argv, progress=lambda t: print(t, file=sys.stderr)), indent=2))
