"""Record files in Parquet (the default), CSV and npz; every reader reads all three; decimated records keep figures."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ctc import simulation
from ctc.assembly import desired_grid, initial_state, steps_for
from ctc.cli import main
from ctc.engines import kernel, python_loop
from ctc.engines.contract import LoopInput
from ctc.identification.data import read_data
from ctc.record.files import RECORD_FILES, RECORD_FORMATS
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
