"""Engine "generated"'s cache under hostile input: planted, damaged, slow, huge, unbounded (issue 21, items 1–5).

Every fixture is made here, in this test's own folders: a library planted with a constructor that leaves a
marker file when it runs, truncated / empty / text / symbol-less libraries, fake compilers given as ``$CC``
(hanging, interrupting, printing escapes, making no usable library). Each model's gravity differs from
every other test's so that no library loaded earlier in this process answers for it.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import select
import shlex
import shutil
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from strategies import chain_urdf

from ctc.cli import main
from ctc.engines import dynamics_writer as generated
from ctc.engines.dynamics_writer import cache, library
from ctc.exceptions import KernelUnavailable
from ctc.robot import Robot, load_robot
from ctc.simulation import simulate
from ctc.sweeps import sweep

PLANTED = textwrap.dedent(
    """
    #include <stdio.h>
    __attribute__((constructor)) static void planted(void) {
      FILE* f = fopen("MARKER", "w");
      if (f) { fputs("the planted library ran", f); fclose(f); }
    }
    void ctc_rnea(const double* q, const double* v, const double* a, double* tau) { tau[0] = tau[1] = 42.0; }
    void ctc_forward(const double* q, const double* v, const double* u, double* acc) { acc[0] = acc[1] = 42.0; }
    """
)
NO_SYMBOLS = "int ctc_something_else(void) { return 1; }\n"


def _cc(source: str, out: Path) -> Path:
    """Compile C text into a shared library at ``out`` with the real compiler (mode 0o600, as ctc leaves its own)."""
    c_file = out.with_name(out.name + ".c")
    c_file.write_text(source)
    cc = shlex.split(os.environ.get("CC") or "cc")
    subprocess.run([*cc, "-shared", "-fPIC", "-o", str(out), str(c_file)], check=True, capture_output=True)
    c_file.unlink()
    out.chmod(0o600)
    return out


def _record(lib: Path, key: str) -> Path:
    """An integrity record that describes ``lib``'s bytes exactly (what an attacker could also write)."""
    data = lib.read_bytes()
    record = lib.with_suffix(".json")
    record.write_text(json.dumps({"key": key, "size": len(data), "sha256": hashlib.sha256(data).hexdigest()}))
    record.chmod(0o600)
    return record


def _plant(folder: Path, model: pin.Model, marker: Path, *, record: bool = True) -> Path:
    """A library of ctc's name for ``model`` in ``folder`` that writes ``marker`` when loaded and returns 42s."""
    key = generated.model_key(model)
    lib = _cc(PLANTED.replace("MARKER", str(marker)), folder / f"ctc_dynamics_{key}.so")
    if record:
        _record(lib, key)
    return lib


def _arm(gravity: float) -> Robot:
    return load_robot("two_link", gravity=gravity)


def _script(path: Path, body: str) -> Path:
    path.write_text("#!/bin/sh\n" + body)
    path.chmod(0o755)
    return path


def _forward_equals_aba(dynamics: generated.GeneratedDynamics, model: pin.Model) -> bool:
    fn = ctypes.CFUNCTYPE(None, *(ctypes.POINTER(ctypes.c_double),) * 4)(dynamics.forward)
    q, v, u, acc = np.array([0.3, -0.4]), np.array([0.5, 0.1]), np.array([1.0, -2.0]), np.zeros(2)
    fn(*(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for x in (q, v, u, acc)))
    return bool(np.allclose(acc, pin.aba(model, model.createData(), q, v, u), rtol=1e-12, atol=1e-12))


# ------------------------------------------------------------------ 1. trust: folders, owners, records


