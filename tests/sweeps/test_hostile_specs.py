"""Hostile sweep specs (issue 21, items 9, 14, 15): refused before anything runs, one line, exit 2, bounded.

Every spec is written by the test into its tmp folder and goes through ``ctc sweep`` (``ctc.cli.main``,
or a child process where the failure today is a hang or a ``MemoryError``): exit 2, one error line
naming the axis (or the setting), no traceback, no output folder made.
"""

from __future__ import annotations

import json
import os
import resource
import select
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from processes import wait_until_ended

pytest.importorskip("pyarrow")

from ctc.cli import main
from ctc.exceptions import InvalidConfig
from ctc.sweeps import CaseSet, spec_from_dict
from ctc.sweeps.axes import axis_from_value

BIG = "1" + "0" * 399  # a 400-digit integer, as TOML reads it: a Python int


def refused(capsys, tmp_path: Path, spec: str, *flags: str) -> str:
    """``ctc sweep SPEC --out tmp/out``: exit 2 and the one error line (no traceback); no folder made."""
    path = tmp_path / "spec.toml"
    path.write_text(spec)
    code = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-figures", *flags])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "out").exists()
    return err


def child_ctc(argv: list[str], cwd: Path, timeout: float, **kwargs) -> subprocess.CompletedProcess:
    """``ctc ARGV`` in a child process (its own session), killed at ``timeout`` s: the bound on a hang."""
    return subprocess.run(
        [sys.executable, "-m", "ctc.cli", *argv], cwd=cwd, capture_output=True, text=True, timeout=timeout, **kwargs
    )


# ------------------------------------------------------------ item 9: values that are not numbers of a case


@pytest.mark.parametrize(
    ("axis", "named"),
    [
        ('"plant.coulomb" = { uniform = [-1.7e308, 1.7e308] }', "plant.coulomb"),
        ('"controller.wn" = { loguniform = [5e-324, 1e308] }', "controller.wn"),
    ],
)
def test_bounds_whose_draws_overflow_are_refused_before_a_case_is_made(capsys, tmp_path, axis, named):
    """Finite bounds whose draws are infinite (hi - lo or hi / lo overflows): exit 2 naming the axis."""
    err = refused(capsys, tmp_path, f'duration = 0.05\n[sweep]\nkind = "random"\nn = 3\n{axis}\n')
    assert f'"{named}"' in err and "overflows" in err


def test_a_draw_beyond_the_float_range_is_refused_naming_its_case():
    """A log-uniform draw at u just below 1 of [1.2e308, max float] is inf: refused, naming case 1 and its value."""
    axis = axis_from_value("controller.kp", {"loguniform": [1.2e308, 1.7976931348623157e308]}, "random")
    axis.check_draws(axis.draws(np.array([0.5])))  # inside the range: no error
    with pytest.raises(InvalidConfig, match=r"draws inf for case 1 \(1 of 2 cases\)"):
        axis.check_draws(axis.draws(np.array([0.5, 1 - 2.0**-53])))


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
@pytest.mark.parametrize("design", ["grid", "random"])
def test_nan_and_inf_in_a_list_are_refused_at_the_axis(capsys, tmp_path, value, design):
    """nan/inf in a grid or a choice list: refused at the axis (a case's JSON form has no nan) naming it."""
    n = "" if design == "grid" else "n = 4\n"
    err = refused(capsys, tmp_path, f'[sweep]\nkind = "{design}"\n{n}"controller.kp" = [10.0, {value}]\n')
    assert '"controller.kp"' in err and "not a finite number" in err


@pytest.mark.parametrize(
    ("spec", "named"),
    [  # a seed column the pyarrow table cannot hold (today: a traceback after every case ran, the rows lost)
        (f'duration = 0.05\n[sensor]\nposition_noise = 1e-4\n[sweep]\n"sensor.seed" = [1, {BIG}]\n', "sensor.seed"),
        (  # a delay the kernel cannot convert (today: OverflowError in the kernel's call)
            f'duration = 0.05\ncontrol_period = 0.002\n[sweep]\n"controller.delay_periods" = [0, {BIG}]\n',
            "controller.delay_periods",
        ),
        (f'[sweep]\nkind = "random"\nn = 2\n"controller.delay_periods" = {{ integers = [0, {BIG}] }}\n', "delay"),
        (f'[sweep]\nkind = "random"\nn = 2\n"plant.coulomb" = {{ uniform = [0, {BIG}] }}\n', "plant.coulomb"),
    ],
)
def test_integers_outside_int64_are_refused_at_the_axis(capsys, tmp_path, spec, named):
    """A 400-digit whole number in a grid, an integers or a uniform bound: exit 2 naming the axis and int64."""
    err = refused(capsys, tmp_path, spec)
    assert named in err and "400 digits, outside int64" in err


