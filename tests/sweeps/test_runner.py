"""Sweeps end to end: rows equal replayed runs, independence of batches and executors, folders, the CLI."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

import ctc.sweeps.runner as runner  # noqa: E402
from ctc.cli import main  # noqa: E402
from ctc.exceptions import InvalidConfig, OutputDirError  # noqa: E402
from ctc.sweeps import replay, sweep  # noqa: E402
from ctc.sweeps.metrics import JOINT_METRICS  # noqa: E402
from ctc.sweeps.progress import SweepProgress  # noqa: E402

PAYLOAD = {"payload": {"link": "link2", "mass": 0.0}}
METRICS = ("status", "steps", "peak_abs_error", *JOINT_METRICS)

#: Specs that cover the plant's, the sensor's and the controller's terms, 4-8 cases of 0.2 s each.
SPECS = {
    "gains x payload": {"duration": 0.2, "plant": PAYLOAD,
                        "sweep": {"controller.kp": [10, 160], "plant.payload.mass": [0.0, 0.8]}},
    "sampled, delayed, noisy": {
        "duration": 0.2, "control_period": 0.002, "delay_periods": 1,
        "sensor": {"position_noise": 1e-4},
        "plant": {"disturbance": {"kind": "noise", "std": 0.2, "bandwidth_hz": 20.0}},
        "sweep": {"controller.kd": [8.0, 12.6], "plant.coulomb": [0.0, 0.3]},
    },
    "torque limit, lag": {"duration": 0.2, "plant": {"torque_limit": [3.0, 3.0], "actuator_time_constant": 0.005},
                          "sweep": {"controller.kp": [40, 400]}},
    "random perturbation": {"duration": 0.2,
                            "sweep": {"kind": "random", "n": 4, "seed": 5,
                                      "plant.perturb.percent": {"uniform": [0.0, 20.0]},
                                      "controller.wn": {"loguniform": [3.0, 12.0]}},
                            "zeta": 1.0},
}  # fmt: skip


def drop_wall(table):
    return table.drop_columns(["wall_time_s"])


@pytest.mark.parametrize("name", sorted(SPECS))
def test_every_row_equals_its_replayed_run_bit_for_bit(name):
    """Each row's figures equal those of the case run alone by build_run + Run.simulate (exactly, 0 tolerance)."""
    result = sweep(SPECS[name], workers=2)
    assert result.table.num_rows == result.spec.n
    for row in result.table.to_pylist():
        again = replay(result.spec, row["id"])
        assert {k: row[k] for k in METRICS[1:]} == again.metrics, row["id"]
        assert row["status"] == ("completed" if again.diverged is None else "diverged")


def test_a_diverging_case_is_recorded_with_when_and_what():
    """K_p = 1e7 diverges: status diverged, its time and message; its replay diverges with the same figures."""
    result = sweep({"duration": 0.2, "sweep": {"controller.kp": [40, 1e7]}})
    row = next(r for r in result.table.to_pylist() if r["controller.kp"] == 1e7)
    assert row["status"] == "diverged" and 0 < row["diverged_at_s"] < 0.2 and "rad/s" in row["message"]
    again = replay(result.spec, row["id"])
    assert again.diverged is not None and again.metrics["peak_abs_error"] == row["peak_abs_error"]
    assert result.summary["counts"] == {"completed": 1, "diverged": 1, "failed": 0}


def test_a_case_refused_at_run_time_fails_alone_with_its_message():
    """Control periods drawn between the step's multiples fail each with the simulator's message; the others run."""
    result = sweep({"duration": 0.2, "sweep": {"kind": "random", "n": 6, "seed": 1,
                                               "control_period": {"uniform": [0.001, 0.002]}}})  # fmt: skip
    rows = result.table.to_pylist()
    assert {r["status"] for r in rows} == {"failed"}  # inner values are no multiple of dt = 1 ms
    assert all("whole multiple of the step" in r["message"] and r["peak_abs_error"] is None for r in rows)


def test_results_do_not_depend_on_chunks_or_executor():
    """Chunks of 1 and of all cases, threads and processes: the same table bit for bit (wall time aside)."""
    spec = SPECS["gains x payload"]
    one = sweep(spec, chunk_size=1, workers=1)
    whole = sweep(spec, chunk_size=100, workers=2)
    procs = sweep(spec, executor="processes", workers=2)
    assert drop_wall(one.table).equals(drop_wall(whole.table))
    assert drop_wall(one.table).equals(drop_wall(procs.table))
    assert one.table.column("id").to_pylist() == sorted(one.table.column("id").to_pylist())


def test_the_folder_holds_results_summary_and_a_heat_map(tmp_path):
    """A two-axis grid writes results.parquet (axis columns named as the keys), summary.json and heatmap.png."""
    result = sweep(SPECS["gains x payload"], out=tmp_path / "s")
    table = pq.read_table(tmp_path / "s" / "results.parquet")
    assert drop_wall(table).equals(drop_wall(result.table))
    columns = {"id", "controller.kp", "plant.payload.mass", "status", "max_abs_error", "wall_time_s"}
    assert columns <= set(table.schema.names)
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert summary["counts"]["completed"] == 4 and summary["best"]["id"] in table.column("id").to_pylist()
    assert (tmp_path / "s" / "heatmap.png").stat().st_size > 1000