@pytest.mark.parametrize(
    ("where", "mode", "gravity"),
    [("generated", 0o777, 6.01), ("generated", 0o770, 6.02), ("root", 0o777, 6.03)],
    ids=["others", "group", "root"],
)
def test_a_library_planted_in_a_shared_cache_is_never_loaded(tmp_path, monkeypatch, where, mode, gravity):
    """A cache folder (or $CTC_CACHE itself) writable by group or others: its library never runs, even with a record.

    "auto" runs the kernel and says so in one line naming the folder and its mode; "generated" refuses.
    """
    root = tmp_path / "shared"
    folder = root / "generated"
    folder.mkdir(parents=True, mode=0o700)
    robot = _arm(gravity)
    marker = tmp_path / "ran"
    _plant(folder, robot.model, marker)
    (folder if where == "generated" else root).chmod(mode)
    monkeypatch.setenv("CTC_CACHE", str(root))
    run = simulate(robot, duration=0.05)
    note = run.info.engine_note
    assert run.info.engine == "kernel" and "\n" not in note
    assert f"is writable by group or others (mode {mode:#o})" in note and "nothing there is loaded" in note
    with pytest.raises(KernelUnavailable, match="writable by group or others"):
        generated.compiled(robot.model)
    assert not marker.exists()


def test_a_cache_folder_owned_by_another_user_is_refused(tmp_path, monkeypatch):
    """A cache folder whose owner is not the user running ctc (this process made to be another uid): never loaded."""
    folder = tmp_path / "cache" / "generated"
    folder.mkdir(parents=True, mode=0o700)
    robot = _arm(6.04)
    marker = tmp_path / "ran"
    _plant(folder, robot.model, marker)
    monkeypatch.setenv("CTC_CACHE", str(folder.parent))
    real = os.geteuid()
    monkeypatch.setattr(os, "geteuid", lambda: real + 1)
    run = simulate(robot, duration=0.05)
    monkeypatch.undo()
    assert run.info.engine == "kernel" and f"owned by another user (uid {real}, not {real + 1})" in run.info.engine_note
    assert not marker.exists()


@pytest.mark.parametrize("which", [".so", ".json"], ids=["library", "record"])
def test_a_library_or_record_writable_by_others_is_refused_in_a_private_folder(tmp_path, monkeypatch, which):
    """In a private folder, a library (or its record) writable by others is refused, not loaded."""
    folder = tmp_path / "cache" / "generated"
    folder.mkdir(parents=True, mode=0o700)
    robot = _arm({".so": 6.05, ".json": 6.06}[which])
    marker = tmp_path / "ran"
    lib = _plant(folder, robot.model, marker)
    lib.with_suffix(which).chmod(0o666)
    monkeypatch.setenv("CTC_CACHE", str(folder.parent))
    with pytest.raises(KernelUnavailable, match=r"writable by group or others \(mode 0o666\): not loaded"):
        generated.compiled(robot.model)
    assert not marker.exists()


@pytest.mark.parametrize("record", ["none", "of_other_bytes", "garbage"])
def test_a_library_that_its_record_does_not_describe_is_rebuilt_not_loaded(tmp_path, monkeypatch, record):
    """A library without a record, with another library's record or a garbage one: built again, never loaded.

    The rebuilt library computes Pinocchio's ABA (the planted one returned 42s) and has its own record.
    """
    folder = tmp_path / "cache" / "generated"
    folder.mkdir(parents=True, mode=0o700)
    robot = _arm({"none": 6.07, "of_other_bytes": 6.08, "garbage": 6.09}[record])
    marker = tmp_path / "ran"
    lib = _plant(folder, robot.model, marker, record=False)
    if record == "of_other_bytes":
        other = _cc(PLANTED.replace("42.0", "43.0").replace("MARKER", str(marker)), tmp_path / "other.so")
        _record(other, generated.model_key(robot.model)).replace(lib.with_suffix(".json"))
    elif record == "garbage":
        lib.with_suffix(".json").write_text("{not json")
        lib.with_suffix(".json").chmod(0o600)
    monkeypatch.setenv("CTC_CACHE", str(folder.parent))
    dynamics = generated.compiled(robot.model)
    assert dynamics.compiled_now and _forward_equals_aba(dynamics, robot.model)
    assert not marker.exists()
    facts = json.loads(lib.with_suffix(".json").read_text())
    assert facts["sha256"] == hashlib.sha256(lib.read_bytes()).hexdigest() and facts["nv"] == 2


# ------------------------------------------------------------------ 2. damaged entries: rebuilt once, never a crash

