"""The exported law closed around the generated plant in C++: prepare the inputs, build with g++, run, print.

``python examples/export_loop/loop.py [--config RUN.toml] [--out DIR]`` writes into DIR (default
``build/export_loop``): ``law/`` (``ctc export`` of the run), ``plant_dynamics.c`` (the plant's forward
dynamics, ``ctc.engines.dynamics_writer``), ``setup.txt`` and ``desired.csv`` (the run's start, step and
desired samples); builds ``export_loop`` from ``main.cpp`` with the system's compilers (gcc for the C,
g++ for the C++) and runs it: it prints the error table of ``ctc simulate`` for the same run.

The example's plant is the run's rigid bodies (payloads included) with viscous friction: no dry
friction, disturbance, sensor model, torque limit or actuator lag (those stay in ``ctc simulate``);
sampled control; revolute and prismatic joints.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))

from ctc.assembly import Assembly  # noqa: E402
from ctc.engines.dynamics_writer import c_source  # noqa: E402
from ctc.export import law_of_run, write_export  # noqa: E402
from ctc.runs.run import Run, build_run  # noqa: E402
from ctc.spec.run_spec import RunSpec  # noqa: E402

#: The run when no config is given: the paper's arm and motion, 2 s sampled at 1 ms.
DEFAULT = {"simulation.duration": 2.0, "simulation.control_period": 0.001}


def check_supported(run: Run, assembly: Assembly) -> None:
    """Refuse what the example's plant does not model (one line, by name)."""
    inp, terms = assembly.inp, assembly.inp.plant_terms
    problems = [
        (inp.hold == 0, "no continuous control (give simulation.control_period)"),
        (run.robot.nq != run.robot.nv, "no continuous joints (nq != nv)"),
        (bool(terms.friction.coulomb.any()), "no dry friction"),
        (terms.disturbance is not None, "no disturbance"),
        (terms.torque_limit is not None, "no torque limit"),
        (terms.actuator_time_constant > 0, "no actuator lag"),
        (run.sensor is not None, "no sensor model"),
        (assembly.substeps.get("every_step", 1) != 1 or terms.stiff_substeps > terms.substeps, "no RK4 sub-steps"),
    ]
    for bad, what in problems:
        if bad:
            raise SystemExit(f"export_loop: the example's loop has {what}: run it with ctc simulate")


def prepare(run: Run, out: Path) -> None:
    """Write law/, plant_dynamics.c, setup.txt and desired.csv for ``run`` into ``out``."""
    assembly = run.assemble(auto_generated=False)
    check_supported(run, assembly)
    inp = assembly.inp
    out.mkdir(parents=True, exist_ok=True)
    write_export(law_of_run(run), out / "law")
    (out / "plant_dynamics.c").write_text(c_source(inp.plant))
    fv = inp.plant_terms.friction.viscous
    lines = [
        f"steps {inp.n_steps}",
        f"hold {inp.hold}",
        f"dt {inp.dt!r}",
        "q0 " + " ".join(repr(float(x)) for x in inp.q0),
        "v0 " + " ".join(repr(float(x)) for x in inp.v0),
        "viscous " + " ".join(repr(float(x)) for x in fv),
        "names " + " ".join(run.robot.dof_names),
    ]
    (out / "setup.txt").write_text("\n".join(lines) + "\n")
    grid, per = inp.grid, inp.grid.per_step
    rows = [",".join(repr(float(x)) for x in (*grid.q[per * k], *grid.v[per * k], *grid.a[per * k]))
            for k in range(inp.n_steps + 1)]  # fmt: skip
    (out / "desired.csv").write_text("q_des...,v_des...,a_des...\n" + "\n".join(rows) + "\n")


def build(out: Path) -> Path:
    """Compile law/ctc_law.c and plant_dynamics.c with gcc, main.cpp with g++, link: the program's path."""
    cc, cxx = shutil.which("gcc") or "cc", shutil.which("g++") or "c++"
    flags = ["-O2", "-ffp-contract=off"]
    strict = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    run = subprocess.run
    run([cc, *strict, *flags, "-c", str(out / "law" / "ctc_law.c"), "-o", str(out / "ctc_law.o")], check=True)
    run([cc, *flags, "-c", str(out / "plant_dynamics.c"), "-o", str(out / "plant_dynamics.o")], check=True)
    exe = out / "export_loop"
    run([cxx, "-std=c++17", "-Wall", "-Wextra", *flags, "-I", str(out / "law"), str(HERE / "main.cpp"),
         str(out / "ctc_law.o"), str(out / "plant_dynamics.o"), "-o", str(exe), "-lm"], check=True)  # fmt: skip
    return exe


def main(argv: list[str] | None = None) -> int:
    """Prepare, build and run the example; its table on stdout."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", help="a run spec (default: the paper's run, 2 s sampled at 1 ms)")
    parser.add_argument("--out", default="build/export_loop", help="the build folder")
    parser.add_argument("--full", action="store_true", help="also print every figure at full precision")
    args = parser.parse_args(argv)
    spec = RunSpec.load(args.config) if args.config else RunSpec().with_values(DEFAULT)
    out = Path(args.out).resolve()
    prepare(build_run(spec), out)
    exe = build(out)
    command = [str(exe), str(out / "setup.txt"), str(out / "desired.csv"), *(["--full"] if args.full else [])]
    return subprocess.run(command, check=False).returncode


if __name__ == "__main__":
    sys.exit(main())
