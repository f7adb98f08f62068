"""Record files in Parquet (the default), CSV and npz; every reader reads all three; decimated records keep figures."""

from __future__ import annotations

import os
import threading
import tracemalloc
import zipfile
from dataclasses import replace
from pathlib import Path

import hostile_records as hostile
import numpy as np
import pytest

import ctc.budget
from ctc import simulation
from ctc.assembly import desired_grid, initial_state, steps_for
from ctc.cli import main
from ctc.engines import kernel, python_loop
from ctc.engines.contract import LoopInput
from ctc.exceptions import CtcError
from ctc.identification.data import read_data
from ctc.record.files import RECORD_FILES, RECORD_FORMATS, read_record_file
from ctc.record.result import SimulationResult
from ctc.runs.saved import load_run
from ctc.simulation import simulate

FIELDS = ("t", "q", "v", "q_des", "v_des", "a_des", "tau", "e", "e_dot", "a")


@pytest.fixture(scope="module")
def run(two_link) -> SimulationResult:
    """0.3 s of the paper run, sampled at 1 ms, off the trajectory, with a torque limit (``tau_cmd`` recorded)."""
    from ctc.plant.plant import build_plant

    plant = build_plant(two_link, torque_limit=[5.0, 5.0])
    return simulate(plant, duration=0.3, control_period=1e-3, initial_error=0.05)


def same(a: SimulationResult, b: SimulationResult, fields=FIELDS) -> None:
    for name in fields:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.mark.parametrize("fmt", RECORD_FORMATS)
def test_every_format_reads_back_bit_for_bit(run, tmp_path, fmt):
    """save(path) by suffix, then load(path) and load(folder): the same arrays, names, units and optional fields."""
    assert run.tau_cmd is not None
    path = run.save(tmp_path / RECORD_FILES[fmt])
    for back in (SimulationResult.load(path), SimulationResult.load(tmp_path)):
        same(run, back, (*FIELDS, "tau_cmd"))
        assert back.q_names == run.q_names and back.columns() == run.columns()


def test_pandas_sees_the_record_with_the_csv_column_names(run, tmp_path):
    """record.parquet opened by Arrow's reader (pandas, MATLAB): the CSV's columns, names and units included."""
    pq = pytest.importorskip("pyarrow.parquet")
    path = run.save(tmp_path / "record.parquet")
    arrow = pq.read_table(path)
    assert arrow.column_names == run.columns()
    assert np.array_equal(arrow.column("q_joint2 [rad]").to_numpy(), run.q[:, 1])


@pytest.mark.parametrize("fmt", RECORD_FORMATS)
def test_cli_writes_the_format_asked_and_every_reader_reads_it(tmp_path, capsys, fmt, two_link):
    """`ctc simulate --record FMT` writes record.FMT alone; load_run (ctc view) and ctc identify read it."""
    out = tmp_path / fmt
    argv = ["simulate", "--out", str(out), "--duration", "0.2", "--quiet", "--no-figures", "--record", fmt]
    assert main(argv) == 0
    records = sorted(p.name for p in out.glob("record.*"))
    assert records == [RECORD_FILES[fmt]]
    saved = load_run(out)
    assert len(saved.result.t) == 201 and saved.result.a is not None
    data = read_data(out, two_link)  # the identification reader: the plant's accelerations, no filtering
    assert np.array_equal(data.tau, saved.result.tau) and data.derivatives == "recorded"
    capsys.readouterr()


@pytest.mark.parametrize("engine", ["kernel", "python"])
@pytest.mark.parametrize("period", [None, 1e-3], ids=["continuous", "sampled"])
def test_record_every_keeps_every_nth_row_and_the_full_figures(two_link, engine, period):
    """record_every=7: the full run's rows 0, 7, 14 ... exactly; the summary's figures the full run's, bit for bit."""
    kwargs = {"duration": 0.5, "control_period": period, "initial_error": 0.02, "engine": engine}
    full = simulate(two_link, **kwargs)
    sparse = simulate(two_link, record_every=7, **kwargs)
    assert len(sparse.t) == 500 // 7 + 1 and sparse.info.record_every == 7
    for name in FIELDS:
        assert np.array_equal(getattr(full, name)[::7], getattr(sparse, name)), name
    assert sparse.steps == full.steps == 500
    for figure in ("max_abs_error", "rms_error", "max_abs_torque"):
        assert np.array_equal(getattr(full, figure)(), getattr(sparse, figure)()), figure
    assert sparse.info.limits == full.info.limits
    assert np.array_equal(full.max_abs_error(), np.max(np.abs(full.e), axis=0))  # stats = the rows' figure


