"""The trajectory family's base: the sample record, the abstract trajectory, shared validation and the quintic blend.

Trajectories live in the robot's velocity coordinates, ``n = robot.nv`` values per time
("joint angles" [rad], or [m] for prismatic joints). The simulator maps them to
configurations with ``pin.integrate(model, pin.neutral(model), x)``, so no trajectory ever
deals with ``nq``.
"""

from __future__ import annotations

import abc
import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory

if TYPE_CHECKING:
    from ctc.robot import Robot

_Number = TypeVar("_Number", float, np.ndarray)


@dataclass(frozen=True, eq=False)
class TrajectorySample:
    """Desired motion at N times.

    Attributes:
        t: times [s], shape (N,).
        q: desired positions q_des [rad], shape (N, n).
        v: desired velocities v_des [rad/s], shape (N, n).
        a: desired accelerations a_des [rad/s²], shape (N, n).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints (velocity coordinates)."""
        return self.q.shape[1]


class Trajectory(abc.ABC):
    """A desired joint motion q_des(t), with analytical v_des(t) and a_des(t).

    Every kind is a frozen dataclass whose constructor validates its parameters (array
    parameters are taken as any array-like and stored as read-only float arrays) and
    provides :meth:`sample`, :meth:`to_dict` and the properties :attr:`n`, :attr:`duration`
    and :attr:`t_end` that the simulator reads. A parameter that is one of these
    properties (``Quintic.duration``, ``Sinusoid.n``) is a slot of its dataclass.

    Two trajectories are equal when they are of the same kind with equal parameters.
    """

    kind: ClassVar[str]
    # Declared for type checkers (every kind is a dataclass, so dataclasses.fields works on it).
    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

    @property
    @abc.abstractmethod
    def n(self) -> int:
        """Number of joints (velocity coordinates)."""

    @property
    @abc.abstractmethod
    def duration(self) -> float | None:
        """How long the motion lasts [s], ``None`` if it never stops."""

    @property
    @abc.abstractmethod
    def t_end(self) -> float | None:
        """Time [s] from which q_des stays constant (``t_start + duration``), ``None`` if never."""

    @abc.abstractmethod
    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Desired positions, velocities and accelerations at the times t [s] (scalar or shape (N,))."""

    @abc.abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """Plain parameters ``{"kind": ..., ...}`` (floats, lists) that ``trajectory_from_dict`` reads back."""

    def to_toml(self) -> dict[str, Any]:
        """The trajectory as a ``[trajectory]`` table (:meth:`to_dict`)."""
        return self.to_dict()

    def for_robot(self, robot: Robot) -> Trajectory:
        """The motion for ``robot``: itself, unless the kind needs the robot.

        A data table's columns are matched to the robot's joints, a timing is computed from its limits and
        dynamics; the result's :meth:`to_dict` is this one's, so a run spec saves what it was made from.
        """
        return self

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        for f in dataclasses.fields(self):
            if not f.compare:  # derived from the parameters
                continue
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not np.array_equal(a, b):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]  # parameters are arrays


# ---------------------------------------------------------------- validation helpers


def read_only(x: np.ndarray) -> np.ndarray:
    """The array x, made read-only (parameters of frozen trajectories)."""
    x.setflags(write=False)
    return x


def as_times(t: ArrayLike) -> np.ndarray:
    """Times as a finite float array of shape (N,) (a scalar gives N = 1)."""
    arr = np.atleast_1d(np.asarray(t, dtype=float))
    if arr.ndim != 1:
        raise InvalidTrajectory(f"t: expected a scalar or a 1-D array of times [s], got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidTrajectory(f"t: expected finite times [s], got {arr[~np.isfinite(arr)][:3].tolist()}")
    return arr


def float_array(name: str, value: ArrayLike) -> np.ndarray:
    """A finite float array (a copy) of any shape.

    Raises:
        InvalidTrajectory: not numbers, or not finite.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidTrajectory(f"{name}: expected numbers, got {value!r}") from err
    if not np.all(np.isfinite(arr)):
        raise InvalidTrajectory(f"{name}: expected finite numbers, got {arr.tolist()!r}")
    return arr


def infer_n(**values: ArrayLike) -> int:
    """The common length of the per-joint values that are not scalars (1 if all are scalars).

    Raises:
        InvalidTrajectory: two of them have different lengths.
    """
    lengths = {k: np.size(v) for k, v in values.items() if np.ndim(v) > 0}
    if not lengths:
        return 1
    first, n = next(iter(lengths.items()))
    if n == 0:
        raise InvalidTrajectory(f"{first}: expected at least one joint, got an empty list")
    for k, m in lengths.items():
        if m != n:
            raise InvalidTrajectory(f"{k}: expected {n} values (one per joint, as {first}), got {m}")
    return n


