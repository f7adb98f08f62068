"""Fuzzing the ``ctc`` command (hardening issue, item 10): config files and command lines at random.

Whatever the input, ``ctc`` ends with exit 0, 1, 2 or 130 and never a traceback; a run folder it
writes holds a readable record and a strict-JSON summary. Config files get random values of any
TOML type at every key, nested lists and tables, and unknown keys; command lines get random
values for every flag (numbers, garbage, hostile paths).

Runs are kept short by a small memory budget (:mod:`ctc.budget`): a random duration or step
that asks for more than about 7 000 steps is refused up front, as a huge one is in real use.

Record files (hardening round three, items 6-7) get damaged bytes, random Thrift footers and
lying ``.npy`` headers: the readers return a record or raise one ``CtcError`` of one line, within
the same 2 MiB budget (a claim beyond it is refused before it is allocated).

CI replays the same examples (the "ci" profile of conftest.py, derandomized). For more examples
locally: ``CTC_FUZZ_EXAMPLES=2000 python -m pytest tests/cli/test_fuzz.py``.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import itertools
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import hostile_records as hostile
import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

import ctc.budget
from ctc.cli import main
from ctc.exceptions import CtcError
from ctc.record.files import read_record_file
from ctc.record.result import SimulationResult
from ctc.runs.folder import MANIFEST, read_manifest
from ctc.runs.saved import load_run

EXAMPLES = int(os.environ.get("CTC_FUZZ_EXAMPLES", "30"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.data_too_large],
)
#: Exit codes ctc may end with: ok, failed run, bad input, interrupted.
EXITS = {0, 1, 2, 130}


@pytest.fixture(autouse=True)
def small_budget(monkeypatch):
    """A 2 MiB memory budget: at most ~7 500 steps of the two-link arm, so any random run is short."""
    monkeypatch.setattr(ctc.budget, "memory_budget", lambda: 2 * 2**20)


def run_ctc(capsys, argv: list[str]) -> tuple[int, str, str]:
    """``ctc ARGV`` in this process: (exit code, stdout, stderr); argparse's exit counts as the code."""
    try:
        code = main(argv)
    except SystemExit as exit_:
        code = exit_.code if isinstance(exit_.code, int) else 2
    out, err = capsys.readouterr()
    return code, out, err


def check_outcome(code: int, err: str, out_dir: Path | None = None) -> None:
    """The contract: a known exit code, no traceback; a written run folder reads back."""
    assert code in EXITS, err
    assert "Traceback" not in err, err
    event(f"exit {code}")
    if out_dir is not None and code in (0, 1) and (out_dir / "summary.json").exists():

        def refuse(constant: str):
            raise ValueError(f"summary.json is not strict JSON: {constant}")

        json.loads((out_dir / "summary.json").read_text(), parse_constant=refuse)
        load_run(out_dir)


# ------------------------------------------------------------ config files


