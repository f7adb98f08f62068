"""What the commands share: exit codes, warnings, the progress bar, argument types, and the flags of a run.

The one road from flags to a robot or a run: :func:`spec_of` (``--config``, or the defaults, with the robot flags
over it), :func:`run_spec` (also the run flags of simulate and compare), :func:`robot_of` (the spec's robot, loaded).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import warnings
from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ctc.robot import Robot
    from ctc.spec.run_spec import RunSpec

__all__ = [
    "EXIT_BROKEN_PIPE",
    "EXIT_FAIL",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "ProgressBar",
    "Warnings",
    "add_json",
    "add_robot_args",
    "add_run_args",
    "add_seed",
    "parse_floats",
    "positive_int",
    "robot_of",
    "run_spec",
    "say",
    "seed",
    "spec_of",
]

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 0, 1, 2, 130, 141


class Warnings:
    """The warnings of one command: each printed once, in ctc's format, or collected, or dropped.

    Two warnings are the same when their first clause (the text before the first ``"; "``) is: the loader's
    "mesh 'x' not found; its visuals will be skipped" and the viewer's "mesh 'x' not found; ..." are printed once.

    Args:
        command: the command's name, in every line (``ctc simulate: warning: ...``).
        quiet: drop them (``--quiet``).
        collect: keep them in :attr:`collected` instead of printing (``--json``).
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


class ProgressBar:
    """A one-line progress bar on stderr (only drawn when stderr is a terminal, or always)."""

    def __init__(self, enabled: bool, always: bool = False) -> None:
        self.enabled = enabled and (always or sys.stderr.isatty())
        self._last = -1

    def __call__(self, k: int, n: int) -> None:
        """Draw step k of n."""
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


def say(command: str, text: str) -> None:
    """A line of ``ctc COMMAND`` on stderr."""
    print(f"ctc {command}: {text}", file=sys.stderr)


# ---------------------------------------------------------------------- argument types


def positive_int(text: str) -> int:
    """A whole number > 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {value}")
    return value


def seed(text: str) -> int:
    """A random seed: a whole number >= 0 (NumPy refuses negative ones). Every ``--seed`` is read by this."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def parse_floats(text: str) -> list[float]:
    """One number or a comma-separated list of numbers ("6", "6,7.5"), one per joint.

    Only the syntax is checked here (NaN, inf or signs are left to the library, which names the spec).
    """
    try:
        return [float(item) for item in text.split(",")]  # float() refuses an empty item, allows blanks around
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or a comma-separated list of numbers, got {text!r}"
        ) from None


def _lock(text: str) -> list[str]:
    """Joint names from "--lock a,b" (blanks dropped)."""
    return [j.strip() for j in text.split(",") if j.strip()]


def _one_or_list(values: list[float] | None) -> float | list[float] | None:
    return values[0] if values is not None and len(values) == 1 else values


# ---------------------------------------------------------------------- flags


def add_seed(p: argparse.ArgumentParser, help: str, default: int | None = None) -> None:
    """The ``--seed`` flag (read by :func:`seed`)."""
    p.add_argument("--seed", type=seed, default=default, help=help)


def add_json(p: argparse.ArgumentParser) -> None:
    """The ``--json`` flag: the answer as JSON on stdout instead of a table (see :mod:`ctc.cli`)."""
    p.add_argument("--json", action="store_true", help="print JSON instead of a table (warnings in its 'warnings')")


def add_robot_args(p: argparse.ArgumentParser, config_help: str = "TOML run spec (flags override it)") -> None:
    """``--config`` and the robot flags; each defaults to None ("not given"), so the file's value stands."""
    add = p.add_argument
    add("--config", metavar="FILE", help=config_help)
    add("--robot", help="URDF file, 'two_link' (the paper's arm, default) or an example-robot-data name")
    add("--gravity", type=float, help="gravity magnitude along -z [m/s^2]")
    lock_help = "comma-separated joints to lock at their reference value (e.g. the Panda's fingers)"
    add("--lock", type=_lock, help=lock_help)
    add("--package-dir", action="append", metavar="DIR", help="a mesh package, or the folder holding it (repeatable)")
    balance_help = (
        "nudge principal moments that miss the triangle inequality by <= 1 %% (CAD round-off), with a warning"
    )
    add("--balance-inertia", action="store_true", help=balance_help)