def test_a_refused_value_under_a_key_with_a_newline_is_named_on_one_line():
    """The fuzzer's find: a newline key holding 2**63 in a list; the key is shown escaped, the error one line."""
    with pytest.raises(InvalidConfig) as err:
        spec_from_dict({"sweep": {"kind": "random", "n": 1, "controller.kp": [{"\n": 2**63}]}})
    assert "\n" not in str(err.value) and "outside int64 (at '\\n')" in str(err.value)


def test_the_base_values_of_every_case_are_checked_for_int64():
    """A setting of the base (not an axis) beyond int64 is refused naming its key."""
    with pytest.raises(InvalidConfig, match=r"sensor\.seed.*outside int64"):
        spec_from_dict({"sensor": {"position_noise": 1e-4, "seed": int(BIG)}, "sweep": {"controller.kp": [10]}})


def test_trajectories_are_checked_for_every_case_not_only_the_first(capsys, tmp_path):
    """q_end = 1e80 and v_max = 1e-30 are each fine with the other's first value; together they take 1e110 s."""
    spec = (
        'duration = 0.05\n[trajectory]\nkind = "trapezoid"\nq_start = 0.0\nq_end = 1.0\nv_max = 1.0\na_max = 1.0\n'
        '[sweep]\n"trajectory.q_end" = [1.0, 1e80]\n"trajectory.v_max" = [1.0, 1e-30]\n'
    )
    err = refused(capsys, tmp_path, spec)
    assert '"trajectory.q_end" = 1e+80, "trajectory.v_max" = 1e-30' in err and "motion time of 1e+110 s" in err


def test_a_trajectory_constructor_error_at_one_value_is_named(capsys, tmp_path):
    """A trapezoid's q_end = 1e308 overflows inside its constructor: one line naming the axis and value."""
    spec = (
        'duration = 0.05\n[trajectory]\nkind = "trapezoid"\nq_start = 0.0\nq_end = 1.0\nv_max = 1.0\na_max = 1.0\n'
        '[sweep]\n"trajectory.q_end" = [1.0, 1e308]\n'
    )
    assert '"trajectory.q_end" = 1e+308' in refused(capsys, tmp_path, spec)


# ------------------------------------------------------------ item 14: a replay of a case the sweep has not


@pytest.mark.parametrize("ref", ["999", "2"])
def test_replay_of_an_index_beyond_the_cases_is_refused(capsys, tmp_path, ref):
    """`--replay 999` (and 2) on a 2-case sweep: exit 2, "no case has the index", nothing written."""
    err = refused(capsys, tmp_path, 'duration = 0.05\n[sweep]\n"controller.kp" = [10, 20]\n', "--replay", ref)
    assert f"no case has the index {ref}: the sweep has 2 cases, 0 to 1" in err


# ------------------------------------------------------------ item 15: sizes beyond memory, and streaming

#: 10⁷ cases of a Latin hypercube over 8 axes (their points alone are 640 MB; the results ~8 GB).
LHS_1E7 = """\
duration = 0.05
[sweep]
kind = "lhs"
n = 10000000
"controller.kp" = { uniform = [10.0, 100.0] }
"controller.kd" = { uniform = [5.0, 20.0] }
"plant.coulomb" = { uniform = [0.0, 1.0] }
"plant.viscous" = { uniform = [0.0, 1.0] }
"plant.torque_limit" = { uniform = [10.0, 100.0] }
"sensor.encoder_resolution" = { uniform = [1e-5, 1e-3] }
"sensor.position_noise" = { uniform = [0.0, 1e-3] }
"plant.actuator_time_constant" = { uniform = [0.0, 0.01] }
"""