_FLOATS = st.floats(allow_nan=True, allow_infinity=True)
_SCALARS = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    _FLOATS,
    st.text(max_size=6),
    st.datetimes(min_value=dt.datetime(1, 1, 1), max_value=dt.datetime(9999, 1, 1)),
    st.dates(),
)
#: Any TOML value: scalars, lists (mixed types) and tables, nested twice at most.
ANY_VALUE = st.recursive(
    _SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text("abkqz_", min_size=1, max_size=4), inner, max_size=3)
    ),
    max_leaves=6,
)
_SMALL = st.sampled_from([0.001, 0.002, 0.005, 0.01, 0.02, 1.0, 0.0, -0.01])
#: Values near the valid ones for each key, so that many configs get to simulate.
NEAR_VALID = {
    "robot": {
        "source": st.sampled_from(["two_link", "two_link", "nope", "", "/", "robots/two_link.urdf"]),
        "gravity": st.sampled_from([9.8, 0.0, -9.81, 1e200, 1e-300]),
        "lock": st.sampled_from([[], ["joint1"], ["joint1", "joint2"], ["nope"], [""]]),
        "package_dirs": st.sampled_from([[], ["."], ["/nonexistent"]]),
    },
    "controller": {
        "kind": st.sampled_from(["ctc", "pd", "pd_gravity", "lqr"]),
        "kp": st.one_of(st.sampled_from([40.0, 1e6, 0.0, -1.0]), st.lists(_SMALL, min_size=1, max_size=3)),
        "kd": st.one_of(st.sampled_from([12.6, 1e-9, 1e300]), st.lists(_SMALL, min_size=1, max_size=3)),
        "wn": st.sampled_from([6.3, 0.0, 1e200, [6.0, 7.0]]),
        "zeta": st.sampled_from([1.0, 0.0, 0.7, [1.0, 1.0]]),
    },
    "trajectory": {
        "kind": st.sampled_from(["paper", "quintic", "sinusoid", "trapezoid", "waypoints", "spline"]),
        "q_start": st.sampled_from([0.0, [0.0, 0.1], 4.0]),
        "q_end": st.sampled_from([1.0, [1.0, -1.0], 1e308]),
        "duration": st.sampled_from([0.01, 0.5, -1.0]),
        "amplitude": st.sampled_from([0.5, [0.5, 0.2]]),
        "frequency_hz": st.sampled_from([1.0, 1e9]),
        "times": st.sampled_from([[0.0, 0.01], [0.0, 0.0]]),
        "positions": st.sampled_from([[[0.0, 0.0], [0.1, 0.1]], [0.0]]),
    },
    "simulation": {
        "duration": _SMALL,
        "dt": st.sampled_from([0.001, 0.0005, 1e-300, 0.003]),
        "control_period": st.sampled_from([0.001, 0.002, 0.0015]),
        "initial_error": st.sampled_from([0.0, 0.1, 1e300]),
        "allow_limits": st.booleans(),
        "engine": st.sampled_from(["auto", "python", "kernel", "gpu"]),
        "q0": st.sampled_from([[0.0, 0.0], [0.0], [1e308, 0.0]]),
        "v0": st.sampled_from([[0.0, 0.0], [1e3, 0.0]]),
    },
}


@st.composite
def config_documents(draw) -> dict:
    """A TOML document: each known key absent, near-valid or of a random type; sometimes unknown keys."""
    doc: dict = {}
    for section, keys in NEAR_VALID.items():
        if draw(st.integers(0, 5)) == 0:
            continue
        table: dict = {}
        for key, near in keys.items():
            choice = draw(st.integers(0, 9))
            if choice < 5:
                continue
            table[key] = draw(near if choice < 8 else ANY_VALUE)
        if draw(st.integers(0, 9)) == 0:
            table[draw(st.text("xyz_", min_size=1, max_size=3))] = draw(ANY_VALUE)
        doc[section] = table if draw(st.integers(0, 19)) else draw(_SCALARS)
    if draw(st.integers(0, 19)) == 0:
        doc["extra"] = draw(ANY_VALUE)
    return doc


@FUZZ
@given(doc=config_documents())
def test_random_config_files_end_in_a_known_exit_code(capsys, doc):
    """Any config file (random types at every key, nested): exit 0, 1 or 2, no traceback; written runs read back."""
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        event("not representable in TOML")
        return
    with tempfile.TemporaryDirectory() as tmp:
        cfg, out = Path(tmp) / "run.toml", Path(tmp) / "out"
        cfg.write_text(text)
        with contextlib.chdir(tmp):  # relative paths in the config resolve in the temporary folder
            code, _, err = run_ctc(
                capsys, ["simulate", "--config", str(cfg), "--out", str(out), "--quiet", "--no-figures"]
            )
        check_outcome(code, err, out)


# ------------------------------------------------------------ command lines


def _number_texts() -> st.SearchStrategy[str]:
    """Flag values that parse as numbers or almost: floats, lists, garbage."""
    return st.one_of(
        _FLOATS.map(repr),
        st.sampled_from(["0", "-1", "1e-300", "1e300", "nan", "inf", "-inf", "1,2", "1,,2", "", " ", "0x10", "1_0"]),
        st.lists(_FLOATS.map(repr), min_size=1, max_size=3).map(",".join),
        st.text(max_size=5),
    )


