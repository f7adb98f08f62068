"""The ``ctc`` command: a thin layer that parses, calls the library, prints and writes.

Exit codes: 0 success, 1 a check or run that failed on its own terms (a diverged
run: its partial record is written), 2 bad input (any :class:`ctc.exceptions.CtcError`,
printed as one line, no traceback), 130 interrupted by Ctrl-C or SIGTERM (what was done is written).

Warnings (the robot's, the run's, and Python warnings raised meanwhile) are printed once each
as ``ctc COMMAND: warning: ...`` on stderr, none with ``--quiet``. ``ctc check --json`` puts
them in the JSON's ``warnings`` list instead, and on exit 2 prints ``{"error": ..., "exit_code": 2,
"warnings": [...]}`` on stdout besides the one error line on stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from ctc.exceptions import CtcError

if TYPE_CHECKING:
    from ctc.runs.config import RunConfig

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def _parse_lock(text: str) -> list[str]:
    """Joint names from "--lock a,b" (blanks dropped)."""
    return [j.strip() for j in text.split(",") if j.strip()]


def _add_robot_args(p: argparse.ArgumentParser) -> None:
    """The robot flags; each defaults to None ("not given"), so a config file's value stands."""
    add = p.add_argument
    add("--robot", help="URDF file, 'two_link' (the paper's arm, default) or an example-robot-data name")
    add("--gravity", type=float, help="gravity magnitude along -z [m/s^2]")
    lock_help = "comma-separated joints to lock at their reference value (e.g. the Panda's fingers)"
    add("--lock", type=_parse_lock, help=lock_help)
    add("--package-dir", action="append", metavar="DIR", help="folder searched for package:// mesh paths (repeatable)")
    balance_help = (
        "nudge principal moments that miss the triangle inequality by <= 1 %% (CAD round-off), with a warning"
    )
    add("--balance-inertia", action="store_true", help=balance_help)


class Warnings:
    """The warnings of one command: each printed once, in ctc's format, or collected, or dropped.

    Two warnings are the same when their first clause (the text before the first ``"; "``) is:
    the loader's "mesh 'x' not found; its visuals will be skipped" and the viewer's "mesh 'x' not
    found; the viewer shows that link without it" are one warning, printed once.

    Args:
        command: the command's name, in every line (``ctc simulate: warning: ...``).
        quiet: drop them (``--quiet``).
        collect: keep them in :attr:`collected` instead of printing (``ctc check --json``).
    """

    def __init__(self, command: str, *, quiet: bool = False, collect: bool = False) -> None:
        self.command, self.quiet, self.collect = command, quiet, collect
        self.collected: list[str] = []
        self._seen: set[str] = set()

    def __call__(self, messages: Iterable[str]) -> None:
        """Report these warnings (those already reported are skipped)."""
        for text in messages:
            key = text.split("; ", 1)[0]
            if key in self._seen:
                continue
            self._seen.add(key)
            if self.collect:
                self.collected.append(text)
            elif not self.quiet:
                print(f"ctc {self.command}: warning: {text}", file=sys.stderr)

    @contextlib.contextmanager
    def capturing(self) -> Iterator[None]:
        """Inside the block, Python warnings that the filters let through are reported here."""

        def show(message: Warning | str, category: type[Warning], *args: Any, **kwargs: Any) -> None:
            kind = "" if issubclass(category, UserWarning) else f" ({category.__name__})"
            self([f"{message}{kind}"])

        with warnings.catch_warnings():
            warnings.showwarning = show
            yield