def test_both_engines_give_the_same_statistics(two_link):
    """The kernel's and the Python loop's statistics over every step agree (≤ 1e-12)."""
    kwargs = {"duration": 0.4, "initial_error": 0.05, "record_every": 5}
    runs = [simulate(two_link, engine=engine, **kwargs) for engine in ("kernel", "python")]
    a, b = (r.stats for r in runs)
    assert a is not None and b is not None and a.steps == b.steps == 401
    for name in ("v_max", "tau_max", "e_max", "e_ssq", "q_min", "q_max"):
        assert np.max(np.abs(getattr(a, name) - getattr(b, name))) <= 1e-12, name


def test_rms_of_errors_near_the_float_limit_does_not_overflow():
    """The scaled sum of squares (nrm2's update): errors of 1e300 give an RMS of 1e300, not inf."""
    from ctc.engines.contract import LoopStats

    stats = LoopStats.start(1, 1)
    for x in (1e300, -1e300, 1e300):
        stats.add(np.zeros(1), np.zeros(1), np.zeros(1), np.array([x]))
    stats = replace(stats, steps=3)
    assert stats.rms_error()[0] == pytest.approx(1e300)


@pytest.mark.parametrize("run_loop", [kernel.run_loop, python_loop.run_loop], ids=["kernel", "python"])
def test_sampled_control_on_the_steps_alone_equals_the_half_step_grid(two_link, run_loop):
    """Sampled control reads the desired motion at the steps only: a grid of those rows gives the same record."""
    n = steps_for(0.2, 1e-3)
    trajectory = simulation.default_trajectory(two_link)
    half, steps = (desired_grid(two_link, trajectory, 1e-3, n, half_steps=h) for h in (True, False))
    assert len(half.t) == 2 * n + 1 and len(steps.t) == n + 1
    q0, v0 = initial_state(two_link, half, initial_error=0.05)
    ctrl = simulation.default_controller(two_link)
    outs = [run_loop(LoopInput(two_link.model, ctrl, g, q0, v0, 1e-3, n, hold=2)) for g in (half, steps)]
    for name in ("q", "v", "tau", "e", "e_dot"):
        assert np.array_equal(getattr(outs[0], name), getattr(outs[1], name)), name


# ------------------------------------------------------------ hostile npz records (hardening round three, item 7)


@pytest.fixture(scope="module")
def npz_members(run, tmp_path_factory) -> dict[str, bytes]:
    """The members of the module's run saved as record.npz (301 rows, two joints)."""
    return hostile.npz_members(run.save(tmp_path_factory.mktemp("npz") / "record.npz"))


def text_npy(values) -> bytes:
    return hostile.npy_of(np.array(values, dtype=str))


#: Members that replace a valid record's, and what the one-line error says.
LYING_MEMBERS = {
    "745 GiB claimed": (
        {"t": hostile.npy((10**11,), data=bytes(80))},
        "member t.npy: its header claims shape (100000000000,) of float64 (745 GiB), more than the 80 bytes it holds",
    ),
    "a shape its bytes do not fill": (
        {"q": hostile.npy((301, 2), data=bytes(8))},
        "member q.npy: its header claims shape (301, 2) of float64 (4.7 KiB), more than the 8 bytes it holds",
    ),
    "a string of 10^8 characters": (
        {"q_names": hostile.npy((2,), descr="<U100000000", data=bytes(8))},
        "member q_names.npy: its header claims shape (2,) of <U100000000 (763 MiB), more than the 8 bytes",
    ),
    "objects": ({"tau": hostile.npy((3,), descr="|O")}, "member tau.npy: expected numbers or text, got dtype object"),
    "a negative dimension": ({"e": hostile.npy((-3, 2))}, "member e.npy: a negative dimension in shape (-3, 2)"),
    "q of another length": (
        {"q": hostile.npy_of(np.zeros((3, 2)))},
        "member q.npy: expected shape (301, 2) of numbers, got (3, 2) of float64",
    ),
    "names of one 0-d string": (
        {"q_names": hostile.npy_of(np.array("joint1"))},
        "member q_names.npy: expected shape (1,) of text, got () of <U6",
    ),
    "names as numbers": ({"v_names": hostile.npy_of(np.zeros(2))}, "member v_names.npy: expected shape (2,) of text"),
    "no tau": ({"tau": None}, "not a ctc record (no member tau.npy)"),
    "npy version 9.9": ({"v": b"\x93NUMPY\x09\x09" + bytes(20)}, "member v.npy: .npy version 9.9 is not read here"),
}


@pytest.mark.parametrize(("replaced", "needle"), LYING_MEMBERS.values(), ids=LYING_MEMBERS)
def test_an_npz_whose_headers_lie_is_refused_in_one_line(tmp_path, npz_members, replaced, needle):
    """Headers read first: a shape beyond the member's bytes, objects, other shapes: one CtcError naming the member."""
    members = {k: v for k, v in {**npz_members, **replaced}.items() if v is not None}
    path = hostile.npz(tmp_path / "record.npz", members)
    with pytest.raises(CtcError) as info:
        read_record_file(path)
    assert str(info.value).startswith(f"{path}: ") and needle in str(info.value)
    assert "\n" not in str(info.value)