def _path_texts(tmp: Path) -> st.SearchStrategy[str]:
    """Hostile paths: the run folder's own files, folders, files, the root, relative and odd names."""
    return st.sampled_from(
        [
            str(tmp / "out"),
            str(tmp / "out" / "record.parquet"),
            str(tmp / "out" / ".ctc-run.json"),
            str(tmp / "out" / "anim.html"),
            str(tmp / "other" / "anim.html"),
            str(tmp / "file.txt"),
            str(tmp / "file.txt" / "x"),
            str(tmp / "folder"),
            "/",
            "",
            ".",
            str(tmp / "a\nb"),
        ]
    )


#: Flags of ``ctc simulate`` and the kind of value each takes in the fuzzer.
SIMULATE_FLAGS = {
    "--kp": "number",
    "--kd": "number",
    "--wn": "number",
    "--zeta": "number",
    "--duration": "number",
    "--dt": "number",
    "--control-period": "number",
    "--initial-error": "number",
    "--gravity": "number",
    "--rate": "number",
    "--engine": "word",
    "--controller": "word",
    "--lock": "word",
    "--robot": "robot",
    "--config": "path",
    "--html": "path",
    "--out": "path",
    "--package-dir": "path",
}
_WORDS = st.one_of(
    st.sampled_from(["auto", "python", "kernel", "ctc", "pd", "joint1", "joint1,joint2", ","]), st.text(max_size=5)
)


@st.composite
def simulate_command_lines(draw, tmp: Path) -> list[str]:
    """``ctc simulate`` with a few random flags and values (always a short run into a fresh folder by default)."""
    argv = ["simulate", "--out", str(tmp / "out"), "--duration", "0.01", "--no-figures", "--quiet"]
    values = {"number": _number_texts(), "word": _WORDS, "path": _path_texts(tmp)}
    values["robot"] = st.one_of(
        st.sampled_from(["two_link", "nope", str(tmp / "file.txt"), str(tmp / "folder")]), values["path"]
    )
    for flag in draw(st.lists(st.sampled_from(sorted(SIMULATE_FLAGS)), max_size=4, unique=True)):
        argv += [flag, draw(values[SIMULATE_FLAGS[flag]])]
    argv += draw(st.lists(st.sampled_from(["--force", "--allow-limits", "--progress"]), max_size=2, unique=True))
    return argv


def _as_float(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


#: Inputs that hit bugs outside ctc.cli and ctc.runs, reported to their owners; each has an xfail test below.
#: The fuzzer skips them so that it keeps finding new ones; delete an entry when its test passes.
KNOWN_BUGS: dict[str, Callable[[dict[str, str]], bool]] = {}


def known_bug(argv: list[str]) -> str | None:
    """The known bug an argument list hits (by the flags' last values), or None."""
    flags = dict(itertools.pairwise(argv))
    return next((name for name, hits in KNOWN_BUGS.items() if hits(flags)), None)


def _hostile_tree(tmp: Path) -> None:
    """The paths the fuzzer names: a file, a folder, and nothing else."""
    (tmp / "file.txt").write_text("not a run\n")
    (tmp / "folder").mkdir()


@FUZZ
@given(data=st.data())
def test_random_simulate_command_lines_end_in_a_known_exit_code(capsys, data):
    """`ctc simulate` with random flag values: exit 0, 1, 2 (or 130), no traceback; written runs read back."""
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        _hostile_tree(tmp)
        argv = data.draw(simulate_command_lines(tmp))
        assume(known_bug(argv) is None)
        with contextlib.chdir(tmp):  # "." and "" are the temporary folder, never the repository
            code, _, err = run_ctc(capsys, argv)
        out = Path(argv[argv.index("--out", 2) + 1]) if argv.count("--out") > 1 else tmp / "out"
        check_outcome(code, err, out if out.is_absolute() and out.is_dir() else None)
        if ["--html", str(tmp / "file.txt")] not in [argv[i : i + 2] for i in range(len(argv))]:
            assert (tmp / "file.txt").read_text() == "not a run\n"  # only an explicit --html replaces it


def data_files(folder: Path) -> dict[str, bytes]:
    """The run's data files and their bytes (not the manifest, which adopts animations, nor the animations)."""
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.suffix != ".html" and p.name != MANIFEST}


