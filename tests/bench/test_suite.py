"""The benchmark runs (quick mode) from the library, `ctc bench` and scripts/benchmark.py, and its report is whole."""

from __future__ import annotations

import importlib.util
import json
import math
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ctc.bench import suite as benchmark
from ctc.cli import main
from ctc.robot import load_robot

ROOT = Path(__file__).resolve().parents[2]
HAS_MUJOCO = importlib.util.find_spec("mujoco") is not None
ROBOTS = ("two_link", "panda7")
MODES = ("sampled", "continuous")


@pytest.fixture(scope="module")
def report() -> dict:
    return benchmark.run_benchmark(quick=True)


def _number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def assert_complete(report: dict) -> None:
    """Every key the issue lists is there, with a finite number (MuJoCo's: None only without mujoco)."""
    for robot in ROBOTS:
        step = report["controller_step"][robot]
        assert all(_number(step[k]) and step[k] > 0 for k in ("step_us", "bare_rnea_us", "ratio")), step
        for mode in MODES:
            run = report["paper_run"][robot][mode]
            assert all(
                _number(run[k]) and run[k] > 0 for k in ("wall_s", "rtf", "reference_wall_s", "ratio_vs_reference")
            )
            for key in ("kernel_wall_s", "loop_s"):
                assert _number(run[key]) and run[key] > 0, (robot, mode, key)
            assert 0 <= run["python_around_share"] < 1
            assert _number(run["generated_wall_s"]) and run["generated_check"]["passed"], (robot, mode)
            assert _number(run["ratio_generated_vs_kernel"]) and run["ratio_generated_vs_kernel"] > 0
            if HAS_MUJOCO:
                assert _number(run["ratio_generated_vs_mujoco_c"]) and run["ratio_generated_vs_mujoco_c"] > 0
            for key in ("mujoco_wall_s", "ratio_vs_mujoco", "mujoco_c_wall_s", "ratio_vs_mujoco_c", "mujoco_c_cpu_s",
                        "mujoco_c_loose_cpu_s", "ratio_vs_mujoco_c_loose", "tight_over_loose"):  # fmt: skip
                assert (_number(run[key]) and run[key] > 0) if HAS_MUJOCO else run[key] is None, (robot, mode, key)
            assert 0 <= run["python_around_share_kernel"] < 1 and run["engine"] in ("kernel", "generated")
            assert all(_number(t) and t > 0 for t in run["cpu_s"].values()), run["cpu_s"]
        first = report["generated"][robot]
        assert all(_number(first[k]) and first[k] > 0 for k in ("generate_s", "generate_and_compile_s"))
        assert first["c_lines"] > 50 and first["library_kb"] > 0
    b = report["batch"]
    for key in ("cases", "python_cases_per_s", "kernel_1thread_cases_per_s", "kernel_2threads_cases_per_s"):
        assert _number(b[key]) and b[key] > 0, key
    for threads in ("kernel_1thread", "kernel_2threads"):
        assert all(_number(b[threads][k]) and b[threads][k] > 0 for k in ("wall_per_case_ms", "cpu_per_case_ms"))
    assert _number(b["cpu_scaling"]) and _number(b["free_cores"]) and isinstance(b["two_cores_free"], bool)
    w = report["whole_process"]
    for key in ("long_run_ratio", "long_run_1000s_rss_mb", "default_simulate_s", "default_simulate_vs_import_floor",
                "version_vs_import_numpy"):  # fmt: skip
        assert _number(w[key]) and w[key] > 0, key
    assert _number(b["case_duration_s"]) and _number(b["python_cases_timed"])
    for key in ("paper_run_rss_mb", "batch_rss_mb"):
        assert _number(report["memory"][key]) and report["memory"][key] > 0, key
    full = report["paper_run"]["two_link"]["sampled_full_plant"]
    assert _number(full["ratio_vs_plain"]) and full["ratio_vs_plain"] > 0
    assert _number(full["ratio_vs_plain_implicit"]) and full["ratio_vs_plain_implicit"] > 0
    assert set(full["engines"]) == {"full", "plain"}
    assert _number(report["bench_wall_s"]) and report["bench_wall_s"] > 0
    if HAS_MUJOCO:
        chain = report["chain"]
        for key in ("ratio_generated_vs_mujoco_c", "ratio_kernel_vs_mujoco_c", "mujoco_c_cpu_s", "generated_cpu_s"):
            assert _number(chain[key]) and chain[key] > 0, key
        assert chain["check"]["kernel"]["passed"] and chain["check"]["generated"]["passed"]
        anchor = report["sweep"]["mujoco_rollout"]
        assert _number(report["sweep"]["per_case_vs_mujoco_rollout"]) and anchor["check"]["passed"], anchor["check"]
        assert report["sweep"]["per_case_vs_mujoco_rollout"] == anchor["per_case_vs_mujoco_rollout"]
    machine = report["machine"]
    for key in ("cpu", "cores", "python", "pin", "numpy"):
        assert machine[key], key
    assert (machine["mujoco"] is not None) == HAS_MUJOCO


