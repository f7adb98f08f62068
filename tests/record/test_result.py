"""The record file (record.csv): an RFC 4180 header read back by its names, whatever the joints are called."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ctc.record.files
import ctc.record.layout
from ctc.exceptions import CtcError
from ctc.record.result import SimulationResult

#: Joint names that broke the old header: a comma, a quote, line breaks, the prefixes and units of other columns.
HOSTILE = ["desk_joint", "a,b", 'say "hi"', "two\nlines", "cr\rlf\r\n", "q_des_x", "v_des", "x [rad]", " ", "ünï ∂"]


def record(q_names: list[str], v_names: list[str], rows: int, seed: int = 0) -> SimulationResult:
    """A record of random numbers with these names (nq, nv from the names)."""
    rng = np.random.default_rng(seed)
    nq, nv = len(q_names), len(v_names)
    arrays = {"t": np.sort(rng.uniform(0, 10, rows))}
    for name, dim, _ in ctc.record.layout.FIELDS:
        arrays[name] = rng.normal(size=(rows, nq if dim == "q" else nv)) * 10.0 ** rng.integers(-300, 300)
    return SimulationResult(**arrays, q_names=q_names, v_names=v_names)


def round_trip(tmp_path, rec: SimulationResult) -> SimulationResult:
    path = tmp_path / "record.csv"
    path.write_text(rec.to_csv_text(), encoding="utf-8", newline="")
    return SimulationResult.from_csv(path)


def assert_same(a: SimulationResult, b: SimulationResult) -> None:
    assert (a.q_names, a.v_names) == (b.q_names, b.v_names)
    for name in ("t", *(f[0] for f in ctc.record.layout.FIELDS)):
        assert getattr(a, name).shape == getattr(b, name).shape, name
        assert np.array_equal(getattr(a, name), getattr(b, name)), name  # %.17g: exact


def test_hostile_joint_names_round_trip(tmp_path):
    """Names with commas, quotes, line breaks, 'des' prefixes or units read back exactly, with every number."""
    rec = record(HOSTILE, HOSTILE, rows=7)
    assert_same(round_trip(tmp_path, rec), rec)


def test_the_header_is_one_rfc_4180_record(tmp_path):
    """The csv module reads the header as exactly the column names, the quoted ones included."""
    rec = record(["a,b", 'say "hi"'], ["a,b", 'say "hi"'], rows=1)
    text = rec.to_csv_text()
    assert text.startswith('t [s],"q_a,b [rad]","q_say ""hi"" [rad]",')
    assert next(csv.reader(io.StringIO(text, newline=""))) == rec.columns()


def test_plain_names_keep_the_plain_header():
    """Names needing no quotes give the header as before: names with units joined by commas."""
    from ctc.record.layout import record_columns

    text = record(["joint1", "joint2"], ["joint1", "joint2"], rows=1).to_csv_text()
    assert text.splitlines()[0] == ",".join(record_columns(["joint1", "joint2"], ["joint1", "joint2"]))
    assert '"' not in text


def test_continuous_joints_with_more_positions_than_velocities(tmp_path):
    """A record with nq != nv (cos, sin entries) reads back with both name lists."""
    rec = record(["des[0]", "des[1]", "b"], ["des", "b"], rows=3)
    assert_same(round_trip(tmp_path, rec), rec)


def test_a_record_without_rows_reads_back_empty(tmp_path):
    """A run stopped before its first row: the header alone reads back as zero rows."""
    rec = record(["j"], ["j"], rows=0)
    back = round_trip(tmp_path, rec)
    assert back.t.shape == (0,) and back.q.shape == (0, 1) and back.e_dot.shape == (0, 1)


def test_long_records_are_written_in_chunks(monkeypatch):
    """Rows are formatted a chunk at a time; the text is the same as in one piece."""
    rec = record(["j1", "j2"], ["j1", "j2"], rows=25)
    whole = rec.to_csv_text()
    monkeypatch.setattr(ctc.record.files, "CSV_CHUNK_ROWS", 4)
    assert rec.to_csv_text() == whole and len(whole.splitlines()) == 26


@pytest.mark.parametrize(
    ("header", "needle"),
    [
        (["time", "q_a [rad]"], "'t [s]'"),
        (["t [s]", "v_a [rad/s]"], "no ctc record"),
        (["t [s]", "q_a [rad]", "v_a [rad/s]", "q_des_a [rad]", "v_des_a [rad/s]", "a_des_a [rad/s^2]",
          "tau_a [N m]", "e_a [rad]", "e_dot_b [rad/s]"], "column 9 is 'e_dot_b [rad/s]', expected 'e_dot_a [rad/s]'"),
        ([], "'t [s]'"),
    ],
)  # fmt: skip
def test_a_header_that_no_record_has_is_refused_naming_the_column(header, needle):
    """A header that record_columns cannot make is refused, naming what differs."""
    from ctc.record.layout import names_from_header

    with pytest.raises(ValueError) as info:
        names_from_header(header)
    assert needle in str(info.value)


def test_from_csv_names_the_file_of_a_foreign_table(tmp_path):
    """A CSV that is not a ctc record: CtcError naming the file."""
    path = tmp_path / "other.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(CtcError, match=r"other\.csv: not a readable ctc record"):
        SimulationResult.from_csv(path)


_NAME = st.text(st.characters(blacklist_categories=["Cs"], blacklist_characters="\0"), min_size=1, max_size=12)


@settings(max_examples=50, deadline=None)
@given(names=st.lists(_NAME, min_size=1, max_size=4, unique=True), rows=st.integers(0, 3))
def test_any_names_round_trip(tmp_path_factory, names, rows):
    """Any distinct non-empty names (any characters but NUL) read back exactly."""
    rec = record(names, names, rows=rows)
    assert_same(round_trip(tmp_path_factory.mktemp("rec"), rec), rec)