#: The spec pairs of ``ctc gains``.
GAIN_PAIRS = [("--wn", "--zeta"), ("--overshoot", "--settling-time"), ("--rise-time", "--zeta"),
              ("--bandwidth", "--zeta"), ("--kp", "--kd")]  # fmt: skip


@FUZZ
@given(data=st.data())
def test_random_gains_command_lines_end_in_a_known_exit_code(capsys, data):
    """`ctc gains` with random values for a pair, or a wrong set of flags: exit 0 or 2, JSON that parses."""
    flags = list(data.draw(st.sampled_from(GAIN_PAIRS)))
    if data.draw(st.integers(0, 9)) == 0:
        flags = data.draw(st.lists(st.sampled_from(sorted({f for p in GAIN_PAIRS for f in p})), max_size=3))
    argv = ["gains"]
    for flag in flags:
        argv += [flag, data.draw(_number_texts())]
    argv += data.draw(st.lists(st.just("--json"), max_size=1))
    code, out, err = run_ctc(capsys, argv)
    check_outcome(code, err)
    if code == 0 and "--json" in argv:
        json.loads(out, parse_constant=lambda c: pytest.fail(f"not strict JSON: {c}"))


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory) -> Path:
    """A short finished run to view."""
    out = tmp_path_factory.mktemp("fuzz") / "run"
    assert main(["simulate", "--duration", "0.05", "--out", str(out), "--quiet", "--no-figures"]) == 0
    return out


@FUZZ
@given(data=st.data())
def test_random_view_and_check_command_lines_end_in_a_known_exit_code(capsys, saved_run, data):
    """`ctc view RUN --html ...` and `ctc check` with random values: a known exit code; the run's files intact."""
    before = data_files(saved_run)
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        _hostile_tree(tmp)
        run_paths = st.sampled_from([str(saved_run / n) for n in (*before, "x.html")])
        if data.draw(st.booleans()):
            html = data.draw(st.one_of(_path_texts(tmp), run_paths))
            argv = ["view", data.draw(st.sampled_from([str(saved_run), str(tmp / "folder"), "/nope"])), "--html", html]
            argv += data.draw(st.lists(st.sampled_from(["--rate", "--quiet"]), max_size=1))
            if argv[-1] == "--rate":
                argv.append(data.draw(_number_texts()))
        else:
            argv = ["check", "--samples", data.draw(st.sampled_from(["5", "0", "-3", "x", "1e3"]))]
            for flag in data.draw(
                st.lists(st.sampled_from(["--seed", "--gravity", "--lock", "--robot"]), max_size=2, unique=True)
            ):
                argv += [flag, data.draw(_number_texts() if flag in ("--seed", "--gravity") else _WORDS)]
            argv += data.draw(
                st.lists(st.sampled_from(["--json", "--quiet", "--paper-params"]), max_size=2, unique=True)
            )
        with contextlib.chdir(tmp):
            code, out, err = run_ctc(capsys, argv)
        check_outcome(code, err)
        if argv[0] == "check" and "--json" in argv and code in (0, 1, 2):
            doc = json.loads(out)
            assert doc["exit_code"] == 2 if code == 2 else doc["passed"] is (code == 0)
    assert data_files(saved_run) == before
    assert {"config.toml", "record.parquet", "summary.json"} <= set(read_manifest(saved_run)["files"])