_LOAD = textwrap.dedent(
    """
    import json, sys
    from ctc.engines import dynamics_writer as generated
    from ctc.robot import load_robot
    d = generated.compiled(load_robot("two_link", gravity=float(sys.argv[1])).model)
    print(json.dumps({"path": str(d.path), "compiled_now": d.compiled_now}))
    """
)


def _run(argv: list[str], env: dict[str, str], timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(argv, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def built_cache(tmp_path_factory) -> Path:
    """A cache folder holding the libraries of the two-link arm at g = 6.10 and at the paper's 9.8, built by ctc."""
    root = tmp_path_factory.mktemp("built") / "cache"
    env = {**os.environ, "CTC_CACHE": str(root)}
    for g in ("6.10", "9.8"):
        done = _run([sys.executable, "-c", _LOAD, g], env)
        assert done.returncode == 0 and '"compiled_now": true' in done.stdout, done.stderr
    return root


def _damage(lib: Path, how: str, tmp_path: Path) -> None:
    """Truncate, empty, overwrite with text, or replace by a symbol-less library (with a matching record)."""
    if how == "truncated":
        data = lib.read_bytes()
        lib.write_bytes(data[: len(data) // 2])  # its record still describes the whole library
    elif how == "empty":
        lib.write_bytes(b"")
    elif how == "text":
        lib.write_text("this is not a library\n")
    else:
        _cc(NO_SYMBOLS, tmp_path / "nosym.so").replace(lib)
        _record(lib, lib.stem.removeprefix("ctc_dynamics_"))  # only the symbol check can tell


def _copy_cache(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


@pytest.mark.parametrize("how", ["truncated", "empty", "text", "no_symbols"])
def test_a_damaged_library_is_rebuilt_once_in_a_fresh_process(built_cache, tmp_path, how):
    """A truncated (SIGBUS before), empty, text or symbol-less library: the next process rebuilds it, exit 0.

    No traceback on stderr; the process after it loads the rebuilt library without compiling.
    """
    root = _copy_cache(built_cache, tmp_path / "cache")
    key = generated.model_key(_arm(6.10).model)
    _damage(root / "generated" / f"ctc_dynamics_{key}.so", how, tmp_path)
    env = {**os.environ, "CTC_CACHE": str(root)}
    first = _run([sys.executable, "-c", _LOAD, "6.10"], env)
    assert first.returncode == 0, (first.returncode, first.stderr[-2000:])
    assert '"compiled_now": true' in first.stdout and "Traceback" not in first.stderr
    again = _run([sys.executable, "-c", _LOAD, "6.10"], env)
    assert again.returncode == 0 and '"compiled_now": false' in again.stdout


_SWEEP = textwrap.dedent(
    """
    import json, sys
    from ctc.sweeps import sweep
    rows = sweep({"duration": 0.05, "engine": "generated", "sweep": {"controller.kp": [10, 160]}}, workers=1)
    print(json.dumps([r["status"] for r in rows.table.to_pylist()]))
    """
)


def test_a_sweep_on_engine_generated_survives_a_truncated_library(built_cache, tmp_path):
    """A sweep on engine "generated" whose model's library is truncated: every case completes (it died by SIGBUS)."""
    root = _copy_cache(built_cache, tmp_path / "cache")
    key = generated.model_key(load_robot("two_link").model)
    _damage(root / "generated" / f"ctc_dynamics_{key}.so", "truncated", tmp_path)
    done = _run([sys.executable, "-c", _SWEEP], {**os.environ, "CTC_CACHE": str(root)})
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])
    assert json.loads(done.stdout.splitlines()[-1]) == ["completed", "completed"]


def _fake_compiler(tmp_path: Path, output: Path) -> Path:
    """A $CC that copies ``output`` to wherever -o says, whatever it is given."""
    return _script(
        tmp_path / "fake-cc",
        f'while [ $# -gt 0 ]; do if [ "$1" = "-o" ]; then out="$2"; fi; shift; done\ncp "{output}" "$out"\n',
    )


@pytest.mark.parametrize(("how", "gravity"), [("truncated", "6.11"), ("text", "6.12"), ("no_symbols", "6.13")])
def test_a_compiler_that_makes_no_usable_library_falls_back_with_one_line(tmp_path, how, gravity):
    """$CC makes a truncated, text or symbol-less "library": `ctc simulate` runs the kernel, warns once, exit 0.

    With ``--engine generated``: one error line, exit 2; never a traceback or a signal; nothing is left in the cache.
    """
    made = tmp_path / "made.so"
    if how == "text":
        made.write_text("ld: all went well\n")
    else:
        _cc(PLANTED.replace("MARKER", str(tmp_path / "ran")) if how == "truncated" else NO_SYMBOLS, made)
        if how == "truncated":
            made.write_bytes(made.read_bytes()[:6000])
    env = {**os.environ, "CTC_CACHE": str(tmp_path / "cache"), "CC": str(_fake_compiler(tmp_path, made))}
    argv = [sys.executable, "-m", "ctc.cli", "simulate", "--gravity", gravity, "--duration", "150", "--no-figures"]
    auto = _run([*argv, "--out", str(tmp_path / "auto")], env)
    assert auto.returncode == 0, (auto.returncode, auto.stderr[-2000:])
    lines = [x for x in auto.stderr.splitlines() if "engine 'auto'" in x]
    assert len(lines) == 1 and "made no usable library" in lines[0] and "Traceback" not in auto.stderr
    asked = _run([*argv, "--engine", "generated", "--out", str(tmp_path / "asked")], env)
    assert asked.returncode == 2 and "Traceback" not in asked.stderr, asked.stderr[-2000:]
    assert asked.stderr.strip().count("\n") == 0 and "made no usable library" in asked.stderr
    assert not (tmp_path / "ran").exists()
    assert sorted(p.name for p in (tmp_path / "cache" / "generated").iterdir()) == []


# ------------------------------------------------------------------ 3. bounded compilation


def _ends(pid: int, within: float = 5.0) -> bool:
    """Whether process ``pid`` ends within ``within`` seconds (waited for on its pidfd: an event, no polling)."""
    try:
        fd = os.pidfd_open(pid)
    except ProcessLookupError:
        return True  # gone already
    try:
        return bool(select.select([fd], [], [], within)[0])
    finally:
        os.close(fd)


def test_a_hanging_compiler_is_stopped_at_the_timeout_with_its_children(tmp_path, monkeypatch):
    """A $CC whose child sleeps 300 s: stopped after $CTC_COMPILE_TIMEOUT (5 s here), the child too; nothing kept.

    The child's end is waited for (its pidfd), not timed: it would sleep on for minutes had it not been killed.
    """
    child = tmp_path / "child"
    hang = _script(tmp_path / "hanging-cc", f'sleep 300 &\necho $! > "{child}"\nwait\n')
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(hang))
    monkeypatch.setenv("CTC_COMPILE_TIMEOUT", "5")
    with pytest.raises(KernelUnavailable, match=r"ran longer than 5 s \(\$CTC_COMPILE_TIMEOUT\) and was stopped"):
        generated.compiled(_arm(6.14).model)
    assert _ends(int(child.read_text()), within=120.0)
    assert list((tmp_path / "cache" / "generated").iterdir()) == []  # no build folder, no library, no record


def test_ctrl_c_while_compiling_stops_the_compiler_and_keeps_nothing(tmp_path, monkeypatch):
    """Ctrl-C during the build (sent by the compiler): raised again, the compiler's child killed, no file kept."""
    child = tmp_path / "child"
    interrupting = _script(tmp_path / "interrupting-cc", f'sleep 300 &\necho $! > "{child}"\nkill -INT $PPID\nwait\n')
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(interrupting))
    with pytest.raises(KeyboardInterrupt):
        generated.compiled(_arm(6.15).model)
    assert _ends(int(child.read_text()), within=120.0)
    assert list((tmp_path / "cache" / "generated").iterdir()) == []


def test_a_bad_compile_timeout_is_named(tmp_path, monkeypatch, capsys):
    """$CTC_COMPILE_TIMEOUT that is no positive number of seconds: one line naming it, exit 2 from the CLI."""
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CTC_COMPILE_TIMEOUT", "-1")
    code = main(["simulate", "--gravity", "6.16", "--duration", "0.05", "--no-figures", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "CTC_COMPILE_TIMEOUT" in err and "expected a number of seconds > 0, got '-1'" in err


def test_a_failing_compilers_escapes_never_reach_the_terminal(tmp_path, monkeypatch):
    """A $CC printing terminal escapes and control characters over several lines: one printable line remains."""
    escapes = "\\033[31merror\\033[0m: \\033]0;owned\\007bad\\rthing\\nsecond line\\b\\n"
    noisy = _script(tmp_path / "noisy-cc", f"printf '{escapes}' >&2\nexit 1\n")
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(noisy))
    with pytest.raises(KernelUnavailable) as err:
        generated.compiled(_arm(6.17).model)
    message = str(err.value)
    assert message.endswith("failed: error: bad | thing | second line")
    assert message.isprintable()


def test_a_build_folder_left_by_a_killed_build_is_removed_once_stale(tmp_path, monkeypatch):
    """A ``.build-*`` folder a day old (a build killed outright) goes at the next build; a fresh one stays."""
    folder = tmp_path / "cache" / "generated"
    old, fresh = folder / ".build-killed", folder / ".build-running"
    for path in (old, fresh):
        path.mkdir(parents=True)
        (path / "dynamics.c").write_text("/* half written */")
    past = time.time() - cache.STALE_BUILD_S - 60
    os.utime(old, (past, past))
    folder.chmod(0o700)
    folder.parent.chmod(0o700)
    monkeypatch.setenv("CTC_CACHE", str(folder.parent))
    generated.compiled(_arm(6.18).model)
    assert not old.exists() and fresh.exists()


def _chain(tmp_path: Path, n: int) -> Robot:
    path = tmp_path / f"chain{n}.urdf"
    path.write_text(chain_urdf(n, name=f"chain{n}"))
    return load_robot(path)


def test_the_c_of_a_huge_model_is_bounded_and_never_compiled(tmp_path, monkeypatch):
    """A 120-joint chain (~9 700 lines of the ABA's C; the old writer's 60 joints: 27 703, 402 s of gcc): refused.

    Refused at the bound, $CC never run.
    """
    ran = tmp_path / "cc-ran"
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(_script(tmp_path / "recording-cc", f'touch "{ran}"\nexit 1\n')))
    with pytest.raises(KernelUnavailable, match=f"is longer than {library.MAX_SOURCE_LINES} lines, the bound"):
        generated.compiled(_chain(tmp_path, 120).model)
    assert not ran.exists()


def test_auto_does_not_build_a_model_whose_build_costs_more_than_runs_save(tmp_path, monkeypatch):
    """A 14-joint chain (1 069 lines of C, beyond AUTO_MAX_LINES): "auto" runs the kernel, says why, never runs $CC.

    The two-link arm (89 lines) is still built by "auto" for a run that repays its build (150 s).
    """
    ran = tmp_path / "cc-ran"
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(_script(tmp_path / "recording-cc", f'touch "{ran}"\nexit 1\n')))
    monkeypatch.setattr(library, "AUTO_MAX_LINES", 1_000)
    run = simulate(_chain(tmp_path, 14), duration=5.0, allow_limits=True)  # long enough that a build could pay
    assert run.info.engine == "kernel" and not ran.exists()
    assert "longer than 1000 lines, more than engine 'auto' builds" in run.info.engine_note
    monkeypatch.delenv("CC")
    assert simulate(_arm(6.19), duration=150.0).info.engine == "generated"


