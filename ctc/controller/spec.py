"""The ``[controller]`` section of a run spec: the law's kind, its gains, its model and its compensation.

::

    [controller]
    kind = "ctc"                 # "ctc", "feedforward", "pd", "pd_gravity" or "adaptive"
    kp = 40.0                    # [1/s²]: one number, one per joint, or an nv×nv matrix
    kd = 12.6                    # [1/s]
    # or, instead of kp/kd, the specs of eq. (6): wn = 6.3246 [rad/s], zeta = 1.0
    model = "nominal"            # the robot as loaded, or a URDF path / robot name (model mismatch)
    friction_compensation = "model"   # "desired", "none" (default: the kind's)
    delay_periods = 0            # sampled control: the command of period p applied from period p + d

Without gains, the paper's K_p = 40, K_d = 12.6 on every joint.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ctc.controller.base import PAPER_KD, PAPER_KP
from ctc.exceptions import InvalidConfig
from ctc.gains import Gains, gains_from_wn_zeta
from ctc.names import ControllerKind, FrictionCompensation, GainValue, PerJoint

__all__ = ["ControllerSpec"]


def _what(text: str) -> dict[str, str]:
    return {"what": text}


@dataclass(frozen=True)
class ControllerSpec:
    """How the controller is made (see the module docstring).

    Attributes:
        kind: the law, one of :data:`~ctc.names.CONTROLLER_KINDS`.
        kp: K_p [1/s²] (None: the paper's 40, or eq. (6) from ``wn``/``zeta``).
        kd: K_d [1/s] (None: the paper's 12.6, or eq. (6)).
        wn: ω_n [rad/s] of eq. (6), with ``zeta`` (instead of kp/kd).
        zeta: ζ of eq. (6), with ``wn``.
        model: the controller's model: None or "nominal" (the robot as loaded), or a URDF path or robot name
            with the same joints (model mismatch).
        friction_compensation: what the law adds of its model's friction (None: the kind's default).
        delay_periods: sampled control: each command applied this many control periods later (>= 0).

    Raises:
        InvalidConfig: kp/kd given with wn/zeta, wn without zeta or the reverse, a negative delay.
    """

    kind: ControllerKind = "ctc"
    kp: GainValue | None = field(default=None, metadata=_what("a number, a list per joint or a matrix [1/s^2]"))
    kd: GainValue | None = field(default=None, metadata=_what("a number, a list per joint or a matrix [1/s]"))
    wn: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint [rad/s]"))
    zeta: PerJoint | None = field(default=None, metadata=_what("a number or a list per joint"))
    model: str | None = field(default=None, metadata=_what('"nominal", a URDF path or a robot name'))
    friction_compensation: FrictionCompensation | None = None
    delay_periods: int = field(default=0, metadata=_what("a whole number of control periods"))

    def __post_init__(self) -> None:
        """One kind of gains, a delay >= 0.

        wn without zeta is refused when the gains are made: a sweep's base may leave one to an axis.
        """
        given = [k for k in ("kp", "kd", "wn", "zeta") if getattr(self, k) is not None]
        if {"kp", "kd"} & set(given) and {"wn", "zeta"} & set(given):
            raise InvalidConfig("controller", f"give either kp/kd or wn/zeta, not both (got {', '.join(given)})")
        d = self.delay_periods
        if isinstance(d, bool) or not isinstance(d, int) or d < 0:
            raise InvalidConfig("controller.delay_periods", f"expected a whole number >= 0, got {d!r}")

    def gains(self, nv: int) -> Gains:
        """K_p, K_d for nv joints: the kp/kd given, eq. (6) of wn/zeta, or the paper's 40/12.6.

        Raises:
            InvalidConfig: wn without zeta, or zeta without wn.
            InvalidGain: values of the wrong shape, not finite, or specs outside their range.
        """
        if (self.wn is None) != (self.zeta is None):
            raise InvalidConfig("controller.wn" if self.wn is None else "controller.zeta", "wn and zeta go together")
        if self.wn is not None and self.zeta is not None:
            return gains_from_wn_zeta(_plain(self.wn), _plain(self.zeta)).to_gains(nv)
        kp = PAPER_KP if self.kp is None else _plain(self.kp)
        kd = PAPER_KD if self.kd is None else _plain(self.kd)
        return Gains.from_values(kp, kd, nv)


def _plain(value: GainValue) -> float | list:
    """A gain as Gains.from_values takes it: a number, or (nested) lists."""
    if isinstance(value, tuple):
        return [_plain(x) if isinstance(x, tuple) else x for x in value]
    return value