def test_a_control_period_longer_than_the_run_is_refused(tmp_path, capsys):
    """--control-period 9.2e15 (far longer than the run): exit 2 naming the period, not an OverflowError."""
    argv = ["simulate", "--out", str(tmp_path / "out"), "--duration", "0.01", "--no-figures", "--quiet"]
    code, _, err = run_ctc(capsys, [*argv, "--control-period", "9223372036854776.0"])
    assert code == 2 and "longer than the run" in err and "Traceback" not in err


@pytest.mark.slow
@pytest.mark.parametrize("zeta", ["1e-300", "5e-324"])
def test_gains_of_a_vanishing_damping_ratio_end_at_once(zeta):
    """`ctc gains --wn 6 --zeta 1e-300` (or 5e-324) ends (120-s hang bound) with exit 0 or 2, no traceback."""
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "ctc.cli", "gains", "--wn", "6", "--zeta", zeta],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        pytest.fail("ctc gains did not end within 120 s")
    assert proc.returncode in (0, 2) and "Traceback" not in proc.stderr


# ------------------------------------------------------------ record files (hardening round three, items 6-7)


@pytest.fixture(scope="module")
def records(saved_run, tmp_path_factory) -> dict[str, bytes]:
    """The saved run's record as ctc writes it in Parquet and in npz (51 rows, two joints)."""
    npz = SimulationResult.load(saved_run).save(tmp_path_factory.mktemp("records") / "record.npz")
    return {"parquet": (saved_run / "record.parquet").read_bytes(), "npz": npz.read_bytes()}


@pytest.fixture(scope="module")
def columns(saved_run) -> list[str]:
    """The saved run's record columns ("t [s]", "q_joint1 [rad]" ...)."""
    return SimulationResult.load(saved_run).columns()