def test_auto_loads_a_library_already_built_whatever_its_size(tmp_path, monkeypatch):
    """Beyond "auto"'s bound but in the cache (built by engine "generated"): "auto" takes it (nothing to pay)."""
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(library, "AUTO_MAX_LINES", 50)  # below the two-link arm's 99 lines
    robot = _arm(6.20)
    assert simulate(robot, duration=0.02).info.engine == "kernel"
    assert simulate(robot, duration=0.02, engine="generated").info.engine == "generated"
    assert simulate(robot, duration=0.02).info.engine == "generated"


def test_an_auto_run_on_generated_code_hashes_each_model_once(tmp_path, monkeypatch):
    """Engine "auto" taking generated code hashes the plant's and the law's model once each, and runs what it loaded.

    The libraries it loaded go with the run's input: the kernel looks nothing up again; the record is that of engine
    "generated" (which looks them up by their hashes when it runs), bit for bit.
    """
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    robot = _arm(6.41)
    simulate(robot, duration=0.02, engine="generated")  # built and loaded
    hashed: list[int] = []
    real = library.model_key

    def counting(model: pin.Model) -> str:
        hashed.append(id(model))
        return real(model)

    monkeypatch.setattr(library, "model_key", counting)
    monkeypatch.setattr(generated, "model_key", counting)
    run = simulate(robot, duration=0.5)
    assert run.info.engine == "generated"
    assert len(hashed) == 2 and len(set(hashed)) == 2  # the plant's model and the controller's copy
    hashed.clear()
    looked_up = simulate(robot, duration=0.5, engine="generated")
    assert len(hashed) == 2  # at run time, by the kernel
    for name in ("q", "v", "tau"):
        assert getattr(run, name).tobytes() == getattr(looked_up, name).tobytes()


