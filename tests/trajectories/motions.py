"""Helpers of the trajectory tests: known smooth motions (analytic derivatives) and table files of them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def smooth_motion(t: np.ndarray, d: int = 0) -> np.ndarray:
    """A two-joint motion and its d-th derivative, shape (N, 2) [rad, rad/s^d].

    Joint 1: 0.4 sin 2t + 0.1 cos 5t; joint 2: 0.3 (1 − cos 3t). Its sixth derivatives are bounded by
    :data:`SIXTH` (0.4·2⁶ + 0.1·5⁶ and 0.3·3⁶).
    """
    t = np.asarray(t, dtype=float)
    j1 = 0.4 * 2**d * np.sin(2 * t + d * np.pi / 2) + 0.1 * 5**d * np.cos(5 * t + d * np.pi / 2)
    j2 = (0.3 if d == 0 else 0.0) - 0.3 * 3**d * np.cos(3 * t + d * np.pi / 2)
    return np.column_stack([j1, j2])


#: max |f⁽⁶⁾| of :func:`smooth_motion`, per joint.
SIXTH = np.array([0.4 * 2**6 + 0.1 * 5**6, 0.3 * 3**6])


def rest_to_rest(
    t: np.ndarray, d: int = 0, period: float = 1.0, amplitude: Sequence[float] = (0.6, -0.4)
) -> np.ndarray:
    """A·(1 − cos ωt)² (ω = 2π/period) and its d-th derivative (d ≤ 3): at rest (v = a = 0) at 0 and at period.

    (1 − cos ωt)² = 3/2 − 2 cos ωt + ½ cos 2ωt.
    """
    t = np.asarray(t, dtype=float)[:, None]
    w = 2 * np.pi / period
    base = (
        (1.5 if d == 0 else 0.0)
        - 2 * w**d * np.cos(w * t + d * np.pi / 2)
        + 0.5 * (2 * w) ** d * np.cos(2 * w * t + d * np.pi / 2)
    )
    return np.asarray(amplitude) * base


def write_csv(path: Path, header: Sequence[str], columns: Sequence[np.ndarray]) -> Path:
    """A CSV table of these columns (numbers written as their shortest round-trip text)."""
    rows = np.column_stack(columns)
    lines = [",".join(header)] + [",".join(repr(float(x)) for x in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def motion_csv(
    path: Path,
    t: np.ndarray,
    q: np.ndarray,
    names: Sequence[str] = ("q_joint1 [rad]", "q_joint2 [rad]"),
    v: np.ndarray | None = None,
    a: np.ndarray | None = None,
) -> Path:
    """A two-link motion table at ``path``: ``t [s]``, the positions under ``names``, then v_/a_ columns if given."""
    header, columns = ["t [s]", *names], [t, *q.T]
    for prefix, unit, block in (("v", "rad/s", v), ("a", "rad/s^2", a)):
        if block is not None:
            header += [f"{prefix}_joint{i + 1} [{unit}]" for i in range(block.shape[1])]
            columns += list(block.T)
    return write_csv(path, header, columns)