def joint_vector(name: str, value: ArrayLike, n: int) -> np.ndarray:
    """A per-joint value as a read-only float array of shape (n,); a scalar is broadcast.

    Raises:
        InvalidTrajectory: not numbers, not finite, or not of length n.
    """
    arr = float_array(name, value)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.ndim != 1 or arr.shape[0] != n:
        got = arr.shape[0] if arr.ndim == 1 else f"shape {arr.shape}"
        raise InvalidTrajectory(f"{name}: expected a scalar or {n} values (one per joint), got {got}")
    return read_only(arr)


def joint_matrix(name: str, value: ArrayLike, rows: int, n: int | None = None) -> np.ndarray:
    """Per-waypoint, per-joint values as a read-only float array of shape (rows, n).

    Raises:
        InvalidTrajectory: not numbers, not finite, or of another shape.
    """
    arr = float_array(name, value)
    if arr.ndim != 2 or arr.shape[0] != rows or arr.shape[1] == 0 or (n is not None and arr.shape[1] != n):
        expected = f"({rows}, {n if n is not None else 'n'})"
        raise InvalidTrajectory(f"{name}: expected shape {expected} (one row per waypoint), got shape {arr.shape}")
    return read_only(arr)


def finite_scalar(name: str, value: ArrayLike) -> float:
    """A finite float.

    Raises:
        InvalidTrajectory: not a finite number.
    """
    arr = float_array(name, value)
    if arr.ndim != 0:
        raise InvalidTrajectory(f"{name}: expected one number, got shape {arr.shape}")
    return float(arr)


def positive(name: str, value: _Number, unit: str) -> _Number:
    """Check that a scalar or an array is positive (and finite) and return it.

    Raises:
        InvalidTrajectory: a value is zero or negative.
    """
    arr = np.asarray(value, dtype=float)
    if not np.all(arr > 0):
        raise InvalidTrajectory(f"{name}: expected positive finite values [{unit}], got {arr.tolist()!r}")
    return value


# ---------------------------------------------------------------- the quintic blend


def quintic_hermite(
    u: np.ndarray,
    h: np.ndarray,
    p0: np.ndarray,
    v0: np.ndarray,
    a0: np.ndarray,
    p1: np.ndarray,
    v1: np.ndarray,
    a1: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""The quintic polynomial with given position, velocity and acceleration at both ends of [0, h].

    .. math::
        q(t) = \sum_{k=0}^{5} c_k u^k, \quad u = t / h \in [0, 1]

    (t: the time from the segment's start) with :math:`c_0 = p_0,\ c_1 = v_0 h,\ c_2 = a_0 h^2 / 2`
    and :math:`c_3, c_4, c_5` solving the three end conditions at u = 1. With zero end velocities
    and accelerations it is the minimum-jerk profile :math:`p_0 + (p_1 - p_0)(10u^3 - 15u^4 + 6u^5)`.

    Args:
        u: normalised times t/h in [0, 1], shape (N, 1).
        h: segment durations [s], shape (N, 1).
        p0: start positions [rad], shape (N, n).
        v0: start velocities [rad/s], shape (N, n).
        a0: start accelerations [rad/s²], shape (N, n).
        p1: end positions [rad], shape (N, n).
        v1: end velocities [rad/s], shape (N, n).
        a1: end accelerations [rad/s²], shape (N, n).

    Returns:
        q [rad], v [rad/s], a [rad/s²], each of shape (N, n).
    """
    d = p1 - p0
    w0, w1 = v0 * h, v1 * h  # velocities in units of u
    b0, b1 = a0 * h**2, a1 * h**2  # accelerations in units of u
    c0, c1, c2 = p0, w0, 0.5 * b0
    c3 = 10 * d - 6 * w0 - 4 * w1 - 1.5 * b0 + 0.5 * b1
    c4 = -15 * d + 8 * w0 + 7 * w1 + 1.5 * b0 - b1
    c5 = 6 * d - 3 * w0 - 3 * w1 - 0.5 * b0 + 0.5 * b1
    q = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
    dq = c1 + u * (2 * c2 + u * (3 * c3 + u * (4 * c4 + u * 5 * c5)))
    ddq = 2 * c2 + u * (6 * c3 + u * (12 * c4 + u * 20 * c5))
    return q, dq / h, ddq / h**2
