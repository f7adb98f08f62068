"""The benchmark's report: the machine it ran on, the issue's goals met or not, and the plain-text table."""

from __future__ import annotations

import os
import platform
from typing import Any

import numpy as np
import pinocchio as pin


def busy_cpu_s() -> float | None:
    """CPU seconds the whole machine has spent busy since boot (/proc/stat), or None where it cannot be read."""
    try:
        with open("/proc/stat") as f:
            fields = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def machine_info() -> dict[str, Any]:
    """CPU, cores and versions (no hostname)."""
    import eigenpy

    from ctc.engines import kernel
    from ctc.version import __version__

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    try:
        import mujoco

        mujoco_version = mujoco.__version__
    except ImportError:
        mujoco_version = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "usable_cores": kernel.usable_cores(),
        "system": f"{platform.system()} {platform.release()} {platform.machine()}",
        "python": platform.python_version(),
        "ctc": __version__,
        "pin": pin.__version__,
        "eigenpy": eigenpy.__version__,
        "numpy": np.__version__,
        "mujoco": mujoco_version,
        "kernel": kernel.available(),
    }


#: The issue's goals: (figure path, comparison, bound, what it means).
GOALS = (
    (("whole_process", "long_run_ratio"), "<=", 0.3, "ctc simulate 300 s (whole process) <= 0.3x the plain loop"),
    (("whole_process", "long_run_1000s_rss_mb"), "<=", 400.0, "peak RSS of the 1000-s run <= 400 MB"),
    (("whole_process", "default_simulate_s"), "<=", 0.8, "default ctc simulate (figures on) <= 0.8 s"),
    (
        ("paper_run", "two_link", "sampled", "python_around_share"),
        "<=",
        0.05,
        "Python around the loop <= 5 % of a paper run",
    ),
    (("paper_run", "two_link", "sampled", "ratio_vs_reference"), "<=", 0.2, "paper run >= 5x the plain loop"),
    (("paper_run", "two_link", "sampled", "ratio_vs_mujoco"), "<=", 0.5, "paper run >= 2x MuJoCo"),
    (("paper_run", "two_link", "sampled", "ratio_vs_mujoco_c"), "<=", 0.2, "paper run >= 5x MuJoCo's C loop"),
    (("paper_run", "panda7", "sampled", "ratio_vs_mujoco_c"), "<=", 1 / 1.5, "Panda run >= 1.5x MuJoCo's C loop"),
    (("paper_run", "panda7", "sampled", "ratio_vs_reference"), "<=", 0.5, "Panda run >= 2x its plain loop"),
    (("controller_step", "panda7", "ratio"), "<=", 2.5, "Panda step <= 2.5x bare rnea"),
    (("controller_step", "two_link", "ratio"), "<=", 4.0, "two-link step <= 4x bare rnea"),
    (("batch", "threads_speedup"), ">=", 1.7, "batch: 2 threads >= 1.7x 1 thread"),
    (("batch", "kernel_2threads_vs_python"), ">=", 10.0, "batch: 2 threads >= 10x one by one in Python"),
    (("urdf_check", "check_s"), "<=", 2.0, "10 000-link URDF checked in <= 2 s"),
    (
        ("generated", "panda7", "generate_and_compile_s"),
        "<=",
        60.0,
        "Panda's generated dynamics: first use (C written and compiled) <= 60 s",
    ),
    (
        ("paper_run", "two_link", "sampled_full_plant", "ratio_vs_plain_kernel"),
        "<=",
        1.3,
        "full plant (friction, disturbance, payload, noise) <= 1.3x the plain run",
    ),
    (
        ("paper_run", "two_link", "sampled_full_plant", "kernel_speedup_vs_python"),
        ">=",
        5.0,
        "full plant: kernel >= 5x the Python loop",
    ),
    (("sweep", "ratios", "threads_2_vs_1"), ">=", 1.8, "sweep: 2 threads >= 1.8x 1 thread"),
    (("sweep", "ratios", "threads_2_vs_simulate_kernel"), ">=", 15.0, "sweep: >= 15x one-by-one ctc.simulate"),
    (("sweep", "ratios", "dask_2_vs_1"), ">=", 1.5, "sweep: dask, 2 workers >= 1.5x 1 worker"),
    (("sweep", "ratios", "dask_2_over_threads_2"), "<=", 1.3, "sweep: dask within 1.3x of threads"),
    (("sweep", "overhead_share"), "<=", 0.10, "sweep: per-case overhead <= 10 % of a 1-s case"),
    (("sweep", "memory", "rss_mb"), "<=", 400.0, "sweep: peak RSS of the memory sweep <= 400 MB"),
)