def add_run_args(p: argparse.ArgumentParser) -> None:
    """The run flags of ``simulate`` and ``compare``: gains, time, control mode, start, engine, plant, sensor."""
    from ctc.names import ENGINES, FRICTION_COMPENSATIONS, FRICTION_STEPS

    add = p.add_argument
    add("--kp", type=parse_floats, help="K_p [1/s^2]: one number or one per joint (40,40)")
    add("--kd", type=parse_floats, help="K_d [1/s]: one number or one per joint")
    add("--wn", type=parse_floats, help="natural frequency [rad/s] (with --zeta; eq. 6)")
    add("--zeta", type=parse_floats, help="damping ratio (with --wn, --rise-time or --bandwidth)")
    add("--overshoot", type=parse_floats, help="step overshoot [%%] (with --settling-time; as ctc gains)")
    add("--settling-time", type=parse_floats, metavar="S", help="2%% settling time [s] (with --overshoot)")
    add("--rise-time", type=parse_floats, metavar="S", help="10-90%% rise time [s] (with --zeta)")
    add("--bandwidth", type=parse_floats, metavar="RAD_S", help="-3 dB bandwidth [rad/s] (with --zeta)")
    add("--duration", type=float, help="simulated time [s] (default 10)")
    add("--dt", type=float, help="RK4 step [s] (default 0.001)")
    add("--control-period", type=float, metavar="S", help="sampled control with this period [s]")
    add("--initial-error", type=float, metavar="RAD", help="start off the trajectory by RAD on every joint")
    add("--trajectory", metavar="FILE", help="desired motion: a TOML [trajectory] table or a .csv/.parquet data file")
    engine_help = (
        "closed loop in the compiled kernel, the kernel on the model's generated C dynamics (compiled once per "
        "model), or Python (default auto: built-in controllers on generated dynamics where they compile, else "
        "on the kernel)"
    )
    add("--engine", choices=ENGINES, help=engine_help)
    limits_help = "run a desired motion outside the joint limits (warn, not refuse)"
    add("--allow-limits", action="store_true", default=None, help=limits_help)
    add("--payload", action="append", metavar="MASS@LINK[:x,y,z]", help="a point mass [kg] on a link (repeatable)")
    add("--viscous", type=parse_floats, help="plant viscous friction F_v [N m s/rad]: one number or one per joint")
    add("--coulomb", type=parse_floats, help="plant dry friction F_c [N m] (F_c tanh(v/eps)): one or per joint")
    add("--coulomb-smoothing", type=float, metavar="EPS", help="eps [rad/s] of the dry friction's tanh (default 1e-3)")
    add("--friction-step", choices=FRICTION_STEPS, help="plant friction: RK4 sub-steps near reversals, or implicit")
    add("--disturbance", type=parse_floats, metavar="VALUE", help="a constant disturbance tau_d [N m] (eq. 1)")
    add("--torque-limit", metavar="urdf|N", help="clamp the applied torque: 'urdf' (effort limits) or values [N m]")
    add("--position-noise", type=parse_floats, metavar="STD", help="sensor position noise std [rad]")
    add("--delay-periods", type=int, help="apply each command this many control periods later")
    add("--friction-compensation", choices=FRICTION_COMPENSATIONS, help="what the controller adds of its friction")
    add_seed(p, "seed of the plant's and the sensor's random terms (default 0)")


# ---------------------------------------------------------------------- flags to a spec and a robot


def _robot_values(args: argparse.Namespace) -> dict[str, object]:
    """The robot flags as dotted spec paths (None: not given)."""
    return {
        "robot.source": args.robot,
        "robot.gravity": args.gravity,
        "robot.lock": args.lock,
        "robot.package_dirs": args.package_dir,
        "robot.balance_inertia": args.balance_inertia or None,
    }


def spec_of(args: argparse.Namespace) -> RunSpec:
    """The ``--config`` spec (or the defaults) with the robot flags over it."""
    from ctc.spec.run_spec import RunSpec

    spec = RunSpec.load(args.config) if args.config else RunSpec()
    return spec.with_values(_robot_values(args))


def robot_of(args: argparse.Namespace) -> Robot:
    """The robot of the flags (over ``--config``'s ``[robot]``), loaded."""
    return spec_of(args).robot.load()


def _torque_limit(text: str | None) -> object:
    if text is None or text == "urdf":
        return text
    try:
        return _one_or_list(parse_floats(text))
    except argparse.ArgumentTypeError as err:
        from ctc.exceptions import InvalidConfig

        raise InvalidConfig("plant.torque_limit", f"expected 'urdf' or numbers: {err}") from None


def run_spec(args: argparse.Namespace) -> RunSpec:
    """The ``--config`` spec (or the defaults) with the robot and run flags the user gave over it, by dotted path."""
    from ctc.plant.disturbance import Disturbance
    from ctc.plant.payload import parse_payload_flag
    from ctc.trajectories.flag import trajectory_file

    d = args.disturbance
    values = {
        "controller.kind": args.controller,
        "controller.kp": _one_or_list(args.kp),
        "controller.kd": _one_or_list(args.kd),
        "controller.wn": _one_or_list(args.wn),
        "controller.zeta": _one_or_list(args.zeta),
        "controller.overshoot": _one_or_list(args.overshoot),
        "controller.settling_time": _one_or_list(args.settling_time),
        "controller.rise_time": _one_or_list(args.rise_time),
        "controller.bandwidth": _one_or_list(args.bandwidth),
        "controller.delay_periods": args.delay_periods,
        "controller.friction_compensation": args.friction_compensation,
        "simulation.duration": args.duration,
        "simulation.dt": args.dt,
        "simulation.control_period": args.control_period,
        "simulation.initial_error": args.initial_error,
        "simulation.allow_limits": args.allow_limits,
        "simulation.engine": args.engine,
        "simulation.seed": args.seed,
        "plant.viscous": _one_or_list(args.viscous),
        "plant.coulomb": _one_or_list(args.coulomb),
        "plant.coulomb_smoothing": args.coulomb_smoothing,
        "plant.friction_step": args.friction_step,
        "plant.payload": [parse_payload_flag(text) for text in args.payload] if args.payload else None,
        "plant.disturbance": None if d is None else [Disturbance("constant", value=d[0] if len(d) == 1 else tuple(d))],
        "plant.torque_limit": _torque_limit(args.torque_limit),
        "sensor.position_noise": _one_or_list(args.position_noise),
        "trajectory": trajectory_file(args.trajectory),
    }
    return spec_of(args).with_values(values)
