"""The ``[controller]`` section of a run spec: the law's kind, its gains, its model and its compensation.

::

    [controller]
    kind = "ctc"                 # "ctc", "feedforward", "pd", "pd_gravity" or "adaptive"
    kp = 40.0                    # [1/s²]: one number, one per joint, or an nv×nv matrix
    kd = 12.6                    # [1/s]
    # or, instead of kp/kd, one pair of time-domain specs of eq. (5) (as ``ctc gains``):
    #   wn = 6.3246 [rad/s] with zeta = 1.0 (eq. 6); overshoot = 5.0 [%] with settling_time = 0.8 [s];
    #   rise_time = 0.3 [s] with zeta; bandwidth = 4.0 [rad/s] with zeta
    model = "nominal"            # the robot as loaded, or a URDF path / robot name (model mismatch)
    friction_compensation = "model"   # "desired", "none" (default: the kind's)
    delay_periods = 0            # sampled control: the command of period p applied from period p + d

Without gains, the paper's K_p = 40, K_d = 12.6 on every joint.

Kind "task_space" (:mod:`ctc.controller.task_space`) takes its gains per task axis, and these keys::

    frame = "tool0"              # a link or any frame of the model (default: the robot's tool frame)
    task = "pose"                # or "position" (the default)
    axes = ["x", "z"]            # a subset of x, y, z (rx, ry, rz for a pose); default all of the task's
    posture_kp = 10.0            # the null-space posture's K_p,0 [1/s²] (a number or one per joint)
    posture_kd = 6.3             # and K_d,0 [1/s]
    singular_threshold = 1e-3    # σ_min of the task Jacobian below which its pseudo-inverse is damped
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ctc import gains as gain_specs
from ctc.controller.base import PAPER_KD, PAPER_KP
from ctc.exceptions import InvalidConfig
from ctc.gains import Gains
from ctc.names import ControllerKind, FrictionCompensation, GainValue, PerJoint, TaskKind

__all__ = ["GAIN_PAIRS", "TASK_KEYS", "ControllerSpec", "gain_keys_problem", "kept_gain_keys"]

#: The ways to give the PD gains: K_p and K_d, or one pair of specs of eq. (5), each with its ctc.gains function.
GAIN_PAIRS: dict[tuple[str, str], str | None] = {
    ("kp", "kd"): None,
    ("wn", "zeta"): "gains_from_wn_zeta",
    ("overshoot", "settling_time"): "gains_from_overshoot_settling",
    ("rise_time", "zeta"): "gains_from_rise_time",
    ("bandwidth", "zeta"): "gains_from_bandwidth",
}
GAIN_KEYS = tuple(dict.fromkeys(k for pair in GAIN_PAIRS for k in pair))
_SPECS = ", ".join(f"{a} with {b}" for a, b in list(GAIN_PAIRS)[1:])


def gain_keys_problem(given: set[str]) -> str | None:
    """Why these gain keys cannot be given together (None: they belong to one pair, perhaps half of it)."""
    if not given or any(given <= set(pair) for pair in GAIN_PAIRS):
        return None
    names = ", ".join(k for k in GAIN_KEYS if k in given)
    if given & {"kp", "kd"}:
        return f"give either kp/kd or one pair of specs ({_SPECS}), not both (got {names})"
    return f"give one pair of specs ({_SPECS}), not several (got {names})"


def kept_gain_keys(table_keys: set[str], given: set[str]) -> set[str]:
    """The gain keys of a table that stay when ``given`` are set over it: those of a pair with all of them."""
    new = given & set(GAIN_KEYS)
    if not new:
        return table_keys
    return {k for k in table_keys if k not in GAIN_KEYS or any(new | {k} <= set(p) for p in GAIN_PAIRS)}


def _what(text: str) -> dict[str, str]:
    return {"what": text}


#: The keys of kind "task_space" alone.
TASK_KEYS = ("frame", "task", "axes", "posture_kp", "posture_kd", "singular_threshold")


@dataclass(frozen=True)
class ControllerSpec:
    """How the controller is made (see the module docstring).

    Attributes:
        kind: the law, one of :data:`~ctc.names.CONTROLLER_KINDS`.
        kp: K_p [1/s²] (None: the paper's 40, or eq. (6) from ``wn``/``zeta``).
        kd: K_d [1/s] (None: the paper's 12.6, or eq. (6)).
        wn: ω_n [rad/s] of eq. (6), with ``zeta`` (instead of kp/kd).
        zeta: ζ of eq. (6), with ``wn`` (or with ``rise_time`` or ``bandwidth``).
        overshoot: the step overshoot of eq. (5) [%], with ``settling_time`` [s] (2 %).
        settling_time: the 2 % settling time [s], with ``overshoot``.
        rise_time: the 10-90 % rise time [s], with ``zeta``.
        bandwidth: the closed loop's −3 dB bandwidth [rad/s], with ``zeta``.
        model: the controller's model: None or "nominal" (the robot as loaded), or a URDF path or robot name
            with the same joints (model mismatch).
        friction_compensation: what the law adds of its model's friction (None: the kind's default).
        delay_periods: sampled control: each command applied this many control periods later (>= 0).
        frame: kind "task_space": the frame (None: the robot's tool frame).
        task: kind "task_space": "position" (None: the default) or "pose".
        axes: kind "task_space": the task axes (None: all of the task's); the gains are per task axis.
        posture_kp: kind "task_space": K_p,0 of the null-space posture [1/s²] (None: 10).
        posture_kd: kind "task_space": K_d,0 [1/s] (None: 2√10).
        singular_threshold: kind "task_space": ε of the damped pseudo-inverse (None: 1e-3).

    Raises:
        InvalidConfig: kp/kd given with wn/zeta, wn without zeta or the reverse, a negative delay, a task_space
            key with another kind.
    """

    kind: ControllerKind = "ctc"
    kp: GainValue | None = field(default=None, metadata=_what("a number, a list per joint or a matrix [1/s^2]"))
    kd: GainValue | None = field(default=None, metadata=_what("a number, a list per joint or a matrix [1/s]"))
    wn: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint [rad/s]"))
    zeta: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint"))
    overshoot: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint [%]"))
    settling_time: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint [s]"))
    rise_time: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint [s]"))
    bandwidth: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint [rad/s]"))
    model: str | None = field(default=None, metadata=_what('"nominal", a URDF path or a robot name'))
    friction_compensation: FrictionCompensation | None = None
    delay_periods: int = field(default=0, metadata=_what("a whole number of control periods"))
    frame: str | None = field(default=None, metadata=_what("a frame of the robot's model"))
    task: TaskKind | None = None
    axes: tuple[str, ...] | None = field(default=None, metadata=_what("a list of x, y, z, rx, ry, rz"))
    posture_kp: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint [1/s^2]"))
    posture_kd: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint [1/s]"))
    singular_threshold: float | None = field(default=None, metadata=_what("a number > 0"))

    def __post_init__(self) -> None:
        """One kind of gains, a delay >= 0.

        wn without zeta is refused when the gains are made: a sweep's base may leave one to an axis.
        """
        problem = gain_keys_problem({k for k in GAIN_KEYS if getattr(self, k) is not None})
        if problem is not None:
            raise InvalidConfig("controller", problem)
        d = self.delay_periods
        if isinstance(d, bool) or not isinstance(d, int) or d < 0:
            raise InvalidConfig("controller.delay_periods", f"expected a whole number >= 0, got {d!r}")
        if self.kind != "task_space":
            for key in TASK_KEYS:
                if getattr(self, key) is not None:
                    raise InvalidConfig(f"controller.{key}", f"a key of kind 'task_space', the kind is {self.kind!r}")

    def gains(self, nv: int) -> Gains:
        """K_p, K_d for nv joints: the kp/kd given, those of a pair of specs (``ctc gains``), or the paper's 40/12.6.

        Raises:
            InvalidConfig: half a pair of specs (wn without zeta ...), the missing key named.
            InvalidGain: values of the wrong shape, not finite, or specs outside their range.
        """
        given = {k for k in GAIN_KEYS[2:] if getattr(self, k) is not None}
        if given:
            pair = next((p for p in list(GAIN_PAIRS)[1:] if set(p) == given), None)
            if pair is None:  # half a pair (wn/zeta first: zeta alone asks for wn)
                half = next(p for p in list(GAIN_PAIRS)[1:] if given <= set(p))
                missing = next(k for k in half if k not in given)
                raise InvalidConfig(f"controller.{missing}", f"{half[0]} and {half[1]} go together")
            make = getattr(gain_specs, str(GAIN_PAIRS[pair]))
            return make(*(_plain(getattr(self, k)) for k in pair)).to_gains(nv)
        kp = PAPER_KP if self.kp is None else _plain(self.kp)
        kd = PAPER_KD if self.kd is None else _plain(self.kd)
        return Gains.from_values(kp, kd, nv)


def _plain(value: GainValue) -> float | list:
    """A gain as Gains.from_values takes it: a number, or (nested) lists."""
    if isinstance(value, tuple):
        return [_plain(x) if isinstance(x, tuple) else x for x in value]
    return value