def test_quick_report_has_every_key(report):
    """The library's quick report has every key of the issue, with numbers (MuJoCo's too: it is installed)."""
    assert report["quick"] is True
    assert_complete(report)
    json.dumps(report)  # JSON-ready


def test_quick_report_has_the_sweep_keys(report):
    """`sweep.*`: per-case wall and CPU time of each executor, the ratios of the goals, the free cores."""
    sw = report["sweep"]
    for key in ("threads_1", "threads_2", "kernel_1", "simulate_kernel", "simulate_python", "dask_1", "dask_2"):
        assert _number(sw[key]["wall_ms_per_case"]) and sw[key]["wall_ms_per_case"] > 0, key
    for key in ("threads_2_vs_1", "threads_2_vs_simulate_kernel", "dask_2_vs_1", "dask_2_over_threads_2"):
        assert _number(sw["ratios"][key]) and sw["ratios"][key] > 0, key
    assert 0 <= sw["free_cores"] <= sw["machine"]["usable_cores"]
    assert sw["two_cores_free"] == (sw["free_cores"] >= 1.9)
    assert {g["figure"] for g in report["earlier_goals"]} >= {"sweep.ratios.threads_2_vs_1", "sweep.overhead_share"}
    assert {g["figure"] for g in report["goals"]} >= {"sweep.per_case_vs_mujoco_rollout", "sweep.memory.rss_mb"}


def test_plain_loop_and_mujoco_solve_the_same_problem(report):
    """The plain loop ends where ctc.simulate does (1e-9); MuJoCo from Python and both C loops (1e-6), both modes."""
    for robot in ROBOTS:
        for mode in MODES:
            run = report["paper_run"][robot][mode]
            assert run["reference_check"]["passed"], run["reference_check"]
            assert run["reference_check"]["max_abs_q_diff_rad"] <= 1e-9
            if HAS_MUJOCO:  # from Python, from C (tight and loose), and tight against loose
                for check in (
                    "mujoco_check",
                    "mujoco_c_check",
                    "mujoco_c_loose_check",
                    "mujoco_c_tight_vs_loose_check",
                ):
                    assert run[check]["passed"], (robot, mode, check, run[check])
                    assert run[check]["max_abs_q_diff_rad"] <= 1e-6


def test_batch_matches_single_runs(report):
    """The batch's cases equal single kernel runs and the Python engine's runs of the same cases."""
    check = report["batch"]["check"]
    assert check["passed"], check
    assert check["max_abs_q_end_diff_vs_python_rad"] <= 1e-9


def test_goals_are_reported_and_no_hostname(report):
    """Each goal of the issue (and of the rounds before) is listed with its figure; no host name in the report."""
    assert len(report["goals"]) == len(benchmark.GOALS) and len(report["earlier_goals"]) == len(benchmark.EARLIER_GOALS)
    assert all(_number(g["value"]) for g in report["goals"] + report["earlier_goals"])
    for g in report["goals"] + report["earlier_goals"]:  # judged (met or not), or not judged and saying why
        assert isinstance(g["met"], bool) or (g["judged"] is False and "not judged" in g["note"]), g
    host = socket.gethostname()
    if len(host) >= 4:
        assert host not in json.dumps(report)


