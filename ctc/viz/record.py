"""The record a viewer shows: checked arrays t (N,), q (N, nq), q_des (N, nq), and the frames taken from it.

The arrays usually come from a file (``ctc view RESULT_DIR`` reads ``record.csv``), so they are
checked once here, at the viewer's entry, and an error names the first bad sample.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory

if TYPE_CHECKING:
    from ctc.robot import Robot


def _float_array(name: str, value: ArrayLike) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidTrajectory(f"{name}: expected an array of numbers, got {type(value).__name__}") from None


def _shown(a: float, b: float) -> tuple[str, str]:
    """Two times as 10 significant digits, or in full when those would look equal but are not."""
    short = f"{a:.10g}", f"{b:.10g}"
    return (repr(a), repr(b)) if short[0] == short[1] and a != b else short


def check_record(
    robot: Robot, t: ArrayLike, q: ArrayLike, q_des: ArrayLike | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """A run's record as float arrays, checked: t (N,) finite and increasing, q and q_des (N, nq) finite.

    Raises:
        InvalidTrajectory: naming the array, the first bad sample and its value(s).
    """
    times = _float_array("t", t)
    if times.ndim != 1 or times.size < 1:
        raise InvalidTrajectory(f"t: expected a 1-D array of at least one sample time [s], got shape {times.shape}")
    bad = np.flatnonzero(~np.isfinite(times))
    if bad.size:
        k = int(bad[0])
        raise InvalidTrajectory(f"t[{k}] = {float(times[k])!r}: expected finite sample times [s]")
    back = np.flatnonzero(np.diff(times) <= 0.0)
    if back.size:
        k = int(back[0]) + 1
        now, before = _shown(float(times[k]), float(times[k - 1]))
        raise InvalidTrajectory(
            f"t[{k}] = {now} s is not after t[{k - 1}] = {before} s: expected increasing sample times"
        )
    shape = (times.size, robot.nq)
    qs = _check_positions("q", q, shape, times)
    return times, qs, None if q_des is None else _check_positions("q_des", q_des, shape, times)


def _check_positions(name: str, value: ArrayLike, shape: tuple[int, int], times: np.ndarray) -> np.ndarray:
    arr = _float_array(name, value)
    if arr.shape != shape:
        raise InvalidTrajectory(f"{name}: expected shape {shape} (N, nq), got {arr.shape}")
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        k, j = (int(i) for i in bad[0])
        raise InvalidTrajectory(
            f"{name}[{k}, {j}] = {float(arr[k, j])!r} at t = {float(times[k]):.10g} s: expected finite joint positions"
        )
    return arr


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the record samples nearest to the times ``t[0] + k / fps``, k = 0, 1, ...

    Args:
        t: increasing sample times [s], shape (N,).
        fps: animation frames per second of record time [1/s].

    Returns:
        sample indices, shape (K,), K = floor((t[-1] - t[0]) * fps) + 1.
    """
    if t.size == 1:
        return np.zeros(1, dtype=int)
    grid = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps
    right = np.clip(np.searchsorted(t, grid), 1, t.size - 1)
    left = right - 1
    nearest = np.where(np.abs(t[right] - grid) < np.abs(grid - t[left]), right, left)
    return np.clip(nearest, 0, t.size - 1)
