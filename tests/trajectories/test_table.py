"""Motion tables (issue 22): columns matched to joints, and bad tables refused in one line naming file, column or row.

Every refusal goes through ``ctc simulate --trajectory FILE`` (exit 2, one error line, no traceback) and names the
file and what in it is wrong.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from trajectories.motions import motion_csv, rest_to_rest, smooth_motion, write_csv

import ctc
from ctc.cli import main
from ctc.exceptions import InvalidData
from ctc.trajectories import read_trajectory

T = np.round(np.arange(0.0, 1.0 + 0.005, 0.01), 12)


def refused(capsys, *argv: str) -> str:
    """``ctc simulate ARGV`` refused: exit 2, one error line (warnings aside), no traceback; the line."""
    code = main(["simulate", "--no-figures", "--quiet", *argv])
    _, err = capsys.readouterr()
    assert code == 2, err
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if not ln.startswith("ctc simulate: warning: ")]
    assert len(lines) == 1 and lines[0].startswith("ctc simulate: error: "), err
    return lines[0]


def run_args(tmp_path: Path, table: Path, duration: float = 1.0) -> list[str]:
    return ["--trajectory", str(table), "--duration", str(duration), "--out", str(tmp_path / "out")]


def test_a_table_named_as_ctc_records_runs_from_the_command_line(tmp_path, capsys):
    """``--trajectory motion.csv`` with t [s] and q_<joint> [rad] columns runs and its record follows the table."""
    table = motion_csv(tmp_path / "motion.csv", T, smooth_motion(T))
    code = main(["simulate", "--no-figures", "--quiet", "--record", "npz", *run_args(tmp_path, table)])
    assert code == 0, capsys.readouterr().err
    record = ctc.load_run(tmp_path / "out").result
    np.testing.assert_allclose(record.q_des[::10], smooth_motion(record.t[::10]), atol=1e-10)


@pytest.mark.parametrize(
    "names", [("joint1", "joint2"), ("q_joint1", "q_joint2"), ("joint2 [rad]", "q_joint1 [rad]")], ids=str
)
def test_bare_names_prefixed_names_and_any_order(tmp_path, two_link, names):
    """Columns name joints bare or as q_<joint>, with or without units, in any order: each lands on its joint."""
    q = smooth_motion(T)
    values = q if names[0] != "joint2 [rad]" else q[:, ::-1]
    traj = read_trajectory(str(motion_csv(tmp_path / "m.csv", T, values, names=names)), two_link)
    np.testing.assert_allclose(traj.sample(T).q, q, atol=1e-12)


def test_parquet_tables_read_as_csv_ones(tmp_path, two_link):
    """A Parquet table with the same columns gives the same motion as the CSV."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    q = smooth_motion(T)
    pq.write_table(pa.table({"t": T, "q_joint1 [rad]": q[:, 0], "q_joint2 [rad]": q[:, 1]}), tmp_path / "m.parquet")
    a = read_trajectory(str(tmp_path / "m.parquet"), two_link).sample(np.linspace(0, 1, 301))
    b = read_trajectory(str(motion_csv(tmp_path / "m.csv", T, q)), two_link).sample(np.linspace(0, 1, 301))
    np.testing.assert_array_equal(a.q, b.q)


def _bad_table(tmp_path: Path, change: str) -> Path:
    """A two-link table broken in one way."""
    q = smooth_motion(T).copy()
    t = T.copy()
    header = ["t [s]", "q_joint1 [rad]", "q_joint2 [rad]"]
    if change == "non-monotonic":
        t[41], t[42] = t[42], t[41]
    elif change == "non-finite time":
        t[17] = np.nan
    elif change == "non-finite value":
        q[23, 1] = np.inf
    elif change == "unknown joint":
        header[2] = "q_elbow [rad]"
    elif change == "missing joint":
        return write_csv(tmp_path / "bad.csv", header[:2], [t, q[:, 0]])
    elif change == "wrong unit":
        header[1] = "q_joint1 [deg]"
    return write_csv(tmp_path / "bad.csv", header, [t, q[:, 0], q[:, 1]])


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ("non-monotonic", ["'t [s]'", "increase strictly", "row 43", "t = 0.41 s", "row 42", "t = 0.42 s"]),
        ("non-finite time", ["row 18", "'t [s]'", "finite", "nan"]),
        ("non-finite value", ["row 24", "t = 0.23 s", "'q_joint2 [rad]'", "finite", "inf"]),
        ("unknown joint", ["'q_elbow [rad]'", "names no joint", "joint1, joint2"]),
        ("missing joint", ["no position column", "'joint2'", "q_joint2"]),
        ("wrong unit", ["'q_joint1 [deg]'", "[rad]", "[deg]"]),
    ],
)
def test_bad_tables_are_refused_naming_file_column_or_row(tmp_path, capsys, change, words):
    """Non-monotonic or non-finite times, non-finite values, unknown or missing joints, wrong units: one line each."""
    table = _bad_table(tmp_path, change)
    line = refused(capsys, *run_args(tmp_path, table))
    assert str(table) in line
    for w in words:
        assert w in line, line