def test_goals_table_of_issue_25():
    """The goals table holds the issue's eleven rows and the two memory goals that stay, each key once."""
    figures = [".".join(path) for path, *_ in benchmark.GOALS]
    assert len(figures) == len(set(figures)) == 13
    assert {
        "paper_run.two_link.sampled.ratio_vs_mujoco_c", "paper_run.panda7.continuous.ratio_vs_mujoco_c",
        "chain.ratio_generated_vs_mujoco_c", "sweep.per_case_vs_mujoco_rollout",
        "paper_run.two_link.sampled_full_plant.ratio_vs_plain", "whole_process.default_simulate_vs_import_floor",
        "whole_process.version_vs_import_numpy", "paper_run.two_link.sampled.python_around_share", "bench_wall_s",
        "sweep.memory.rss_mb",
    } <= set(figures)  # fmt: skip


def test_goal_verdicts_on_a_hand_made_report():
    """goals(): below its bound a goal is met, above it not, missing None; a 2-core goal on a busy machine n/a."""
    from ctc.bench.report import goals

    table = (
        (("a", "x"), "<=", 0.5, "x small"),
        (("a", "y"), "<=", 0.5, "y small"),
        (("a", "z"), ">=", 2.0, "z large"),
        (("missing",), "<=", 1.0, "missing"),
        (("batch", "threads_speedup"), ">=", 1.7, "two threads"),
    )
    report = {"a": {"x": 0.5, "y": 0.51, "z": 1.99}, "batch": {"threads_speedup": 1.9, "two_cores_free": False,
                                                               "free_cores": 1.2}}  # fmt: skip
    verdicts = {g["goal"]: g["met"] for g in goals(report, table)}
    assert verdicts == {"x small": True, "y small": False, "z large": False, "missing": None, "two threads": None}
    note = goals(report, table)[-1]["note"]
    assert "not judged" in note and "1.20 were free" in note
    report["batch"]["two_cores_free"] = True
    assert goals(report, table)[-1]["met"] is True


def test_table_says_which_goals_fall_short(report):
    """The printed table shows every goal's key and verdict, and names exactly the goals not met."""
    text = benchmark.format_table(report)
    for g in report["goals"]:
        line = next(row for row in text.splitlines() if g["figure"] in row and g["goal"] in row)
        assert line.rstrip().endswith({True: "met", False: "NOT met", None: "n/a"}[g["met"]]) or "(" in line
    short = next(row for row in text.splitlines() if "short of the goal:" in row).split(":", 1)[1].strip()
    assert short.split(", ") == [g["figure"] for g in report["goals"] if g["met"] is False] or short == "none"


@pytest.mark.parametrize("name", ["two_link", "panda"])
def test_mujoco_model_has_pinocchios_dynamics(name, rng):
    """The MJCF written from the pin.Model has the same inverse and forward dynamics (1e-9) at random states."""
    import mujoco  # in the test extra

    robot = load_robot(name, lock=["panda_finger_joint1", "panda_finger_joint2"] if name == "panda" else [])
    model = benchmark.mujoco_model(robot)
    assert (model.nq, model.nv) == (robot.nq, robot.nv)
    assert np.allclose(model.opt.gravity, robot.model.gravity.linear, atol=0)
    data, pdata = mujoco.MjData(model), robot.data()
    for _ in range(50):
        q, v, a = rng.uniform(-2, 2, robot.nv), rng.uniform(-2, 2, robot.nv), rng.uniform(-5, 5, robot.nv)
        data.qpos[:], data.qvel[:], data.qacc[:] = q, v, a
        mujoco.mj_inverse(model, data)
        tau = pin.rnea(robot.model, pdata, q, v, a)
        assert np.max(np.abs(data.qfrc_inverse - tau)) <= 1e-9
        data.qfrc_applied[:] = tau
        mujoco.mj_forward(model, data)
        assert np.max(np.abs(data.qacc - a)) <= 1e-9


@pytest.mark.slow
def test_cli_bench_quick_prints_json_and_writes_the_report(tmp_path, capsys):
    """`ctc bench --quick --json --out F`: --json prints the report as JSON (as every --json), --out writes it."""
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--quiet", "--json", "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)  # nothing but the JSON on stdout
    report = json.loads(out.read_text())
    assert_complete(report)
    assert printed.pop("warnings") == [] and printed.keys() == report.keys()


@pytest.mark.slow
def test_script_quick_writes_the_json(tmp_path):
    """`python scripts/benchmark.py --quick --out F` prints the table and writes a complete report."""
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "benchmark.py"), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "paper run" in proc.stdout and "controller step" in proc.stdout and "goals:" in proc.stdout
    assert_complete(json.loads(out.read_text()))