# ------------------------------------------------------------------ 4. non-finite constants


def _slider(mass: float) -> pin.Model:
    """One prismatic joint along z carrying ``mass`` [kg] under gravity (constants fold to m g)."""
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelPZ(), pin.SE3.Identity(), "slider")
    model.appendBodyToJoint(j, pin.Inertia(mass, np.zeros(3), np.eye(3)), pin.SE3.Identity())
    return model


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (lambda m: setattr(m.inertias[1], "mass", float("nan")), "joint 'slider''s inertia"),
        (lambda m: m.armature.__setitem__(0, float("inf")), "joint 'slider''s armature"),
        (lambda m: setattr(m, "gravity", pin.Motion(np.array([0, 0, -np.inf, 0, 0, 0]))), "the model's gravity"),
    ],
    ids=["nan_mass", "inf_armature", "inf_gravity"],
)
def test_the_writer_refuses_a_model_with_a_number_that_is_not_finite(change, named):
    """A NaN mass, an infinite armature or gravity: refused naming where, never written into the C."""
    model = _slider(1.0)
    change(model)
    with pytest.raises(KernelUnavailable, match=f"generated dynamics: {named} .* is not finite: not written as C"):
        generated.c_source(model)


def test_the_writer_refuses_constants_that_overflow_when_folded():
    """A 1e308 kg slider: m g folds to inf at generation time; refused, no ``inf`` in any C."""
    model = _slider(1e308)
    with pytest.raises(KernelUnavailable, match=r"a constant of the model's C is -?inf"):
        generated.c_source(model)
    assert generated.non_finite(model) is None  # every number of the model is finite: the product is not