def _cmd_check(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.checks.suite import check_robot
    from ctc.robot import TWO_LINK, load_robot
    from ctc.runs import strict_json
    from ctc.runs.run import check_gravity

    plant = None
    if args.config:
        from ctc.runs.config import load_config
        from ctc.runs.run import build_run

        cfg = load_config(args.config).override(
            source=args.robot, gravity=args.gravity, lock=args.lock, package_dirs=args.package_dir,
            balance_inertia=args.balance_inertia or None,
        )  # fmt: skip
        run = build_run(cfg)
        robot, plant = run.robot, run.plant
    else:
        robot = load_robot(
            args.robot or TWO_LINK, gravity=args.gravity, lock=args.lock or (), package_dirs=args.package_dir or (),
            balance_inertia=args.balance_inertia,
        )  # fmt: skip
    warn(robot.warnings)
    check_gravity(robot, args.gravity)
    report = check_robot(
        robot, samples=args.samples, seed=args.seed, paper_params=args.paper_params or None, plant=plant
    )
    if args.symbolic:
        from ctc.symbolic.check import symbolic_rows

        report.rows.extend(symbolic_rows(robot, samples=args.samples or 500, seed=args.seed, timeout=args.timeout))
    if args.json:
        print(strict_json.dumps({"warnings": warn.collected, **report.to_dict()}, indent=2))
    else:
        print(report.table())
    return EXIT_OK if report.passed else EXIT_FAIL


def _one_or_list(values: list[float] | None) -> float | list[float] | None:
    return values[0] if values is not None and len(values) == 1 else values


class _ProgressBar:
    """A one-line progress bar on stderr (only drawn when stderr is a terminal)."""

    def __init__(self, enabled: bool, always: bool = False) -> None:
        self.enabled = enabled and (always or sys.stderr.isatty())
        self._last = -1

    def __call__(self, k: int, n: int) -> None:
        if not self.enabled:
            return
        pct = int(100 * k / max(n, 1))
        if pct != self._last:
            self._last = pct
            bar = "#" * (pct // 4)
            sys.stderr.write(f"\rsimulating [{bar:<25}] {pct:3d}% ({k}/{n} steps)")
            if k >= n:
                sys.stderr.write("\n")
            sys.stderr.flush()


def _run_config(args: argparse.Namespace) -> RunConfig:
    """The --config file (or the defaults) with the flags the user gave over it."""
    from ctc.runs.config import RunConfig, load_config

    cfg = load_config(args.config) if args.config else RunConfig()
    return cfg.override(
        source=args.robot,
        gravity=args.gravity,
        lock=args.lock,
        package_dirs=args.package_dir,
        balance_inertia=args.balance_inertia or None,
        kind=args.controller,
        kp=_one_or_list(args.kp),
        kd=_one_or_list(args.kd),
        wn=_one_or_list(args.wn),
        zeta=_one_or_list(args.zeta),
        duration=args.duration,
        dt=args.dt,
        control_period=args.control_period,
        initial_error=args.initial_error,
        allow_limits=args.allow_limits,
        engine=args.engine,
        **_plant_flags(cfg, args),
    )


def _plant_flags(cfg: RunConfig, args: argparse.Namespace) -> dict[str, object]:
    """The [plant], [sensor] and controller settings of the plant flags given, over the config's tables."""
    plant, sensor = dict(cfg.plant or {}), dict(cfg.sensor or {})
    for flag, key in (("viscous", "viscous"), ("coulomb", "coulomb")):
        if getattr(args, flag) is not None:
            plant[key] = _one_or_list(getattr(args, flag))
    if args.payload:
        from ctc.plant.payload import parse_payload_flag

        plant["payload"] = [parse_payload_flag(text).to_dict() for text in args.payload]
    if args.disturbance is not None:
        plant["disturbance"] = {"kind": "constant", "value": _one_or_list(args.disturbance)}
    if args.torque_limit is not None:
        plant["torque_limit"] = (
            "urdf" if args.torque_limit == "urdf" else _one_or_list(_parse_floats(args.torque_limit))
        )
    if args.position_noise is not None:
        sensor["position_noise"] = _one_or_list(args.position_noise)
    return {
        "plant": plant or None,
        "sensor": sensor or None,
        "delay_periods": args.delay_periods,
        "friction_compensation": args.friction_compensation,
        "seed": args.seed,
    }


def _cmd_simulate(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.runs.run import build_run
    from ctc.runs.saved import simulate_to_folder
    from ctc.runs.summary import summary_line, summary_table

    if args.view:
        from ctc.runs.targets import require

        require("animation", "leave out --view")
    run = build_run(_run_config(args))
    warn(run.robot.warnings)
    warn(run.stability_warnings())
    bar = _ProgressBar(not args.quiet, args.progress)
    done = simulate_to_folder(
        run, args.out, progress=bar, figures=not args.no_figures, html=args.html, rate=args.rate, force=args.force,
        record=args.record, record_every=args.record_every,
    )  # fmt: skip
    result, written = done.result, done.written
    note = result.info.get("engine_note")
    warn([note] if note else [])
    limits = result.info.get("limit_warnings", ())
    warn(f"desired motion outside the limits (--allow-limits): {w}" for w in limits)
    warn(result.info.get("limit_exceedances", ()))
    warn(written.warnings)
    status = EXIT_OK if done.diverged is None else EXIT_FAIL
    if written.ctrl_c_held and result.status != "interrupted":
        _say(f"interrupted while writing the results; finished writing them first, in {written.folder}")
        status = EXIT_INTERRUPTED
    if done.diverged is not None:
        _say(f"error: {done.diverged}; partial record in {written.folder}")
    if result.status == "interrupted":
        where = f"t = {result.t[-1]:.4g} s" if len(result.t) else "the start"
        _say(f"interrupted at {where}; partial record in {written.folder}")
        status = EXIT_INTERRUPTED
    if not args.quiet:
        if written.summary["max_abs_error_rad"] is not None:
            print(summary_table(written.summary, result.v_names))
        print(summary_line(written.summary))
        print("wrote " + ", ".join(str(p) for p in written.files))
    if args.view and len(result.t):
        from ctc.viz.viewer import view_arrays

        view_arrays(run.robot, result.t, result.q, result.q_des, live=True, rate=args.rate)
    return status


def _cmd_compare(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.compare import compare_run, parse_controllers, write_comparison
    from ctc.runs.run import build_run

    kinds = parse_controllers(args.controllers)
    run = build_run(_run_config(args))
    warn(run.robot.warnings)
    comparison = compare_run(run, kinds)
    written = write_comparison(args.out, comparison, figures=not args.no_figures, force=args.force)
    print(comparison.table())
    print("wrote " + ", ".join(str(p) for p in written))
    return EXIT_OK if all(s == "completed" for s in comparison.statuses.values()) else EXIT_FAIL


def _robot_of(args: argparse.Namespace):
    from ctc.robot import TWO_LINK, load_robot

    return load_robot(
        args.robot or TWO_LINK, gravity=args.gravity, lock=args.lock or (), package_dirs=args.package_dir or (),
        balance_inertia=args.balance_inertia,
    )  # fmt: skip


def _cmd_derive(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.symbolic.derive import derive

    robot = _robot_of(args)
    warn(robot.warnings)
    derivation = derive(robot, numeric=args.numeric, timeout=args.timeout)
    if args.out:
        for path in derivation.write(args.format, args.out):
            print(f"wrote {path}")
    else:
        print(derivation.text(args.format))
    return EXIT_OK


def _cmd_identify(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.identification.data import parse_columns
    from ctc.identification.output import identify_to_folder, summary_text

    robot = _robot_of(args)
    warn(robot.warnings)
    options: dict[str, object] = {"method": args.method, "consistent": not args.no_consistent}
    for key, value in (
        ("friction", args.friction),
        ("cutoff_hz", args.cutoff),
        ("coulomb_smoothing", args.coulomb_smoothing),
    ):
        if value is not None:
            options[key] = value
    if args.columns:
        options["columns"] = parse_columns(args.columns)
    ident, validation = identify_to_folder(
        args.source, robot, args.out, validate=args.validate, figures=not args.no_figures, force=args.force, **options
    )
    print(summary_text(ident, validation))
    return EXIT_OK


def _cmd_excite(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.identification.output import excitation_summary_text, excite_to_folder

    robot = _robot_of(args)
    warn(robot.warnings)
    exc = excite_to_folder(
        robot, args.out, harmonics=args.harmonics, period=args.period, seed=args.seed, figures=not args.no_figures,
        force=args.force,
    )  # fmt: skip
    print(excitation_summary_text(exc))
    return EXIT_OK


def _add_analysis_parsers(sub: argparse._SubParsersAction) -> None:
    """Ctc compare, derive, identify, excite."""
    from ctc.controller import CONTROLLERS

    p = sub.add_parser("compare", help="several controllers on the same plant, trajectory and sensor, side by side")
    _add_robot_args(p)
    add = p.add_argument
    add("--controllers", default="ctc,feedforward,pd_gravity,pd", help=f"comma-separated, of {', '.join(CONTROLLERS)}")
    add("--config", metavar="FILE", help="TOML run configuration (flags override it)")
    add("--out", default="compare", metavar="DIR", help="output folder (default compare/)")
    for flag in ("--kp", "--kd", "--wn", "--zeta"):
        add(flag, type=_parse_floats, help="gains as for ctc simulate")
    add("--duration", type=float, help="simulated time [s]")
    add("--dt", type=float, help="RK4 step [s]")
    add("--control-period", type=float, metavar="S", help="sampled control with this period [s]")
    add("--initial-error", type=float, metavar="RAD", help="start off the trajectory by RAD on every joint")
    _add_plant_args(p)
    add("--no-figures", action="store_true", help="write compare.json only")
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=_cmd_compare, controller=None, engine=None, allow_limits=None)

    p = sub.add_parser("derive", help="M, C, G and the regressor of a URDF, derived symbolically (sympy)")
    _add_robot_args(p)
    add = p.add_argument
    add("--numeric", action="store_true", help="the URDF's numbers in place of the parameter symbols")
    add("--format", choices=("markdown", "latex", "python", "c"), default="markdown", help="output (default markdown)")
    add("--out", metavar="FILE", help="write to FILE (c: FILE.c and FILE.h) instead of printing")
    add("--timeout", type=float, default=60.0, help="stop a derivation that runs longer [s] (default 60)")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=_cmd_derive)

    p = sub.add_parser("identify", help="identify the robot's base parameters (and friction) from a run or a CSV")
    p.add_argument("source", metavar="RUN_DIR_OR_CSV", help="a ctc run folder, or a CSV of time, positions, torques")
    _add_robot_args(p)
    add = p.add_argument
    add("--out", required=True, metavar="DIR", help="output folder")
    add("--friction", help="friction columns: comma-separated of viscous, coulomb, offset")
    add("--method", choices=("ols", "wls"), default="ols", help="least squares (default ols)")
    add("--validate", metavar="OTHER_RUN", help="torque prediction on a run not used for fitting")
    add("--columns", help="CSV column mapping, e.g. q=enc_{},tau=cur_{},t=stamp")
    add("--cutoff", type=float, metavar="HZ", help="low-pass cut-off of the differentiation filter")
    add("--coulomb-smoothing", type=float, metavar="EPS", help="ε of the Coulomb column tanh(v/ε) (0: sign)")
    add("--no-consistent", action="store_true", help="skip the physically consistent fit")
    add("--no-figures", action="store_true", help="write identified.json and identified.urdf only")
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=_cmd_identify)

    p = sub.add_parser("excite", help="an excitation trajectory (Fourier series) optimised for identification")
    _add_robot_args(p)
    add = p.add_argument
    add("--out", required=True, metavar="DIR", help="output folder")
    add("--harmonics", type=_positive_int, default=5, help="harmonics of the series (default 5)")
    add("--period", type=float, default=10.0, help="period of the series [s] (default 10)")
    add("--seed", type=_seed, default=0, help="seed of the optimiser's starts (default 0)")
    add("--no-figures", action="store_true", help="write excitation.toml and excitation.json only")
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    add("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=_cmd_excite)


def _say(text: str) -> None:
    """A line of ``ctc simulate`` on stderr."""
    print(f"ctc simulate: {text}", file=sys.stderr)


def _cmd_view(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.runs.saved import load_run

    saved = load_run(args.result_dir)
    warn(saved.robot.warnings)
    if args.html is not None:
        print(f"animation written to {saved.write_html(args.html, rate=args.rate)}")
    if args.html is None or args.live:
        saved.view(live=True, rate=args.rate)
    return EXIT_OK


def _cmd_robots(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.robot import available_robots
    from ctc.runs import strict_json

    robots = available_robots()
    if args.json:
        print(strict_json.dumps(robots, indent=2))
        return EXIT_OK
    print(f"{'name':<28} {'nq':>4} {'nv':>4}  source")
    for r in robots:
        print(f"{r['name']:<28} {r['nq']:>4} {r['nv']:>4}  {r['source']}")
    print(f"{len(robots)} robots load here by name (--robot NAME); any URDF file loads by path")
    return EXIT_OK


def _cmd_bench(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.bench.suite import format_table, run_benchmark
    from ctc.runs import strict_json

    progress = None if args.quiet else (lambda text: print(f"ctc bench: {text}", file=sys.stderr))
    report = run_benchmark(quick=args.quick, threads=args.threads, progress=progress)
    print(format_table(report))
    if args.json:
        try:
            Path(args.json).write_text(strict_json.dumps(report, indent=2) + "\n")
        except OSError as err:
            raise CtcError(f"cannot write {args.json}: {err}") from err
        print(f"wrote {args.json}")
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace, warn: Warnings) -> int:
    from ctc.sweep import replay, sweep

    if args.replay is not None:
        done = replay(args.spec, args.replay, args.out, figures=not args.no_figures, force=args.force)
        if not args.quiet:
            print(f"case {done.case.id} (index {done.case.index}): {done.case.values}, status {done.result.status}")
            if done.written is not None:
                print("wrote " + ", ".join(str(p) for p in done.written.files))
        return EXIT_OK if done.diverged is None else EXIT_FAIL
    try:
        result = sweep(
            args.spec, args.out, args.executor, workers=args.workers, scheduler=args.scheduler, force=args.force,
            progress=not args.quiet, figures=not args.no_figures,
        )  # fmt: skip
    except KeyboardInterrupt:
        print(f"ctc sweep: interrupted; the cases done are in {args.out}: the same command resumes", file=sys.stderr)
        return EXIT_INTERRUPTED
    if not args.quiet:
        counts, best = result.counts, result.best
        print(f"{result.summary['cases']} cases: " + ", ".join(f"{n} {s}" for s, n in counts.items()))
        if best is not None:
            values = ", ".join(f"{k} = {best[k]!r}" for k in result.spec.keys)
            print(f"best ({result.summary['criterion']['meaning']}): {best['id']}, {values}: {best['value']:.4g}")
        print("wrote " + ", ".join(str(p) for p in result.files))
    return EXIT_OK


def _add_sweep_parser(sub: argparse._SubParsersAction) -> None:
    from ctc.sweep.executors import EXECUTORS

    p = sub.add_parser("sweep", help="many runs of a config: a grid, random or Latin-hypercube sweep of its settings")
    add = p.add_argument
    add("spec", metavar="SPEC.toml", help="the sweep spec: base config, overrides, [sweep] kind and axes")
    add("--out", default="sweep", metavar="DIR", help="the sweep's folder (default sweep/); with --replay, the run's")
    add("--executor", choices=EXECUTORS, default="threads", help="where the cases run (default threads)")
    add("--scheduler", metavar="tcp://HOST:PORT", help="an existing dask cluster (--executor dask)")
    add("--workers", type=_positive_int, help="threads, processes or LocalCluster workers (default: all cores)")
    add("--replay", metavar="CASE", help="run one case (id, unique id prefix or index) and write its run folder")
    add("--force", action="store_true", help="start anew a folder of another spec (or of foreign files)")
    add("--no-figures", action="store_true", help="no heat map / CDF / scatter figures")
    add("--quiet", action="store_true", help="no progress, no summary, no warnings")
    p.set_defaults(func=_cmd_sweep)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {value}")
    return value


def _seed(text: str) -> int:
    """A random seed: a whole number >= 0 (NumPy refuses negative ones)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def _parse_floats(text: str) -> list[float]:
    """One number or a comma-separated list of numbers ("6", "6,7.5"), one per joint.

    Only the syntax is checked here (NaN, inf or signs are left to the library, which names the spec).
    """
    try:
        return [float(item) for item in text.split(",")]  # float() refuses an empty item, allows blanks around
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or a comma-separated list of numbers, got {text!r}"
        ) from None


#: The spec pairs of ``ctc gains``: (flag dests) -> library function name.
_GAIN_SPECS = {
    ("wn", "zeta"): "gains_from_wn_zeta",
    ("overshoot", "settling_time"): "gains_from_overshoot_settling",
    ("rise_time", "zeta"): "gains_from_rise_time",
    ("bandwidth", "zeta"): "gains_from_bandwidth",
    ("kp", "kd"): "response_specs",
}


def _cmd_gains(args: argparse.Namespace, warn: Warnings) -> int:
    import ctc.gains as gains
    from ctc.exceptions import InvalidGain
    from ctc.runs import strict_json

    given = tuple(
        d
        for d in ("wn", "overshoot", "settling_time", "rise_time", "bandwidth", "zeta", "kp", "kd")
        if getattr(args, d) is not None
    )
    pair = next((p for p in _GAIN_SPECS if set(p) == set(given)), None)
    if pair is None:
        flags = " ".join("--" + d.replace("_", "-") for d in given) or "none"
        valid = "; ".join(" with ".join("--" + d.replace("_", "-") for d in p) for p in _GAIN_SPECS)
        raise InvalidGain("options", flags, f"give exactly one of: {valid}")
    func = getattr(gains, _GAIN_SPECS[pair])
    result = func(*(getattr(args, d) for d in pair))
    specs = result if isinstance(result, gains.ResponseSpecs) else result.specs()
    print(strict_json.dumps(specs.as_dict()) if args.json else specs.table())
    return EXIT_OK


def _add_gains_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "gains",
        help="PD gains kp, kd from time-domain specs of the error dynamics (eqs. 5-7), or the specs of given gains",
        description="Each option takes one number or one per joint, comma-separated (--wn 6,7). "
        "Frequencies in rad/s (MATLAB's jointSpaceMotionModel uses Hz). Give one pair: --wn with --zeta, "
        "--overshoot with --settling-time, --rise-time with --zeta, --bandwidth with --zeta, or --kp with --kd.",
    )
    add = p.add_argument
    add("--wn", type=_parse_floats, help="natural frequency [rad/s]")
    add("--zeta", type=_parse_floats, help="damping ratio (> 0)")
    add("--overshoot", type=_parse_floats, help="step overshoot [%%] (0 means zeta = 1)")
    add("--settling-time", type=_parse_floats, help="2%% settling time [s]")
    add("--rise-time", type=_parse_floats, help="10-90%% rise time [s]")
    add("--bandwidth", type=_parse_floats, help="-3 dB bandwidth of the closed loop [rad/s]")
    add("--kp", type=_parse_floats, help="proportional gain [1/s^2] (with --kd: print its specs)")
    add("--kd", type=_parse_floats, help="derivative gain [1/s]")
    add("--json", action="store_true", help="print JSON (lists per joint) instead of a table")
    p.set_defaults(func=_cmd_gains)


def _add_plant_args(p: argparse.ArgumentParser) -> None:
    """The flags of the plant of eq. (1), the sensor and the controller's friction compensation and delay."""
    from ctc.names import FRICTION_COMPENSATIONS

    add = p.add_argument
    add("--payload", action="append", metavar="MASS@LINK[:x,y,z]", help="a point mass [kg] on a link (repeatable)")
    add("--viscous", type=_parse_floats, help="plant viscous friction F_v [N m s/rad]: one number or one per joint")
    add("--coulomb", type=_parse_floats, help="plant dry friction F_c [N m] (F_c tanh(v/eps)): one or per joint")
    add("--disturbance", type=_parse_floats, metavar="VALUE", help="a constant disturbance tau_d [N m] (eq. 1)")
    add("--torque-limit", metavar="urdf|N", help="clamp the applied torque: 'urdf' (effort limits) or values [N m]")
    add("--position-noise", type=_parse_floats, metavar="STD", help="sensor position noise std [rad]")
    add("--delay-periods", type=int, help="apply each command this many control periods later")
    add("--friction-compensation", choices=FRICTION_COMPENSATIONS, help="what the controller adds of its friction")
    add("--seed", type=int, help="seed of the plant's and the sensor's random terms (default 0)")


def _add_simulate_parser(sub: argparse._SubParsersAction) -> None:
    from ctc.controller import CONTROLLERS
    from ctc.names import ENGINES
    from ctc.record.files import RECORD_FORMATS

    p = sub.add_parser("simulate", help="simulate the closed loop (default: the paper's run) and write results")
    _add_robot_args(p)
    add = p.add_argument  # a setting a config file can hold defaults to None: the file's value stands
    add("--config", metavar="FILE", help="TOML run configuration (flags override it)")
    add("--out", default="results", metavar="DIR", help="output folder (default results/)")
    add("--controller", choices=sorted(CONTROLLERS), help="controller (default ctc)")
    add("--kp", type=_parse_floats, help="K_p [1/s^2]: one number or one per joint (40,40)")
    add("--kd", type=_parse_floats, help="K_d [1/s]: one number or one per joint")
    add("--wn", type=_parse_floats, help="natural frequency [rad/s] (with --zeta; eq. 6)")
    add("--zeta", type=_parse_floats, help="damping ratio (with --wn)")
    add("--duration", type=float, help="simulated time [s] (default 10)")
    add("--dt", type=float, help="RK4 step [s] (default 0.001)")
    add("--control-period", type=float, metavar="S", help="sampled control with this period [s]")
    add("--initial-error", type=float, metavar="RAD", help="start off the trajectory by RAD on every joint")
    engine_help = (
        "closed loop in the compiled kernel, the kernel on the model's generated C dynamics (compiled once per "
        "model), or Python (default auto: built-in controllers on generated dynamics where they compile, else "
        "on the kernel)"
    )
    add("--engine", choices=ENGINES, help=engine_help)
    _add_plant_args(p)
    add("--no-figures", action="store_true", help="write data only (scripted use)")
    record_help = "record file format: parquet (default: pandas, MATLAB, polars read it), csv (text, ~50x slower), npz"
    add("--record", choices=RECORD_FORMATS, default=RECORD_FORMATS[0], help=record_help)
    add("--record-every", type=_positive_int, default=1, metavar="N", help="record every N-th step (long runs)")
    add("--html", metavar="FILE", help="also write the meshcat animation as one self-contained HTML file")
    add("--view", action="store_true", help="then show the run in a local meshcat viewer (Enter to stop)")
    add("--rate", type=float, default=1.0, help="playback speed of --view/--html (default 1: true speed)")
    add("--force", action="store_true", help="write into a folder that holds files ctc did not write")
    limits_help = "run a desired motion outside the joint limits (warn, not refuse)"
    add("--allow-limits", action="store_true", default=None, help=limits_help)
    add("--quiet", action="store_true", help="no progress bar, no summary, no warnings")
    add("--progress", action="store_true", help="draw the progress bar even when stderr is not a terminal")
    p.set_defaults(func=_cmd_simulate)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ctc`` command."""
    from ctc.version import __version__

    parser = _Parser(prog="ctc", description="Computed-torque control of robot manipulators.")
    parser.add_argument("--version", action="version", version=f"ctc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("check", help="check the robot's dynamics: Sec. 2 properties (and the closed form)")
    _add_robot_args(p)
    add = p.add_argument
    samples_help = "number of sampled states (default 500 for the properties, 1000 for the closed form)"
    add("--samples", type=_positive_int, help=samples_help)
    add("--seed", type=_seed, default=0, help="random seed, a whole number >= 0 (default 0)")
    paper_help = "also compare with the paper's closed form and Table 1 (default for 'two_link')"
    add("--paper-params", action="store_true", help=paper_help)
    add("--json", action="store_true", help="print JSON instead of a table (warnings in its 'warnings' list)")
    add("--quiet", action="store_true", help="no warnings on stderr")
    add("--config", metavar="FILE", help="a run config: its robot, and the (2.4), (2.6) rows of its [plant]")
    add("--symbolic", action="store_true", help="also derive M, C, G, Y symbolically (sympy) and compare")
    add("--timeout", type=float, default=60.0, help="of the symbolic derivation [s] (default 60)")
    p.set_defaults(func=_cmd_check)
    _add_gains_parser(sub)

    _add_simulate_parser(sub)
    _add_analysis_parsers(sub)
    _add_sweep_parser(sub)

    p = sub.add_parser("view", help="replay a saved run in meshcat (live), or write it as an HTML animation")
    p.add_argument("result_dir", metavar="RESULT_DIR", help="a folder written by ctc simulate")
    p.add_argument("--html", metavar="FILE", help="write the animation as one self-contained HTML file (no server)")
    p.add_argument("--live", action="store_true", help="with --html, also show it live")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed (default 1: true speed)")
    p.add_argument("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=_cmd_view)

    p = sub.add_parser("robots", help="list the robot names that load here (slow: loads each one)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=_cmd_robots)

    p = sub.add_parser("bench", help="benchmark: controller step, paper run vs a plain loop and MuJoCo, batch, memory")
    p.add_argument("--json", metavar="FILE", help="also write the report as JSON")
    p.add_argument("--quick", action="store_true", help="tiny sizes (seconds; checks the keys, not the speed)")
    p.add_argument("--threads", type=_positive_int, default=2, help="batch threads besides 1 and 2 (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=_cmd_bench)
    return parser


class _UsageError(Exception):
    """An argparse error, raised instead of exiting so that ``main`` can also answer in JSON."""

    def __init__(self, parser: argparse.ArgumentParser, message: str) -> None:
        super().__init__(message)
        self.parser, self.message = parser, message


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors reach :func:`main` (its sub-parsers are of this class too)."""

    def error(self, message: str) -> NoReturn:
        """Raise the usage error (``main`` prints it as argparse does and exits with 2)."""
        raise _UsageError(self, message)


def _json_errors(argv: Sequence[str]) -> bool:
    """Whether errors are also printed as JSON: ``ctc check --json``."""
    return bool(argv) and argv[0] == "check" and "--json" in argv


def _json_error(message: str, code: int, warn: Warnings | None = None) -> None:
    from ctc.runs import strict_json

    print(strict_json.dumps({"error": message, "exit_code": code, "warnings": warn.collected if warn else []}))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ctc`` command; return its exit code.

    SIGTERM is taken as Ctrl-C while the command runs (exit 130, what was done is written).

    Raises:
        SystemExit: 2 for a command line that argparse refuses (usage and one error line on stderr;
            with ``ctc check --json`` also the JSON error on stdout), 0 after ``--help``/``--version``.
    """
    from ctc.runs.interrupts import sigterm_as_ctrl_c

    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as err:
        err.parser.print_usage(sys.stderr)
        print(f"{err.parser.prog}: error: {err.message}", file=sys.stderr)
        if _json_errors(argv):
            _json_error(f"{err.parser.prog}: {err.message}", EXIT_USAGE)
        raise SystemExit(EXIT_USAGE) from None
    func: Callable[[argparse.Namespace, Warnings], int] = args.func
    as_json = args.command == "check" and args.json
    warn = Warnings(args.command, quiet=getattr(args, "quiet", False), collect=as_json)
    try:
        with sigterm_as_ctrl_c(), warn.capturing():
            return func(args, warn)
    except CtcError as err:
        print(f"ctc {args.command}: error: {err}", file=sys.stderr)
        if as_json:
            _json_error(str(err), EXIT_USAGE, warn)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"ctc {args.command}: interrupted", file=sys.stderr)
        if as_json:
            _json_error("interrupted", EXIT_INTERRUPTED, warn)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