def check_read(data: bytes, suffix: str) -> None:
    """The readers' contract: a record, or one CtcError of one line naming the file; nothing else."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"record.{suffix}"
        path.write_bytes(data)
        try:
            read_record_file(path)
        except CtcError as err:
            assert "\n" not in str(err) and str(path) in str(err), str(err)
            event("refused")
        else:
            event("read")


@st.composite
def damaged(draw, data: bytes, tail: int) -> bytes:
    """``data`` with a few bytes overwritten (often in its last ``tail`` bytes), cut short or lengthened."""
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        near_end = draw(st.booleans())
        at = draw(st.integers(max(0, len(out) - tail), len(out) - 1) if near_end else st.integers(0, len(out) - 1))
        patch = draw(st.binary(min_size=1, max_size=8))
        out[at : at + len(patch)] = patch
    cut = draw(st.sampled_from([None, None, 0, 4, 12, len(out) // 2, len(out) - 1]))
    return bytes(out[:cut] if cut is not None else out) + draw(st.sampled_from([b"", b"PAR1", b"\x00" * 9]))


#: Any Thrift value: (compact type, encoded bytes), leaves of every type, lists of one type and structs.
_THRIFT_LEAVES = st.one_of(
    st.integers(-(2**63), 2**63 - 1).map(lambda n: (hostile.I64, hostile.i(n))),
    st.binary(max_size=12).map(lambda b: (hostile.BINARY, hostile.text(b))),
    st.floats().map(lambda x: (hostile.DOUBLE, np.float64(x).tobytes())),
    st.sampled_from([(hostile.STRUCT, b"\x00"), (hostile.LIST, bytes([hostile.I32])), (hostile.MAP, b"\x00")]),
)
ANY_THRIFT = st.recursive(
    _THRIFT_LEAVES,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4).map(
            lambda items: (
                (hostile.LIST, hostile.lst(items[0][0], [b for t, b in items if t == items[0][0]]))
                if items
                else (hostile.LIST, hostile.lst(hostile.I32, []))
            )
        ),
        st.lists(st.tuples(st.integers(1, 20), inner), max_size=5).map(lambda fields: (hostile.STRUCT, thrift(fields))),
    ),
    max_leaves=12,
)


def thrift(fields: list[tuple[int, tuple[int, bytes]]]) -> bytes:
    """A struct of (field id, (type, encoded value)) pairs."""
    return hostile.struct(*((fid, ctype, value) for fid, (ctype, value) in fields))


#: Any Thrift struct (a random footer).
ANY_STRUCT = st.lists(st.tuples(st.integers(1, 20), ANY_THRIFT), max_size=6).map(thrift)
_COUNTS = st.sampled_from([0, 1, 10, 51, -1, 2**31, 10**12, 2**63 - 1])


@st.composite
def footers(draw, names: list[str]) -> bytes:
    """A FileMetaData near a valid one (one page of 51 doubles per column, in order) or any Thrift struct."""
    if draw(st.integers(0, 4)) == 0:
        return draw(ANY_STRUCT)
    page = len(hostile.page(np.zeros(51)))
    rows = draw(st.one_of(st.just(51), _COUNTS))
    width = draw(st.one_of(st.just(len(names)), st.integers(0, len(names))))
    chunks = [
        hostile.chunk(
            draw(st.one_of(st.just(4 + k * page), _COUNTS)), draw(st.one_of(st.just(page), _COUNTS)), rows, name
        )
        for k, name in enumerate(names[:width])
    ]
    groups = [hostile.row_group(chunks, rows)] * draw(st.sampled_from([1, 1, 0, 2]))
    fields = [
        (2, hostile.LIST, hostile.schema(names[: draw(st.one_of(st.just(width), st.integers(0, len(names))))])),
        (3, hostile.I64, hostile.i(rows)),
        (4, hostile.LIST, hostile.lst(hostile.STRUCT, groups)),
    ]
    if draw(st.booleans()):  # one field of another type
        k = draw(st.integers(0, len(fields) - 1))
        fields[k] = (fields[k][0], *draw(ANY_THRIFT))
    return hostile.struct((1, hostile.I32, hostile.i(1)), *fields)


@FUZZ
@given(data=st.data())
def test_damaged_and_hostile_parquet_records_are_read_or_refused_in_one_line(records, columns, data):
    """The Parquet record ctc wrote, bytes damaged (often the footer), or a random footer: a record or one CtcError."""
    good = records["parquet"]
    if data.draw(st.booleans()):
        check_read(data.draw(damaged(good, int.from_bytes(good[-8:-4], "little") + 8)), "parquet")
        return
    body = b"".join(hostile.page(np.linspace(0.0, 0.05, 51)) for _ in columns)
    check_read(hostile.parquet_file(body, data.draw(footers(columns))), "parquet")


@st.composite
def npy_headers(draw) -> bytes:
    """A ``.npy`` member whose header claims a random shape and dtype over a few bytes of data."""
    shape = tuple(draw(st.lists(st.sampled_from([0, 1, 2, 51, -1, 10**6, 2**40]), max_size=3)))
    descr = draw(st.sampled_from(["<f8", ">f8", "<i4", "|b1", "<U8", "|S4", "<c16", "|V8", "<U100000000", "|O"]))
    try:
        return hostile.npy(shape, descr, draw(st.binary(max_size=64)))
    except (TypeError, ValueError):  # a header numpy itself refuses to write
        return b"\x93NUMPY\x01\x00" + draw(st.binary(max_size=40))


@FUZZ
@given(data=st.data())
def test_damaged_and_hostile_npz_records_are_read_or_refused_in_one_line(records, data):
    """The npz record ctc wrote, bytes damaged, or members replaced by lying .npy headers: a record or one CtcError."""
    good = records["npz"]
    if data.draw(st.booleans()):
        check_read(data.draw(damaged(good, 200)), "npz")
        return
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "good.npz").write_bytes(good)
        members = hostile.npz_members(Path(tmp) / "good.npz")
        for name in data.draw(st.lists(st.sampled_from(sorted(members)), min_size=1, max_size=3, unique=True)):
            members[name] = data.draw(npy_headers())
        archive = hostile.npz(Path(tmp) / "x.npz", members, deflate=data.draw(st.booleans()))
        check_read(archive.read_bytes(), "npz")
