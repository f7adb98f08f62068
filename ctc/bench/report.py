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


#: The goals of issue 25 (the contract), each a ratio measured side by side in one run (or a bound of this
#: run): (figure path, comparison, bound, what it means). The memory goals of the round before stay.
GOALS = (
    (("paper_run", "two_link", "sampled", "ratio_vs_mujoco_c"), "<=", 0.2, "two-link sampled <= 0.2x tight MuJoCo-C"),
    (
        ("paper_run", "two_link", "continuous", "ratio_vs_mujoco_c"),
        "<=",
        0.25,
        "two-link continuous <= 0.25x tight MuJoCo-C",
    ),
    (("paper_run", "panda7", "sampled", "ratio_vs_mujoco_c"), "<=", 0.5, "Panda sampled <= 0.5x tight MuJoCo-C"),
    (("paper_run", "panda7", "continuous", "ratio_vs_mujoco_c"), "<=", 0.6, "Panda continuous <= 0.6x tight MuJoCo-C"),
    (("chain", "ratio_generated_vs_mujoco_c"), "<=", 0.8, "30-joint chain: generated <= 0.8x tight MuJoCo-C"),
    (("sweep", "per_case_vs_mujoco_rollout"), "<=", 0.35, "sweep per case <= 0.35x mujoco.rollout (1 thread)"),
    (
        ("paper_run", "two_link", "sampled_full_plant", "ratio_vs_plain"),
        "<=",
        1.5,
        "full plant <= 1.5x the plain run (default engine)",
    ),
    (
        ("whole_process", "default_simulate_vs_import_floor"),
        "<=",
        2.5,
        "default ctc simulate <= 2.5x import numpy, pinocchio",
    ),
    (("whole_process", "version_vs_import_numpy"), "<=", 1.2, "ctc --version <= 1.2x import numpy"),
    (
        ("paper_run", "two_link", "sampled", "python_around_share"),
        "<=",
        0.10,
        "Python around the loop <= 10 % (default engine)",
    ),
    (("bench_wall_s",), "<=", 600.0, "the benchmark's own wall time <= 10 min [s]"),
    (("whole_process", "long_run_1000s_rss_mb"), "<=", 400.0, "peak RSS of the 1000-s run <= 400 MB"),
    (("sweep", "memory", "rss_mb"), "<=", 400.0, "sweep: peak RSS of the 100 000-case sweep <= 400 MB"),
)

#: The goals of the rounds before that no goal above replaces, judged and printed apart for continuity.
EARLIER_GOALS = (
    (("whole_process", "long_run_ratio"), "<=", 0.3, "ctc simulate 300 s (whole process) <= 0.3x the plain loop"),
    (("paper_run", "two_link", "sampled", "ratio_vs_reference"), "<=", 0.2, "paper run >= 5x the plain loop"),
    (("paper_run", "two_link", "sampled", "ratio_vs_mujoco"), "<=", 0.5, "paper run >= 2x MuJoCo"),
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
)

#: A table of goals: (figure path, "<=" or ">=", bound, what it means).
GoalTable = tuple[tuple[tuple[str, ...], str, float, str], ...]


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