def test_a_table_shorter_than_the_run_is_refused(tmp_path, capsys):
    """A table that ends at 1 s while moving, run for 2 s: one line naming the file, its end and the run's."""
    table = motion_csv(tmp_path / "short.csv", T, smooth_motion(T))
    line = refused(capsys, *run_args(tmp_path, table, duration=2.0))
    assert str(table) in line and "shorter than the run" in line and "t = 1 s" in line and "t = 2 s" in line


def test_a_table_that_ends_at_rest_is_held_with_one_warning(tmp_path, capsys):
    """A table at rest at its end, run past it: the run completes and says once that the motion holds its end."""
    table = motion_csv(tmp_path / "rest.csv", T, rest_to_rest(T))
    assert main(["simulate", "--no-figures", *run_args(tmp_path, table, duration=1.5)]) == 0
    err = capsys.readouterr().err
    held = [ln for ln in err.splitlines() if "holds the first or last position at rest" in ln]
    assert len(held) == 1 and held[0].startswith("ctc simulate: warning: ") and str(table) in held[0]


def test_cells_that_are_not_numbers_are_named_by_line(tmp_path, capsys):
    """A cell that is not a number: the line and the column named."""
    table = motion_csv(tmp_path / "m.csv", T, smooth_motion(T))
    lines = table.read_text().splitlines()
    lines[5] = lines[5].split(",")[0] + ",0.1,abc"
    table.write_text("\n".join(lines) + "\n")
    line = refused(capsys, *run_args(tmp_path, table))
    assert str(table) in line and "line 6" in line and "'q_joint2 [rad]'" in line and "'abc'" in line


def test_partial_velocity_columns_and_accelerations_without_velocities(tmp_path, two_link):
    """v_ for some joints only, or a_ without v_, are refused by column."""
    q = smooth_motion(T)
    partial = write_csv(tmp_path / "p.csv", ["t", "joint1", "joint2", "v_joint1"], [T, q[:, 0], q[:, 1], q[:, 0]])
    with pytest.raises(InvalidData, match=r"'v_joint2' is missing") as err:
        read_trajectory(str(partial), two_link)
    assert err.value.path == str(partial) and err.value.joint == "joint2"
    cols = [T, q[:, 0], q[:, 1], q[:, 0], q[:, 1]]
    no_v = write_csv(tmp_path / "a.csv", ["t", "joint1", "joint2", "a_joint1", "a_joint2"], cols)
    with pytest.raises(InvalidData, match="need velocities"):
        read_trajectory(str(no_v), two_link)


def test_a_saved_spec_refuses_a_table_whose_contents_changed(tmp_path, capsys):
    """The run spec saves the table's path and SHA-256: once the table changes, its config.toml is refused by file."""
    table = motion_csv(tmp_path / "m.csv", T, smooth_motion(T))
    assert main(["simulate", "--no-figures", "--quiet", *run_args(tmp_path, table)]) == 0
    capsys.readouterr()
    config = tmp_path / "out" / "config.toml"
    saved = ctc.RunSpec.load(config).trajectory
    assert saved is not None and saved.to_dict()["file"] == str(table)
    import hashlib

    assert saved.to_dict()["sha256"] == hashlib.sha256(table.read_bytes()).hexdigest()
    motion_csv(table, T, 1.01 * smooth_motion(T))
    line = refused(capsys, "--config", str(config), "--out", str(tmp_path / "again"))
    assert str(table) in line and "contents changed" in line


def test_other_suffixes_are_refused(tmp_path, capsys):
    """--trajectory of a file that is neither TOML nor a table is refused naming the flag."""
    other = tmp_path / "motion.xlsx"
    other.write_text("x")
    line = refused(capsys, *run_args(tmp_path, other))
    assert "--trajectory" in line and ".toml" in line and ".csv" in line