def _address_space(limit: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return apply


@pytest.mark.slow
def test_an_lhs_of_1e7_cases_beyond_the_memory_is_refused_with_the_numbers(tmp_path):
    """Under a 3 GiB address space, LHS n = 10⁷ over 8 axes: exit 2 in bounded time, the GiB needed and the budget."""
    (tmp_path / "lhs.toml").write_text(LHS_1E7)
    argv = ["sweep", "lhs.toml", "--out", "out", "--quiet", "--no-figures"]
    done = child_ctc(argv, tmp_path, timeout=120, preexec_fn=_address_space(3 * 2**30))
    assert done.returncode == 2, done.stderr[-3000:]
    assert "Traceback" not in done.stderr and len(done.stderr.splitlines()) == 1, done.stderr[-3000:]
    assert "10000000 cases of 8 axes (lhs) need about" in done.stderr and "GiB" in done.stderr
    assert "memory budget" in done.stderr and "run at most" in done.stderr
    assert not (tmp_path / "out").exists()


def test_the_size_check_names_need_budget_and_the_cases_that_fit():
    """check_sweep_size on a 1 GiB budget: refused with the estimate, the budget, its source and a count that fits."""
    from ctc.sweeps.memory import Budget, check_sweep_size

    def spec(n: int):
        return spec_from_dict({"sweep": {"kind": "random", "n": n, "controller.kp": {"uniform": [1.0, 2.0]}}})

    small = Budget(2**30, "a test's")
    check_sweep_size(spec(5_000_000), nv=2, budget=Budget(64 * 2**30, "a test's"))  # fits in 64 GiB
    with pytest.raises(InvalidConfig, match=r"5000000 cases of 1 axes \(random\) need about .* GiB") as err:
        check_sweep_size(spec(5_000_000), nv=2, budget=small)
    assert "memory budget of 1 GiB (a test's)" in str(err.value)
    fit = int(str(err.value).split("run at most ")[1].split()[0])
    check_sweep_size(spec(fit), nv=2, budget=small)
    with pytest.raises(InvalidConfig):
        check_sweep_size(spec(fit + 1), nv=2, budget=small)


#: 10⁷ cases of a grid: 7 axes of 10 values.
GRID_1E7 = "duration = 0.01\n[sweep]\n" + "".join(
    f'"{key}" = [{", ".join(str(v) for v in values)}]\n'
    for key, values in {
        "controller.kp": range(10, 110, 10),
        "controller.kd": [4.0 + k for k in range(10)],
        "plant.coulomb": [0.01 * k for k in range(10)],
        "plant.viscous": [0.01 * k for k in range(10)],
        "sensor.position_noise": [1e-5 * k for k in range(10)],
        "plant.torque_limit": [50.0 + k for k in range(10)],
        "plant.actuator_time_constant": [1e-3 * k for k in range(10)],
    }.items()
)

# The child holds after its first part (prints FIRST and blocks on stdin); the budget is made large so
# that only the streaming is tested, whatever this machine's memory (the child is stopped at the first part).
_STREAM_CHILD = """
import sys
import ctc.budget
ctc.budget.memory_budget = lambda: 2**40
from ctc.sweeps.folder import SweepFolder
write_part = SweepFolder.write_part
def held(self, table):
    path = write_part(self, table)
    sys.stdout.write("FIRST %d\\n" % table.num_rows)
    sys.stdout.flush()
    sys.stdin.read()
    return path
SweepFolder.write_part = held
from ctc.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _rss_bytes(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmRSS:"))


@pytest.mark.slow
def test_a_grid_of_1e7_cases_writes_its_first_part_in_bounded_memory(tmp_path):
    """A 10⁷-case grid streams: its first part is on disk while the process is under 1 GiB.

    (The 10⁷ cases built first need several GiB and, before, wrote nothing in 120 s.) 600 s only guards against a
    hang: alone the part is there within a few seconds.
    """
    (tmp_path / "grid.toml").write_text(GRID_1E7)
    argv = ["sweep", "grid.toml", "--out", "out", "--quiet", "--no-figures", "--workers", "1"]
    proc = subprocess.Popen(
        [sys.executable, "-c", _STREAM_CHILD, *argv], cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        ready, _, _ = select.select([proc.stdout], [], [], 600.0)  # woken by the child's line (or its end)
        line = proc.stdout.readline().decode() if ready else ""
        assert line.startswith("FIRST "), f"no part within 600 s: {line!r}"
        assert list((tmp_path / "out" / "parts").glob("part-*.arrow"))
        assert _rss_bytes(proc.pid) < 2**30
    finally:
        proc.send_signal(signal.SIGKILL)
        assert wait_until_ended([proc.pid], timeout=60) == []
        proc.communicate()
    assert proc.returncode == -signal.SIGKILL and os.path.isdir(tmp_path / "out")


# ------------------------------------------------------------ a fuzzer of sweep specs

#: Values of any kind a TOML document holds, the hostile ones often: huge and tiny numbers, nan, inf,
#: whole numbers beyond int64, dates, nested lists and tables.
_SCALARS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1.7e308, -1.7e308, 5e-324, 1e308, 2.0**63, 0.0, 1.0]),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([2**63, -(2**63) - 1, int(BIG), 0, 1, 40]),
    st.booleans(),
    st.text(max_size=8),
    st.dates(),
)
_PLAUSIBLE = st.sampled_from([0.0, 0.3, 1.0, 10.0, 40.0, 1, 2, 3, 1e-3, 1e300, 1e-300])
_VALUES = st.one_of(
    _PLAUSIBLE,
    st.recursive(
        _SCALARS,
        lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=2),
        max_leaves=6,
    ),
)
_KEYS = st.sampled_from(["controller.kp", "controller.kd", "plant.coulomb", "sensor.seed", "controller.delay_periods",
                         "plant.payload.mass", "trajectory.amplitude"])  # fmt: skip
_DISTRIBUTIONS = st.sampled_from(["uniform", "loguniform", "integers", "choice"])


def sorted_if_numbers(pair: list) -> list:
    """Bounds in order when both are plain numbers (so that more draws reach the distributions)."""
    plain = all(isinstance(x, int | float) and not isinstance(x, bool) and x == x for x in pair)
    return sorted(pair) if plain else pair


@st.composite
def _sweep_tables(draw) -> dict:
    design = draw(st.sampled_from(["grid", "random", "lhs"]))
    table: dict = {"kind": design}
    if design != "grid":
        table["n"] = draw(st.integers(min_value=1, max_value=6))
    for key in draw(st.lists(_KEYS, min_size=1, max_size=2, unique=True)):
        if design == "grid" or draw(st.booleans()):
            table[key] = draw(st.lists(_VALUES, min_size=1, max_size=3))
        else:
            bounds = st.lists(st.one_of(_PLAUSIBLE, _SCALARS), min_size=2, max_size=2).map(sorted_if_numbers)
            table[key] = {draw(_DISTRIBUTIONS): draw(bounds | st.lists(_VALUES, min_size=1, max_size=3))}
    return table


@settings(max_examples=int(os.environ.get("CTC_FUZZ_EXAMPLES", "60")), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(table=_sweep_tables())
def test_fuzzed_specs_are_refused_in_one_error_or_give_cases_with_a_json_form_and_a_row(table):
    """Any spec: InvalidConfig, or cases whose overrides have a JSON form and whose rows make the results table."""
    from ctc.memo import canonical_json
    from ctc.sweeps.metrics import failed_row
    from ctc.sweeps.table import rows_to_table

    base = {"plant": {"payload": {"link": "link2", "mass": 0.1}}, "sensor": {"position_noise": 1e-4},
            "trajectory": {"kind": "sinusoid", "amplitude": 0.5, "frequency_hz": 0.5}}  # fmt: skip
    try:
        spec = spec_from_dict({**base, "sweep": table})
        cases = list(CaseSet(spec))
    except InvalidConfig as err:
        assert "\n" not in str(err)
        event("refused")
        return
    event("accepted")
    for case in cases:
        json.loads(canonical_json(case.overrides))
    rows = [{"id": c.id, "index": c.index, "seed": c.seed, "values": c.values, "status": "failed", "message": "x",
             "diverged_at_s": None, **failed_row(), "wall_time_s": None} for c in cases]  # fmt: skip
    assert rows_to_table(spec, rows).num_rows == len(cases)


def test_a_case_made_alone_equals_the_case_made_in_a_block():
    """Case i by index, in a block of the stream and in the walk of all ids: the same id and values (log-uniform)."""
    spec = spec_from_dict(
        {"sweep": {"kind": "lhs", "n": 3000, "seed": 4, "controller.wn": {"loguniform": [1e-3, 1e5]},
                   "plant.coulomb": {"uniform": [0.0, 1.0]}}}
    )  # fmt: skip
    cases = CaseSet(spec)
    chosen = [0, 1, 1234, 2999]
    alone, block = [cases[i] for i in chosen], cases.cases_at(chosen)
    assert alone == block and [c.id for c in alone] == [cases.ids[i] for i in chosen]
