"""Where a sampled desired motion leaves the joint position or speed limits."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import TrajectorySample


def _limit_vector(name: str, value: ArrayLike, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,) or np.any(np.isnan(arr)):
        raise InvalidTrajectory(f"{name}: expected a scalar or {n} limits (one per joint, no NaN), got {arr.tolist()}")
    return arr


def limit_violations(
    sample: TrajectorySample,
    lower: ArrayLike,
    upper: ArrayLike,
    v_limit: ArrayLike,
    names: Sequence[str] | None = None,
) -> list[str]:
    """Human-readable messages, one per joint and limit, where the sampled motion leaves its limits.

    For each joint, at most three messages: q_des below ``lower``, q_des above ``upper``,
    |v_des| above ``v_limit``; each gives the worst value, the time it happens, and the limit.
    Only the sampled times are checked: sample finely enough.

    Args:
        sample: the sampled desired motion, n joints.
        lower: lower position limits [rad or m], scalar or shape (n,); -inf for none.
        upper: upper position limits [rad or m], scalar or shape (n,); inf for none.
        v_limit: speed limits [rad/s or m/s], scalar or shape (n,); inf for none.
        names: joint names, shape (n,), used in the messages besides the index.

    Returns:
        the messages (empty when the motion stays inside every limit).

    Raises:
        InvalidTrajectory: a limit or the names do not have one entry per joint.
    """
    n = sample.n
    lo, hi, vl = (_limit_vector(k, x, n) for k, x in (("lower", lower), ("upper", upper), ("v_limit", v_limit)))
    if names is not None and len(names) != n:
        raise InvalidTrajectory(f"names: expected {n} joint names, got {len(names)}")
    out: list[str] = []
    speed = np.abs(sample.v)  # (N, n)
    for i in range(n):
        who = f"joint {i}" + (f" ({names[i]})" if names is not None else "")
        q = sample.q[:, i]
        checks = (
            (q < lo[i], int(np.argmin(q)), "q_des", q, "below the lower limit", lo[i]),
            (q > hi[i], int(np.argmax(q)), "q_des", q, "above the upper limit", hi[i]),
            (speed[:, i] > vl[i], int(np.argmax(speed[:, i])), "|v_des|", speed[:, i], "above the speed limit", vl[i]),
        )
        for bad, k, what, values, relation, limit in checks:
            if np.any(bad):
                out.append(
                    f"{who}: {what} = {values[k]:.6g} at t = {sample.t[k]:.6g} s is {relation} {limit:.6g} "
                    f"(outside at {int(np.count_nonzero(bad))} of {bad.size} samples)"
                )
    return out