def test_a_random_sweep_draws_a_cdf_and_scatter_plots(tmp_path):
    """Random designs get cdf.png and scatter.png instead of a heat map."""
    sweep(SPECS["random perturbation"], out=tmp_path / "r")
    assert {p.name for p in (tmp_path / "r").glob("*.png")} == {"cdf.png", "scatter.png"}


def test_a_resumed_sweep_skips_finished_chunks_and_ends_with_the_same_table(tmp_path, monkeypatch):
    """Parts removed (chunks lost to a kill) are run again; the others are kept, untouched; the table is the same."""
    monkeypatch.setattr(runner, "PART_ROWS", 1)  # a part per chunk
    spec = SPECS["gains x payload"]
    full = sweep(spec, out=tmp_path / "s", chunk_size=1)
    parts = sorted((tmp_path / "s" / "parts").glob("part-*.arrow"))
    kept = {p: p.stat().st_mtime_ns for p in parts[:2]}
    for p in parts[2:]:
        p.unlink()
    (tmp_path / "s" / "results.parquet").unlink()
    again = sweep(spec, out=tmp_path / "s", chunk_size=1)
    assert again.summary["cases_resumed"] == 2 and again.summary["cases_run"] == 2
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())
    assert drop_wall(full.table).equals(drop_wall(again.table))


def test_a_changed_spec_is_refused_naming_the_keys_unless_forced(tmp_path):
    """Another spec in a started folder: OutputDirError naming the changed keys; force starts it anew."""
    sweep(SPECS["gains x payload"], out=tmp_path / "s", figures=False)
    changed = {**SPECS["gains x payload"], "duration": 0.4}
    with pytest.raises(OutputDirError, match=r"base\.simulation\.duration"):
        sweep(changed, out=tmp_path / "s", figures=False)
    again = sweep(changed, out=tmp_path / "s", figures=False, force=True)
    assert again.summary["cases_resumed"] == 0 and again.table.column("steps").to_pylist() == [400] * 4


def test_a_bad_axis_value_is_refused_before_anything_runs(tmp_path, capsys):
    """A negative gain: exit 2 naming the axis and the value, no folder made."""
    spec = tmp_path / "bad.toml"
    spec.write_text('[sweep]\n"controller.kp" = [10, -20]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert '[sweep] "controller.kp" = -20' in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    with pytest.raises(InvalidConfig, match="link9"):
        sweep({"sweep": {"plant.payload.link": ["link2", "link9"], "plant.payload.mass": [0.5]}})


def test_cli_sweep_then_replay_writes_a_run_folder_with_the_rows_figures(tmp_path, capsys):
    """`ctc sweep` writes the folder; `--replay ID` writes a run folder whose summary.json has the row's figures."""
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'duration = 0.2\n[plant]\npayload = { link = "link2", mass = 0.0 }\n'
        '[sweep]\n"controller.kp" = [10, 40]\n"plant.payload.mass" = [0.0, 0.5]\n'
    )
    assert main(["sweep", str(spec), "--out", str(tmp_path / "s"), "--no-figures"]) == 0
    assert "4 cases: 4 completed" in capsys.readouterr().out
    row = pq.read_table(tmp_path / "s" / "results.parquet").to_pylist()[3]
    assert main(["sweep", str(spec), "--replay", row["id"][:8], "--out", str(tmp_path / "run"), "--no-figures"]) == 0
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["max_abs_error"] == row["max_abs_error"] and saved["max_abs_torque"] == row["max_abs_torque"]
    assert (tmp_path / "run" / "config.toml").is_file() and (tmp_path / "run" / "record.parquet").is_file()


def test_progress_without_a_terminal_is_one_line_per_tenth():
    """Off a terminal the progress is a line at each 10 % (10 lines for 20 cases one by one), none when quiet."""
    stream = io.StringIO()
    bar = SweepProgress(20, stream=stream)
    for k in range(20):
        bar.update(1, int(k == 3))
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10 and lines[-1].startswith("ctc sweep: 20/20 cases (100 %)") and "1 diverged" in lines[-1]
    quiet = io.StringIO()
    silent = SweepProgress(20, enabled=False, stream=quiet)
    silent.update(20, 0)
    assert quiet.getvalue() == ""


def test_the_result_answers_rows_best_and_pandas():
    """SweepResult.row(id), .best (by the stated criterion), .to_pandas() with one row per case."""
    result = sweep(SPECS["gains x payload"])
    best = result.best
    assert best is not None and best["criterion"] == "peak_abs_error"
    assert best["value"] == min(r["peak_abs_error"] for r in result.table.to_pylist())
    assert result.row(best["id"])["index"] == best["index"]
    frame = result.to_pandas()
    assert len(frame) == 4 and list(frame["id"]) == result.table.column("id").to_pylist()


def test_the_base_file_is_read_relative_to_the_spec(tmp_path):
    """A `base = "run.toml"` is the file beside the spec; its values hold where the spec gives none."""
    (tmp_path / "run.toml").write_text("[simulation]\nduration = 0.3\n[controller]\nkd = 9.0\n")
    (tmp_path / "spec.toml").write_text('base = "run.toml"\n[sweep]\n"controller.kp" = [10, 20]\n')
    result = sweep(Path(tmp_path / "spec.toml"))
    assert result.spec.base.controller.kd == 9.0 and result.table.column("steps").to_pylist() == [300, 300]