#: Goals judged only when a condition of the machine held: figure path -> (condition path, what it means).
CONDITIONS = {
    ("batch", "threads_speedup"): (("batch", "two_cores_free"), "judged only with 2 free cores"),
    ("sweep", "ratios", "threads_2_vs_1"): (("sweep", "two_cores_free"), "judged only with 2 free cores"),
    ("sweep", "ratios", "dask_2_vs_1"): (("sweep", "two_cores_free"), "judged only with 2 free cores"),
}


def _figure(report: dict[str, Any], path: tuple[str, ...]) -> Any:
    value: Any = report  # a nested dict of the report, then the figure (or None)
    for key in path:
        value = value.get(key) if isinstance(value, dict) else None
    return value


def goals(report: dict[str, Any]) -> list[dict[str, Any]]:
    """Each goal with its figure and whether this run met it (None where the figure is missing or not judged)."""
    out = []
    for path, op, bound, text in GOALS:
        value = _figure(report, path)
        met = None if value is None else (value <= bound if op == "<=" else value >= bound)
        goal: dict[str, Any] = {
            "goal": text,
            "figure": ".".join(path),
            "value": value,
            "bound": f"{op} {bound}",
            "met": met,
        }
        if path in CONDITIONS:
            condition, meaning = CONDITIONS[path]
            held = _figure(report, condition)
            goal["judged"] = bool(held)
            if not held:
                free = _figure(report, (*condition[:-1], "free_cores"))
                goal["met"] = None
                goal["note"] = f"not judged: {meaning}, {free:.2f} were free" if free is not None else meaning
        out.append(goal)
    return out


def _generated_lines(report: dict[str, Any]) -> list[str]:
    """The generated engine's lines: its first use per robot, then its ratios to the kernel and to MuJoCo from C."""
    first = ", ".join(
        f"{key} {'—' if g['generate_and_compile_s'] is None else format(g['generate_and_compile_s'], '.2f')} s"
        for key, g in report.get("generated", {}).items()
    )
    out = [f"  generated, first use (C written and compiled): {first}"] if first else []
    for name, label in (("ratio_generated_vs_kernel", "kernel"), ("ratio_generated_vs_mujoco_c", "mj-C")):
        ratios = [
            f"{key} {mode} {r[name]:.3f}"
            for key, modes in report["paper_run"].items()
            for mode, r in modes.items()
            if isinstance(r, dict) and r.get(name) is not None
        ]
        if ratios:
            out.append(f"  generated / {label}: " + ", ".join(ratios))
    return out


