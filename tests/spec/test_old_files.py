"""Files that ctc wrote and accepted before the run spec still load and give the same runs.

The fixtures (``tests/fixtures/before_run_spec``, see its README) were written by the version with
``RunConfig``: run folders of two-link and Panda runs on both engines, continuous and sampled, a full plant
with sensor noise and delay, every trajectory kind and controller kind, the flags alone; two sweeps.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import ctc
from ctc.runs.run import build_run

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "before_run_spec"
RUNS = sorted(p for p in (FIXTURES / "runs").iterdir() if p.is_dir())
ARRAYS = ("t", "q", "v", "q_des", "v_des", "a_des", "tau", "e", "e_dot", "a")
#: Another machine's libm may round sin/cos differently in the last bit: the records agree to 1e-12 of their scale
#: (on the machine that wrote them, np.array_equal).
TOL = 1e-12


def assert_same(got: np.ndarray, ref: np.ndarray, name: str) -> None:
    assert got.shape == ref.shape, name
    scale = max(1.0, float(np.max(np.abs(ref)))) if ref.size else 1.0
    assert float(np.max(np.abs(got - ref), initial=0.0)) <= TOL * scale, name


def test_the_fixtures_cover_the_before_after_set():
    """Both robots, both engines, both control modes, every controller kind, a full plant, flags and two sweeps."""
    names = [p.name for p in RUNS]
    assert len(names) == 18 and "flags" in names
    specs = [ctc.RunSpec.load(p / "config.toml") for p in RUNS]
    assert {s.robot.source for s in specs} == {"two_link", "panda"}
    assert {s.simulation.engine for s in specs} >= {"python", "kernel"}
    assert {s.simulation.control_period is None for s in specs} == {True, False}
    assert {s.controller.kind for s in specs} == {"ctc", "feedforward", "pd", "pd_gravity", "adaptive"}
    assert {s.trajectory.kind for s in specs if s.trajectory is not None} >= {
        "quintic", "trapezoid", "sinusoid", "waypoints", "fourier",
    }  # fmt: skip
    full = [s for s in specs if s.plant.disturbance and s.sensor.position_noise and s.controller.delay_periods]
    assert full, "a full plant with sensor noise and delay"


@pytest.mark.parametrize("folder", RUNS, ids=[p.name for p in RUNS])
def test_a_config_toml_written_before_runs_the_same(folder):
    """The run folder's config.toml of the old version loads as a RunSpec and its run equals the old record."""
    spec = ctc.RunSpec.load(folder / "config.toml")
    result = ctc.run(spec)
    ref = np.load(folder / "record.npz")
    assert list(result.q_names) == ref["q_names"].tolist() and list(result.v_names) == ref["v_names"].tolist()
    for name in ARRAYS:
        assert_same(getattr(result, name), ref[name], name)


INPUTS = sorted((FIXTURES / "inputs").glob("*.toml"))
#: Hand-written waypoints without velocities: kind "waypoints" now defaults to the C² spline (issue 22), so these
#: name the old default, "quintic_pieces" (a config.toml ctc wrote holds the velocities: it keeps its meaning).
OLD_WAYPOINTS_DEFAULT = {"16_waypoints_step"}


@pytest.mark.parametrize("path", INPUTS, ids=[p.stem for p in INPUTS])
def test_a_config_the_old_version_accepted_resolves_to_the_run_it_wrote(path):
    """A hand-written config of the old version loads and resolves to the very spec of the folder it made."""
    written = FIXTURES / "runs" / path.stem / "config.toml"
    given = ctc.RunSpec.load(path).with_values({"simulation.duration": 0.2})  # the fixtures ran 0.2 s
    if path.stem in OLD_WAYPOINTS_DEFAULT:
        given = given.with_values({"trajectory.interpolation": "quintic_pieces"})
    assert build_run(given).resolved_spec() == build_run(ctc.RunSpec.load(written)).resolved_spec()


def table_without_times(path: Path):
    table = pq.read_table(path) if not hasattr(path, "column_names") else path
    return table.drop_columns(["wall_time_s"])


#: Columns of the results table added since the old version (issue 24: the sampled loop's verdict per case;
#: issue 25: the engine of each case).
ADDED = ["stable_predicted", "engine"]


@pytest.mark.parametrize("name", ["sweep", "sweep_random"])
def test_a_sweep_spec_of_the_old_version_gives_the_same_table(name):
    """The old sweep spec loads and its cases give the old results table (wall times aside)."""
    result = ctc.sweep(FIXTURES / "sweeps" / f"{name}.toml", workers=1, progress=False)
    old = table_without_times(FIXTURES / "sweeps" / name / "results.parquet")
    new = result.table.drop_columns(["wall_time_s"])
    assert [c for c in new.column_names if c not in ADDED] == old.column_names and new.num_rows == old.num_rows > 0
    columns = old.column_names
    if result.spec.base.simulation.control_period is not None:  # sampled: no error bound is reported any more
        assert set(new.column("error_bound_rad").to_pylist()) == {None}
        columns = [c for c in columns if c != "error_bound_rad"]
    for column in columns:
        a, b = old.column(column).to_pylist(), new.column(column).to_pylist()
        if isinstance(a[0], float):
            np.testing.assert_allclose(np.array(b, dtype=float), np.array(a, dtype=float), rtol=TOL, atol=TOL)
        elif any(isinstance(x, list) for x in a):  # per joint: "auto" may take a cached generated library (~1e-15)
            assert [x is None for x in a] == [x is None for x in b], column
            for x, y in zip(a, b, strict=True):
                if x is not None:
                    np.testing.assert_allclose(np.array(y, dtype=float), np.array(x, dtype=float), rtol=TOL, atol=TOL)
        else:
            assert a == b, column


def test_a_sweep_folder_of_the_old_version_resumes_as_the_same_spec(tmp_path):
    """An old sweep's folder is taken as the same spec (not refused as another) and its done cases are not re-run."""
    folder = tmp_path / "sweep"
    shutil.copytree(FIXTURES / "sweeps" / "sweep", folder)
    parts = sorted(p.name for p in (folder / "parts").iterdir())
    result = ctc.sweep(FIXTURES / "sweeps" / "sweep.toml", out=folder, workers=1, progress=False, figures=False)
    assert sorted(p.name for p in (folder / "parts").iterdir()) == parts  # nothing ran again
    old = table_without_times(FIXTURES / "sweeps" / "sweep" / "results.parquet")
    assert set(result.table.column("stable_predicted").to_pylist()) == {None}  # a column the old version had not
    assert result.table.drop_columns(["wall_time_s", *ADDED]).equals(old)
