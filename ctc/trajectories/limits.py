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
    if len(sample.t) == 0:
        return out
    qt = np.ascontiguousarray(sample.q.T)  # (n, N): each joint's samples contiguous (a column's reductions are slow)
    st = np.abs(np.ascontiguousarray(sample.v.T))
    worst = (np.argmin(qt, axis=1), np.argmax(qt, axis=1), np.argmax(st, axis=1))
    for i in range(n):
        checks = (
            (qt[i], int(worst[0][i]), False, "q_des", "below the lower limit", lo[i]),
            (qt[i], int(worst[1][i]), True, "q_des", "above the upper limit", hi[i]),
            (st[i], int(worst[2][i]), True, "|v_des|", "above the speed limit", vl[i]),
        )
        for values, k, upper, what, relation, limit in checks:
            if (values[k] <= limit) if upper else (values[k] >= limit):  # the worst inside: all are (NaN: not)
                continue
            bad = values > limit if upper else values < limit
            if np.any(bad):
                who = f"joint {i}" + (f" ({names[i]})" if names is not None else "")
                out.append(
                    f"{who}: {what} = {values[k]:.6g} at t = {sample.t[k]:.6g} s is {relation} {limit:.6g} "
                    f"(outside at {int(np.count_nonzero(bad))} of {bad.size} samples)"
                )
    return out