def test_an_npz_zip_bomb_is_refused_from_its_header_before_decompressing(tmp_path, npz_members, monkeypatch):
    """16 MiB of zeros deflated to ~16 KiB (t.npy), budget 4 MiB: refused naming the member, < 1 MiB allocated."""
    monkeypatch.setattr(ctc.budget, "memory_budget", lambda: 4 * 2**20)
    bomb = hostile.npy((2**21,), data=bytes(2**24))
    path = hostile.npz(tmp_path / "record.npz", {**npz_members, "t": bomb}, deflate=True)
    with zipfile.ZipFile(path) as zf:
        assert zf.getinfo("t.npy").compress_size < 2**24 // 500  # a ratio of 500 or more
    tracemalloc.start()
    try:
        with pytest.raises(CtcError, match=r"member t\.npy claims shape \(2097152,\)\), more than the memory budget"):
            read_record_file(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2**20


def test_a_deflated_npz_record_reads_back_bit_for_bit(tmp_path, run):
    """A record whose members are deflated (as numpy.savez_compressed writes them) reads back bit for bit."""
    members = hostile.npz_members(run.save(tmp_path / "record.npz"))
    (tmp_path / "deflated").mkdir()
    back = SimulationResult.load(hostile.npz(tmp_path / "deflated" / "record.npz", members, deflate=True))
    same(run, back, (*FIELDS, "tau_cmd"))


@pytest.mark.parametrize("fmt", RECORD_FORMATS)
def test_a_record_that_is_a_fifo_is_refused_at_once(tmp_path, fmt):
    """A FIFO named record.FMT (a writer holding it open): "not a regular file" at once, never a read that waits."""
    path = tmp_path / RECORD_FILES[fmt]
    os.mkfifo(path)
    writer = os.open(path, os.O_RDWR | os.O_NONBLOCK)  # Linux opens a FIFO read-write at once; closing it ends any read
    outcome: list[BaseException] = []

    def read() -> None:
        try:
            read_record_file(path)
        except Exception as err:
            outcome.append(err)

    thread = threading.Thread(target=read, daemon=True)
    try:
        thread.start()
        thread.join(timeout=10)
        assert not thread.is_alive(), "the reader waits on the FIFO"
    finally:
        os.close(writer)
        thread.join(timeout=10)
    assert len(outcome) == 1 and isinstance(outcome[0], CtcError), outcome
    assert str(outcome[0]) == f"{path}: not a regular file"


def test_a_record_that_does_not_fit_after_all_is_one_line(run, tmp_path, monkeypatch):
    """Within the budget but the allocation fails (a loaded machine): a CtcError naming the file, no MemoryError."""
    path = run.save(tmp_path / "record.parquet")

    def no_memory(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(np, "empty", no_memory)
    with pytest.raises(CtcError, match=f"{path}: the record does not fit in this machine's memory"):
        read_record_file(path)


# ------------------------------------------------------------ the CLI on hostile records (items 6, 7)


@pytest.fixture
def run_folder(tmp_path) -> Path:
    out = tmp_path / "run"
    assert main(["simulate", "--duration", "0.05", "--out", str(out), "--quiet", "--no-figures"]) == 0
    return out


def lying_parquet() -> bytes:
    """A footer claiming 10^12 rows of one column over a page of ten doubles."""
    page = hostile.page(np.arange(10.0))
    group = hostile.row_group([hostile.chunk(4, len(page), 10**12)], 10**12)
    return hostile.parquet_file(page, hostile.footer(hostile.schema(["t [s]"]), 10**12, [group]))


def test_view_and_identify_of_a_hostile_record_print_one_line_and_exit_2(run_folder, tmp_path, capsys):
    """`ctc view RUN` and `ctc identify RUN` over a lying record.parquet or record.npz: exit 2, one line naming it."""
    members = hostile.npz_members(SimulationResult.load(run_folder).save(tmp_path / "record.npz"))
    record = run_folder / "record.parquet"
    record.write_bytes(lying_parquet())
    capsys.readouterr()
    commands = [
        ["view", str(run_folder), "--html", str(tmp_path / "anim.html"), "--quiet"],
        ["identify", str(run_folder), "--out", str(tmp_path / "id"), "--no-figures", "--quiet"],
    ]
    for argv in commands:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err and str(record) in err, err
        assert "the footer's 1000000000000 rows of 1 column are 7.28 TiB of doubles" in err
    record.unlink()
    hostile.npz(run_folder / "record.npz", {**members, "t": hostile.npy((10**11,), data=bytes(80))})
    for argv in commands:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err and str(run_folder / "record.npz") in err, err
        assert "member t.npy: its header claims shape (100000000000,) of float64 (745 GiB)" in err