# ------------------------------------------------------------------ 5. the cache's size, eviction and `ctc cache`

_BUILD = textwrap.dedent(
    """
    import sys
    from ctc.engines import dynamics_writer as generated
    from ctc.robot import load_robot
    for g in sys.argv[1:]:
        generated.compiled(load_robot("two_link", gravity=float(g)).model)
    """
)


def _record_of(root: Path, gravity: float) -> Path:
    return root / "generated" / f"ctc_dynamics_{generated.model_key(_arm(gravity).model)}.json"


def test_the_cache_evicts_the_least_recently_used_models_beyond_its_cap(tmp_path, monkeypatch):
    """Under $CTC_CACHE_MAX_BYTES, a build evicts the least recently used entry; a load from disk counts as a use."""
    root = tmp_path / "cache"
    done = _run([sys.executable, "-c", _BUILD, "6.21", "6.22", "6.23"], {**os.environ, "CTC_CACHE": str(root)})
    assert done.returncode == 0, done.stderr[-2000:]
    one = cache.entries(root / "generated")[0].size
    for age, g in ((3000, 6.21), (2000, 6.22), (1000, 6.23)):  # 6.21 the least recently used
        t = time.time() - age
        os.utime(_record_of(root, g), (t, t))
    monkeypatch.setenv("CTC_CACHE", str(root))
    monkeypatch.setenv("CTC_CACHE_MAX_BYTES", str(3 * one + one // 2))  # room for three
    assert not generated.compiled(_arm(6.21).model).compiled_now  # loaded from disk: now the most recent
    assert generated.compiled(_arm(6.24).model).compiled_now  # a fourth: the least recent (6.22) goes
    left = {e.key for e in cache.entries(root / "generated")}
    assert left == {generated.model_key(_arm(g).model) for g in (6.21, 6.23, 6.24)}


def test_ctc_cache_lists_sizes_and_clears_only_its_own_files(tmp_path, monkeypatch, capsys):
    """`ctc cache` lists the models (JSON: keys, sizes, nv), `size` sums them, `clear` removes them and nothing else."""
    root = tmp_path / "cache"
    monkeypatch.setenv("CTC_CACHE", str(root))
    robots = [_arm(6.25), _arm(6.26)]
    paths = [generated.compiled(r.model).path for r in robots]
    folder = root / "generated"
    (folder / "notes.txt").write_text("mine")
    outside = tmp_path / "precious.so"
    outside.write_text("not ctc's")
    (folder / f"ctc_dynamics_{'0' * 32}.so").symlink_to(outside)
    assert main(["cache", "list", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert {e["key"] for e in listed["entries"]} == {generated.model_key(r.model) for r in robots}
    on_disk = sum(p.stat().st_size + p.with_suffix(".json").stat().st_size for p in paths)
    assert listed["bytes"] == on_disk and all(e["nv"] == 2 and e["source_lines"] > 0 for e in listed["entries"])
    assert all(p.stat().st_mode & 0o777 == 0o600 == p.with_suffix(".json").stat().st_mode & 0o777 for p in paths)
    assert main(["cache", "size"]) == 0
    assert f"2 compiled models, {on_disk / 1024:.3g} KiB of at most 256 MiB" in capsys.readouterr().out
    assert main(["cache", "clear"]) == 0
    assert "removed 2 compiled models" in capsys.readouterr().out
    assert sorted(p.name for p in folder.iterdir()) == sorted(["notes.txt", f"ctc_dynamics_{'0' * 32}.so"])
    assert outside.read_text() == "not ctc's"


def test_ctc_cache_names_a_bad_cap_and_warns_about_a_shared_folder(tmp_path, monkeypatch, capsys):
    """A cap that is no size: one line naming $CTC_CACHE_MAX_BYTES, exit 2; a shared folder: a warning line."""
    root = tmp_path / "cache"
    (root / "generated").mkdir(parents=True)
    monkeypatch.setenv("CTC_CACHE", str(root))
    monkeypatch.setenv("CTC_CACHE_MAX_BYTES", "lots")
    assert main(["cache", "size"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "CTC_CACHE_MAX_BYTES" in err and "'lots'" in err
    monkeypatch.setenv("CTC_CACHE_MAX_BYTES", "2G")
    (root / "generated").chmod(0o777)
    assert main(["cache", "list"]) == 0
    out = capsys.readouterr()
    assert "warning: " in out.err and "writable by group or others (mode 0o777)" in out.err
    assert "0 compiled models, 0 B of at most 2 GiB" in out.out


def test_a_sweep_on_engine_generated_over_the_plant_warns_that_it_compiles_per_case(tmp_path, monkeypatch):
    """Payload masses on engine "generated": a warning naming the axis; gains alone (one model): no warning."""
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    spec = {"duration": 0.02, "engine": "generated", "robot": {"gravity": 6.27},
            "plant": {"payload": {"link": "link2", "mass": 0.0}},
            "sweep": {"plant.payload.mass": [0.1, 0.2, 0.3]}}  # fmt: skip
    with pytest.warns(UserWarning, match=r"the sweep's 'plant.payload.mass' change the robot's dynamics") as caught:
        sweep(spec, workers=1)
    assert "compile their own libraries (up to 3" in str(caught[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sweep({**spec, "sweep": {"controller.kp": [10, 160]}}, workers=1)
