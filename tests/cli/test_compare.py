"""`ctc compare RUN_A RUN_B ...`: saved run folders overlaid as they are, without running anything."""

from __future__ import annotations

import json

import pytest
from strategies import chain_urdf

from ctc.cli import main


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """The paper's run under continuous and under sampled control (1 ms), saved by `ctc simulate`."""
    root = tmp_path_factory.mktemp("runs")
    for name, extra in (("continuous", []), ("sampled", ["--control-period", "0.001"])):
        assert main(["simulate", "--duration", "1", "--out", str(root / name), "--quiet", "--no-figures", *extra]) == 0
    return root


def test_saved_runs_are_overlaid_with_their_own_figures(two_runs, tmp_path, capsys):
    """Rows named by folder carry each run's max |e| as its summary.json has it; the two overlay figures are written."""
    out = tmp_path / "cmp"
    capsys.readouterr()
    assert main(["compare", str(two_runs / "continuous"), str(two_runs / "sampled"), "--out", str(out)]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].split()[0] == "run" and [line.split()[0] for line in table[1:3]] == ["continuous", "sampled"]
    doc = json.loads((out / "compare.json").read_text())
    assert doc["runs"] == ["continuous", "sampled"]
    for row in doc["rows"]:
        saved = json.loads((two_runs / row["run"] / "summary.json").read_text())
        assert row["max_abs_error"] == saved["max_abs_error"] and row["status"] == "completed"
    assert max(doc["rows"][1]["max_abs_error"]) > 1e3 * max(doc["rows"][0]["max_abs_error"])  # sampled: 1e-3
    assert (out / "compare_errors.png").stat().st_size > 1000 and (out / "compare_torques.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--kp", "30"], "saved runs are compared as they are: leave out --kp"),
        (["--controllers", "pd"], "leave out --controllers"),
    ],
)
def test_run_flags_beside_saved_runs_are_refused(two_runs, tmp_path, capsys, extra, words):
    """Flags that set up a run make no sense beside saved runs: one line naming them, exit 2."""
    argv = ["compare", str(two_runs / "continuous"), str(two_runs / "sampled"), "--out", str(tmp_path / "c"), *extra]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1 and not (tmp_path / "c").exists()


def test_bad_run_folders_are_named(two_runs, tmp_path, capsys):
    """One folder, a missing one, the same twice, or runs of another robot's joints: one line naming it, exit 2."""
    other = tmp_path / "chain"
    urdf = tmp_path / "chain3.urdf"
    urdf.write_text(chain_urdf(3))
    assert main(["simulate", "--robot", str(urdf), "--duration", "0.1", "--out", str(other), "--quiet",
                 "--no-figures"]) == 0  # fmt: skip
    a = str(two_runs / "continuous")
    cases = [
        ([a], "expected two run folders or more, got 1"),
        ([a, str(tmp_path / "ghost")], f"{tmp_path / 'ghost'}: no such run folder"),
        ([a, a], "a run folder is named twice"),
        ([a, str(other)], "chain: joints ['joint1', 'joint2', 'joint3'] are not those of continuous"),
    ]
    for runs, words in cases:
        capsys.readouterr()
        assert main(["compare", *runs, "--out", str(tmp_path / "c")]) == 2, runs
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1, err