def goals(report: dict[str, Any], table: GoalTable = GOALS) -> list[dict[str, Any]]:
    """Each goal of ``table`` with its figure and whether this run met it (None: the figure is missing or not judged).

    Returns:
        one dict per goal: goal (its text), figure (the dotted key), value, bound ("<= x" or ">= x"), met
        (True, False or None), and for a goal judged only under a condition of the machine judged and note.
    """
    out = []
    for path, op, bound, text in table:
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
        f"{'plain':>8} {'ours/plain':>10} {'mj-py':>8} {'ours/mj-py':>10} {'mj-C':>8} {'ours/mj-C':>9} "
        f"{'/loose':>6} {'same':>4}",
    ]
    for key, modes in report["paper_run"].items():
        for mode, r in modes.items():
            if mode == "sampled_full_plant":
                continue  # its own line below
            checks = (r["reference_check"], r["mujoco_check"], r.get("mujoco_c_check"), r.get("generated_check"),
                      r.get("mujoco_c_loose_check"))  # fmt: skip
            same = all(c["passed"] for c in checks if c)
            lines.append(
                f"{key + ' ' + mode:<24} {r['wall_s']:>9.4f} {r['kernel_wall_s']:>8.4f} "
                f"{fmt(r['generated_wall_s'], '.4f'):>9} {r['loop_s']:>8.4f} "
                f"{fmt(_pct(r['python_around_share']), '.1f'):>5}% "
                f"{r['python_wall_s']:>8.3f} {r['reference_wall_s']:>8.4f} {r['ratio_vs_reference']:>10.3f} "
                f"{fmt(r['mujoco_wall_s'], '.4f'):>8} {fmt(r['ratio_vs_mujoco'], '.3f'):>10} "
                f"{fmt(r.get('mujoco_c_cpu_s'), '.4f'):>8} {fmt(r.get('ratio_vs_mujoco_c'), '.3f'):>9} "
                f"{fmt(r.get('ratio_vs_mujoco_c_loose'), '.3f'):>6} {'yes' if same else 'NO':>4}"
            )
    lines.append(
        "  ours = ctc.simulate end to end, default engine; kernel = engine 'kernel'; loop = the kernel loop's own "
        "time; around = the default engine's call outside its loop; mj-py = MuJoCo from Python (callbacks reset); "
        "mj-C = the tight C loop's CPU time [s] (ctypes, same process, alternating rounds), ours/mj-C and /loose "
        "(the first, mj_inverse anchor) = CPU-time ratios"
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
            f"Python / kernel {full['kernel_speedup_vs_python']:.1f}, "
            f"implicit friction step / plain {full.get('ratio_vs_plain_implicit', float('nan')):.2f}"
        )
    lines += _anchor_lines(report)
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
            f"{w['long_run_1000s_rss_mb']:.0f} MB",
            f"  start-up ({w['startup_rounds']} alternating rounds, medians): {w['default_run']['command']} "
            f"{w['default_simulate_s']:.3f} s / {w['import_numpy_pinocchio']['command']} "
            f"{w['import_numpy_pinocchio']['wall_s']:.3f} s = {w['default_simulate_vs_import_floor']:.2f}; "
            f"ctc --version {w['version']['wall_s']:.3f} s / {w['import_numpy']['command']} "
            f"{w['import_numpy']['wall_s']:.3f} s = {w['version_vs_import_numpy']:.2f}",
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
        ro = sw.get("mujoco_rollout")
        if ro is not None:
            lines.append(
                f"  against mujoco.rollout ({ro['cases']} K_p x K_d cases, 1 thread each, CPU, {ro['rounds']} "
                f"alternating rounds): ctc.sweep {ro['ctc_cpu_ms_per_case']:.3f} ms / rollout "
                f"{ro['mujoco_cpu_ms_per_case']:.3f} ms per case = {ro['per_case_vs_mujoco_rollout']:.2f}; "
                f"same cases: {'yes' if ro['check']['passed'] else 'NO'}"
            )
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
        f"the benchmark's own wall time: {fmt(report.get('bench_wall_s'), '.0f')} s",
    ]
    for title, key in (("goals (issue 25):", "goals"), ("earlier goals:", "earlier_goals")):
        lines += ["", title]
        for g in report.get(key, []):
            verdict = {True: "met", False: "NOT met", None: "n/a"}[g["met"]]
            note = f" ({g['note']})" if g.get("note") else ""
            lines.append(
                f"  {g['goal']:<58} {g['figure']:<58} {fmt(g['value'], '.3f'):>8} {g['bound']:>8}  {verdict}{note}"
            )
    short = [g["figure"] for g in report.get("goals", []) if g["met"] is False]
    lines.append(f"  short of the goal: {', '.join(short) if short else 'none'}")
    return "\n".join(lines)


def _pct(x: float | None) -> float | None:
    return None if x is None else 100 * x


def _anchor_lines(report: dict[str, Any]) -> list[str]:
    """The tight anchor against the loose one, the 30-joint chain against MuJoCo-C, Python around the loop."""
    out = []
    tl = [
        f"{key} {mode} {r['tight_over_loose']:.2f}"
        for key, modes in report["paper_run"].items()
        for mode, r in modes.items()
        if isinstance(r, dict) and r.get("tight_over_loose") is not None
    ]
    if tl:
        out.append("  MuJoCo-C tight / loose (CPU): " + ", ".join(tl))
    ch = report.get("chain")
    if ch is not None:
        ratio = ch["ratio_generated_vs_mujoco_c"]
        out.append(
            f"{ch['joints']}-joint chain ({ch['duration_s']:g} s sampled, CPU, {ch['rounds']} rounds): generated / "
            f"tight MuJoCo-C {'—' if ratio is None else format(ratio, '.3f')}, kernel / MuJoCo-C "
            f"{ch['ratio_kernel_vs_mujoco_c']:.3f}; generated dynamics' first use "
            f"{'—' if ch['first_use_s'] is None else format(ch['first_use_s'], '.1f')} s"
            + (f" ({ch['generated_note']})" if ch.get("generated_note") else "")
        )
    return out
