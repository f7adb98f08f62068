"""The paper's Table 1: parameters of the two-link arm, in SI units.

This is the one definition of those numbers; the URDF generator, the
closed-form model and the tests all read them from here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

#: Gravity magnitude used in the paper's listing [m/s²] (Pinocchio defaults to 9.81).
PAPER_GRAVITY = 9.8


@dataclass(frozen=True)
class TwoLinkParams:
    """Dynamic parameters of a planar two-link arm (paper, Sec. 4 and Table 1).

    Attributes:
        l1: length of link 1 [m].
        l2: length of link 2 [m].
        lc1: centre of mass of link 1, distance from joint 1 [m].
        lc2: centre of mass of link 2, distance from joint 2 [m].
        m1: mass of link 1 [kg].
        m2: mass of link 2 [kg].
        I1: inertia of link 1 about its centre of mass, about the joint axis [kg m²].
        I2: inertia of link 2 about its centre of mass, about the joint axis [kg m²].
    """

    l1: float
    l2: float
    lc1: float
    lc2: float
    m1: float
    m2: float
    I1: float
    I2: float

    def __post_init__(self) -> None:
        """Refuse non-finite or non-positive values and centres of mass off the link."""
        from ctc.exceptions import InvalidConfig

        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidConfig(f.name, f"expected a finite positive number, got {value!r}")
        if self.lc1 > self.l1:
            raise InvalidConfig("lc1", f"centre of mass {self.lc1} m lies beyond link 1 ({self.l1} m)")
        if self.lc2 > self.l2:
            raise InvalidConfig("lc2", f"centre of mass {self.lc2} m lies beyond link 2 ({self.l2} m)")

    def as_dict(self) -> dict[str, float]:
        """Return the parameters as a plain dict (for JSON and TOML)."""
        return asdict(self)


#: Table 1 of the paper.
TABLE1 = TwoLinkParams(
    l1=0.26,
    l2=0.26,
    lc1=0.0983,
    lc2=0.0229,
    m1=6.5225,
    m2=2.0458,
    I1=0.1213,
    I2=0.0116,
)