def format_table(report: dict[str, Any]) -> str:
    """The report as a plain-text table."""

    def fmt(x: float | None, spec: str) -> str:
        return "—" if x is None else format(x, spec)

    lines = [
        f"ctc benchmark{' (quick)' if report['quick'] else ''}: {report['machine']['cpu']}, "
        f"{report['machine']['usable_cores']} usable cores, pin {report['machine']['pin']}, "
        f"mujoco {report['machine']['mujoco']}"
    ]
    lines += ["", f"{'controller step':<24} {'step [us]':>10} {'rnea [us]':>10} {'ratio':>7} {'torque() [us]':>14}"]
    for key, s in report["controller_step"].items():
        lines.append(
            f"{key:<24} {s['step_us']:>10.3f} {s['bare_rnea_us']:>10.3f} {s['ratio']:>7.2f} "
            f"{s['python_torque_us']:>14.3f}"
        )
    lines += [
        "",
        f"{'paper run':<24} {'ours [s]':>9} {'kernel':>8} {'generated':>9} {'loop':>8} {'around':>6} {'python':>8} "
        f"{'plain':>8} {'ours/plain':>10} {'mj-py':>8} {'ours/mj-py':>10} {'mj-C':>8} {'ours/mj-C':>9} {'same':>4}",
    ]
    for key, modes in report["paper_run"].items():
        for mode, r in modes.items():
            if mode == "sampled_full_plant":
                continue  # its own line below
            checks = (r["reference_check"], r["mujoco_check"], r.get("mujoco_c_check"), r.get("generated_check"))
            same = all(c["passed"] for c in checks if c)
            lines.append(
                f"{key + ' ' + mode:<24} {r['wall_s']:>9.4f} {r['kernel_wall_s']:>8.4f} "
                f"{fmt(r['generated_wall_s'], '.4f'):>9} {r['loop_s']:>8.4f} {100 * r['python_around_share']:>5.1f}% "
                f"{r['python_wall_s']:>8.3f} {r['reference_wall_s']:>8.4f} {r['ratio_vs_reference']:>10.3f} "
                f"{fmt(r['mujoco_wall_s'], '.4f'):>8} {fmt(r['ratio_vs_mujoco'], '.3f'):>10} "
                f"{fmt(r.get('mujoco_c_wall_s'), '.4f'):>8} {fmt(r.get('ratio_vs_mujoco_c'), '.3f'):>9} "
                f"{'yes' if same else 'NO':>4}"
            )
    lines.append(
        "  ours = ctc.simulate end to end, default engine; kernel = engine 'kernel'; loop = the kernel loop's own "
        "time; around = Python around it; mj-py = MuJoCo from Python (callbacks reset), mj-C = from C (loop only)"
    )
    first: dict[str, Any] = next(iter(report["paper_run"].get("two_link", {}).values()), {})
    generated = first.get("generated_note")
    if generated:
        lines.append(f"  generated: {generated}")
    lines += _generated_lines(report)
    full = report["paper_run"].get("two_link", {}).get("sampled_full_plant")
    if full is not None:
        lines.append(
            f"{'two_link full plant':<24} {full['wall_s']:>10.4f} {'':>7} {full['python_wall_s']:>10.4f} "
            f"{'':>10} {'':>10}  kernel / plain kernel {full['ratio_vs_plain_kernel']:.2f}, "
            f"Python / kernel {full['kernel_speedup_vs_python']:.1f}"
        )
    fd = report.get("forward_dynamics")
    if fd is not None:
        ratios = ", ".join(f"{r['nv']}: {r['crba_over_aba']:.2f}" for r in fd["chains"])
        lines.append(
            f"forward dynamics, CRBA + Cholesky / ABA by nv: {ratios}; crossover nv = {fd['crossover_nv']} "
            f"(CRBA_MAX_NV in the code: {fd['crba_max_nv_in_code']})"
        )
    b = report["batch"]
    lines += [
        "",
        f"batch: {b['cases']} two-link cases of {b['case_duration_s']:g} s ({b['control']} control), "
        f"{fmt(b.get('free_cores'), '.2f')} of {b.get('usable_cores')} cores free",
        f"  {'':<16} {'cases/s':>10} {'wall/case [ms]':>15} {'CPU/case [ms]':>14} {'cores used':>11}",
        f"  {'python':<16} {b['python_cases_per_s']:>10.1f} {b['python_wall_per_case_ms']:>15.3f}",
    ]
    for key in sorted(k for k in b if k.startswith("kernel_") and isinstance(b[k], dict)):
        c = b[key]
        lines.append(
            f"  {key:<16} {c['cases_per_s']:>10.1f} {c['wall_per_case_ms']:>15.3f} {c['cpu_per_case_ms']:>14.3f} "
            f"{c['cores_used']:>11.2f}"
        )
    agree = "yes" if b["check"]["passed"] else "NO"
    lines.append(
        f"  2 threads / 1 thread {b['threads_speedup']:.2f} (wall), CPU per case 1 thread / 2 threads "
        f"{b['cpu_scaling']:.2f}, 2 threads / python {b['kernel_2threads_vs_python']:.0f}, same as single runs: {agree}"
    )
    if "urdf_check" in report:  # ctc.bench.urdf_check
        u = report["urdf_check"]
        lines += [
            "",
            f"URDF check of {u['links']} links ({u['movable_joints']} movable): {u['check_s']:.3f} s "
            f"({u['check_cpu_s']:.3f} s CPU), Pinocchio's load {u['pinocchio_load_s']:.3f} s, "
            f"ratio {u['ratio_vs_pinocchio']:.2f}",
        ]
    w = report.get("whole_process")
    if w is not None:
        lr = w["long_run"]
        lines += [
            "",
            f"whole processes (start to exit): {lr['command']}: {lr['ctc']['wall_s']:.3f} s "
            f"({lr['ctc']['rss_mb']:.0f} MB) against the plain loop keeping its arrays {lr['plain']['wall_s']:.3f} s: "
            f"ratio {w['long_run_ratio']:.3f}",
            f"  {w['run_1000s']['command']}: {w['run_1000s']['wall_s']:.3f} s, peak RSS "
            f"{w['long_run_1000s_rss_mb']:.0f} MB; {w['default_run']['command']}: {w['default_simulate_s']:.3f} s",
        ]
    sw = report.get("sweep")
    if sw is not None and "note" in sw:
        lines += ["", f"sweep: {sw['note']}"]
    elif sw is not None:
        r = sw["ratios"]
        lines += [
            "",
            f"sweep: {sw['cases']} two-link cases of {sw['case_duration_s']:g} s, "
            f"{fmt(sw.get('free_cores'), '.2f')} of {sw['machine']['usable_cores']} cores free",
            f"  {'':<16} {'wall/case [ms]':>15} {'CPU/case [ms]':>14}",
        ]
        for key in ("threads_1", "threads_2", "kernel_1", "simulate_kernel", "simulate_python", "dask_1", "dask_2"):
            c = sw[key]
            lines.append(f"  {key:<16} {c['wall_ms_per_case']:>15.3f} {c['cpu_ms_per_case']:>14.3f}")
        lines.append(
            f"  threads 2 / 1 {r['threads_2_vs_1']:.2f}, one-by-one simulate / threads 2 "
            f"{r['threads_2_vs_simulate_kernel']:.1f}, dask 2 / 1 {r['dask_2_vs_1']:.2f}, dask 2 / threads 2 "
            f"{r['dask_2_over_threads_2']:.2f}, overhead {100 * sw['overhead_share']:.1f} % of a case, "
            f"memory sweep of {sw['memory'].get('cases', '?')} cases {sw['memory']['rss_mb']:.0f} MB"
        )
    m = report["memory"]
    if report["quick"]:
        lines += ["", "quick mode: sizes too small for the figures to mean anything (a check of the keys only)"]
    lines += [
        "",
        f"peak RSS [MB]: paper run {m['paper_run_rss_mb']:.0f}, batch {m['batch_rss_mb']:.0f}, "
        f"baseline (import + load) {m['baseline_rss_mb']:.0f}",
        "",
        "goals:",
    ]
    for g in report["goals"]:
        verdict = {True: "met", False: "NOT met", None: "n/a"}[g["met"]]
        note = f" ({g['note']})" if g.get("note") else ""
        lines.append(f"  {g['goal']:<58} {fmt(g['value'], '.3f'):>8} {g['bound']:>7}  {verdict}{note}")
    return "\n".join(lines)
