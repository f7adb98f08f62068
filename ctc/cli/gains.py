"""``ctc gains``: PD gains from time-domain specs of the error dynamics (eqs. 5-7), or the specs of gains."""

from __future__ import annotations

import argparse
from typing import Any

from ctc.cli.common import EXIT_OK, Warnings, add_json, add_robot_args, parse_floats, robot_of

__all__ = ["add_parser", "run"]

#: The spec pairs: (flag dests) -> library function name.
SPEC_PAIRS = {
    ("wn", "zeta"): "gains_from_wn_zeta",
    ("overshoot", "settling_time"): "gains_from_overshoot_settling",
    ("rise_time", "zeta"): "gains_from_rise_time",
    ("bandwidth", "zeta"): "gains_from_bandwidth",
    ("kp", "kd"): "response_specs",
}


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The parser of ``ctc gains``."""
    p = sub.add_parser(
        "gains",
        help="PD gains kp, kd from time-domain specs of the error dynamics (eqs. 5-7), or the specs of given gains",
        description="Each option takes one number or one per joint, comma-separated (--wn 6,7). "
        "Frequencies in rad/s (MATLAB's jointSpaceMotionModel uses Hz). Give one pair: --wn with --zeta, "
        "--overshoot with --settling-time, --rise-time with --zeta, --bandwidth with --zeta, or --kp with --kd. "
        "Rows are the robot's joints (--robot, default the paper's arm): one number is every joint's.",
    )
    add_robot_args(p, "a run spec: its robot names the rows")
    add = p.add_argument
    add("--wn", type=parse_floats, help="natural frequency [rad/s]")
    add("--zeta", type=parse_floats, help="damping ratio (> 0)")
    add("--overshoot", type=parse_floats, help="step overshoot [%%] (0 means zeta = 1)")
    add("--settling-time", type=parse_floats, help="2%% settling time [s]")
    add("--rise-time", type=parse_floats, help="10-90%% rise time [s]")
    add("--bandwidth", type=parse_floats, help="-3 dB bandwidth of the closed loop [rad/s]")
    add("--kp", type=parse_floats, help="proportional gain [1/s^2] (with --kd: print its specs)")
    add("--kd", type=parse_floats, help="derivative gain [1/s]")
    period_help = (
        "design for the sampled loop of this control period [s] (with --overshoot and --settling-time; the "
        "actuator lag and velocity estimate of --config): gains that meet the specs sampled, or an error"
    )
    add("--control-period", type=float, metavar="S", help=period_help)
    add("--delay-periods", type=int, default=None, metavar="D", help="with --control-period: the command's delay")
    add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace, warn: Warnings) -> int:
    """Print the gains and specs of the one pair given."""
    import numpy as np

    import ctc.gains as gains
    from ctc.exceptions import InvalidGain
    from ctc.runs import strict_json

    given = tuple(
        d
        for d in ("wn", "overshoot", "settling_time", "rise_time", "bandwidth", "zeta", "kp", "kd")
        if getattr(args, d) is not None
    )
    pair = next((p for p in SPEC_PAIRS if set(p) == set(given)), None)
    if pair is None:
        flags = " ".join("--" + d.replace("_", "-") for d in given) or "none"
        valid = "; ".join(" with ".join("--" + d.replace("_", "-") for d in p) for p in SPEC_PAIRS)
        raise InvalidGain("options", flags, f"give exactly one of: {valid}")
    sampled, delay = _sampled_design(args, pair)
    func = getattr(gains, SPEC_PAIRS[pair])
    result = func(*(getattr(args, d) for d in pair)) if sampled is None else sampled.gains
    specs = result if isinstance(result, gains.ResponseSpecs) else result.specs()
    robot = robot_of(args)
    warn(robot.warnings)
    if specs.kp.size not in (1, robot.nv):
        flag = next(d for d in pair if np.size(getattr(args, d)) == specs.kp.size)
        reason = f"{specs.kp.size} values for the {robot.nv} joints of {robot.name}: give one number or {robot.nv}"
        raise InvalidGain("--" + flag.replace("_", "-"), getattr(args, flag), reason)
    specs = specs.for_joints(robot.nv)
    extra = {} if sampled is None else {"sampled": _sampled_dict(args.control_period, delay, sampled, robot.nv)}
    if args.json:
        print(strict_json.dumps({"warnings": warn.collected, "joints": robot.dof_names, **specs.as_dict(), **extra}))
    else:
        print(specs.table(robot.dof_names))
        if sampled is not None:
            s = extra["sampled"]
            print(
                f"sampled loop (T = {args.control_period:g} s, {s['delay_periods']} periods of delay): overshoot "
                f"{_joined(s['overshoot_percent'])} %, settling {_joined(s['settling_time_s'])} s (the rows above "
                f"are eq. (5)'s); the continuous design's gains kp {_joined(s['continuous_kp'])}, "
                f"kd {_joined(s['continuous_kd'])}"
            )
    return EXIT_OK


def _joined(values: list[float]) -> str:
    return ", ".join(f"{x:.6g}" for x in values)


def _sampled_design(args: argparse.Namespace, pair: tuple[str, ...]) -> tuple[Any, int]:
    """The sampled-loop design of ``--control-period`` and its delay (None, 0 without it); ctc.analysis.design.

    The loop is the run of the flags' spec (its actuator lag, velocity estimate, delay unless
    ``--delay-periods``), linearised at its desired start (the gravity stiffness there).
    """
    from ctc.exceptions import InvalidConfig

    if args.control_period is None:
        if args.delay_periods is not None:
            raise InvalidConfig("--delay-periods", "a delay is of sampled control: give --control-period too")
        return None, 0
    if set(pair) != {"overshoot", "settling_time"}:
        raise InvalidConfig("--control-period", "the sampled design takes --overshoot with --settling-time")
    from ctc.analysis.design import design_sampled_gains
    from ctc.analysis.linearise import coupled_loop_of_run
    from ctc.analysis.loop import JointLoop
    from ctc.cli.common import spec_of
    from ctc.runs.run import build_run

    spec = spec_of(args).with_values({"controller.delay_periods": args.delay_periods})
    coupled = coupled_loop_of_run(build_run(spec), args.control_period)
    s = coupled.sampling
    template = JointLoop(1.0, 1.0, s.period, s.delay_periods, s.actuator_time_constant, s.velocity, s.filter_gain)
    return design_sampled_gains(args.overshoot, args.settling_time, template, coupled.stiffness), s.delay_periods


def _sampled_dict(period: float, delay: int, design: Any, nv: int) -> dict[str, Any]:
    import numpy as np

    def per_joint(x: Any) -> list[float]:
        arr = np.asarray(x, dtype=float)
        return [float(v) for v in (np.repeat(arr, nv) if arr.size == 1 else arr)]

    return {
        "control_period_s": period,
        "delay_periods": delay,
        "overshoot_percent": per_joint(design.overshoot_percent),
        "settling_time_s": per_joint(design.settling_time_s),
        "rise_time_s": per_joint(design.rise_time_s),
        "continuous_kp": per_joint(design.continuous.kp),
        "continuous_kd": per_joint(design.continuous.kd),
    }
