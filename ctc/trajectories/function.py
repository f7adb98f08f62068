"""A desired motion given by a user's Python function of time: (q_des, v_des, a_des) = f(t)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.trajectories.base import Trajectory, TrajectorySample, as_times, finite_scalar

__all__ = ["FunctionTrajectory"]


@dataclass(frozen=True, eq=False, init=False, slots=True)
class FunctionTrajectory(Trajectory):
    """A motion the user computes: ``function(t)`` returns q_des [rad], v_des [rad/s], a_des [rad/s²].

    ctc trusts the three to be consistent (v the derivative of q, a of v): computed torque feeds a_des forward,
    so an a_des that is not q_des's acceleration is a tracking error the gains must correct. A run spec cannot
    hold a Python function: such a trajectory runs in :func:`ctc.simulate`, not in a run folder or a sweep
    (saving it is refused, naming the function; :func:`ctc.trajectory_from_samples` of its samples can be saved).

    Args:
        function: ``f(t) -> (q, v, a)``; with ``vectorized`` (the default) t is an array of N times [s] and each
            result has shape (N, n) (or (N,) for n = 1); else t is one time and each result has shape (n,).
        n: number of joints (the robot's nv).
        t_end: time [s] from which the motion stays still (its duration from t = 0), or None (never).
        vectorized: whether ``function`` takes an array of times.

    Two such trajectories are equal when they wrap the same function with the same n and t_end.
    """

    kind = "function"

    function: Callable[..., Any]
    # field(): no default (a bare annotation would take the base's abstract property as one).
    n: int = field()
    t_end: float | None = field()
    vectorized: bool = True

    def __init__(
        self, function: Callable[..., Any], n: int, t_end: float | None = None, *, vectorized: bool = True
    ) -> None:
        if not callable(function):
            raise InvalidTrajectory(f"function: expected a callable f(t) -> (q, v, a), got {type(function).__name__}")
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise InvalidTrajectory(f"n: expected a whole number of joints >= 1, got {n!r}")
        object.__setattr__(self, "function", function)
        object.__setattr__(self, "n", int(n))
        object.__setattr__(self, "t_end", None if t_end is None else finite_scalar("t_end", t_end))
        object.__setattr__(self, "vectorized", bool(vectorized))

    @property
    def name(self) -> str:
        """The function's name (``module.qualname``)."""
        f = self.function
        return f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', type(f).__name__)}"

    @property
    def duration(self) -> float | None:
        """How long the motion lasts from t = 0 [s] (``t_end``), None if it never stops."""
        return self.t_end

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """The function's q, v, a at the times t [s], checked: shapes (N, n), finite.

        Raises:
            InvalidTrajectory: results of another shape, or not finite (the function and time named).
        """
        ts = as_times(t)
        if self.vectorized:
            out = self.function(ts)
        else:
            rows = [self.function(float(tk)) for tk in ts]
            out = tuple(np.array([row[i] for row in rows]) for i in range(3)) if rows else (np.empty((0, self.n)),) * 3
        if not isinstance(out, tuple | list) or len(out) != 3:
            raise InvalidTrajectory(f"function {self.name}: expected (q, v, a), got {type(out).__name__}")
        arrays = []
        for name, value in zip(("q", "v", "a"), out, strict=True):
            arr = np.asarray(value, dtype=float)
            if arr.ndim == 1 and self.n == 1 and arr.shape[0] == ts.shape[0]:
                arr = arr[:, None]
            if arr.shape != (ts.shape[0], self.n):
                raise InvalidTrajectory(f"function {self.name}: {name} has shape {arr.shape}, expected "
                                        f"({ts.shape[0]}, {self.n}) for {ts.shape[0]} times")  # fmt: skip
            bad = np.argwhere(~np.isfinite(arr))
            if bad.size:
                k = int(bad[0][0])
                raise InvalidTrajectory(f"function {self.name}: {name} is not finite at t = {ts[k]:.6g} s")
            arrays.append(arr)
        return TrajectorySample(t=ts, q=arrays[0], v=arrays[1], a=arrays[2])

    def to_dict(self) -> dict[str, Any]:
        """Refused: a run spec cannot hold a Python function.

        Raises:
            InvalidConfig: always (key ``trajectory``), naming the function.
        """
        raise InvalidConfig(
            "trajectory", f"a trajectory wrapping the Python function {self.name} cannot be saved in a run spec "
            "(run folders and sweeps save theirs): simulate it with ctc.simulate, or save its samples with "
            "ctc.trajectory_from_samples",
        )  # fmt: skip
