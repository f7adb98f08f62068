"""Figures of a run, as the paper's Figs. 2–5: positions, velocities, errors, torques.

Imports matplotlib (Agg backend) only when called.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ctc.result import SimulationResult

#: The four figures, by file name: (record field, desired field or None, y label).
FIGURES = {
    "positions.png": ("q", "q_des", "position [rad]"),
    "velocities.png": ("v", "v_des", "velocity [rad/s]"),
    "errors.png": ("e", None, "position error e = q_des − q [rad]"),
    "torques.png": ("tau", None, "joint torque τ [N m]"),
}


def _grid(n: int) -> tuple[int, int]:
    cols = 1 if n <= 3 else 2
    return (n + cols - 1) // cols, cols


def _figure(result: SimulationResult, name: str, ideal_error: np.ndarray | None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key, des_key, ylabel = FIGURES[name]
    values = getattr(result, key)
    labels = result.q_names if values.shape[1] == len(result.q_names) and key == "q" else result.v_names
    rows, cols = _grid(values.shape[1])
    fig, axes = plt.subplots(rows, cols, figsize=(8 if cols == 1 else 11, 1.2 + 2.0 * rows), squeeze=False, sharex=True)
    for i, ax in enumerate(axes.flat):
        if i >= values.shape[1]:
            ax.set_visible(False)
            continue
        ax.plot(result.t, values[:, i], label="actual" if des_key else key, color="C0")
        if des_key:
            ax.plot(result.t, getattr(result, des_key)[:, i], "--", label="desired", color="C1")
        if ideal_error is not None and key == "e":
            ax.plot(result.t, ideal_error[:, i], ":", label="ideal, eq. (5)", color="C3")
        ax.set_title(labels[i], fontsize=9, parse_math=False)  # a joint named "$\\frac{$" is text, not TeX
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    for col in range(cols):  # the lowest visible plot of each column carries the time axis
        lowest = max(r for r in range(rows) if axes[r, col].get_visible())
        axes[lowest, col].set_xlabel("time t [s]")
        axes[lowest, col].tick_params(labelbottom=True)
    mode = result.info.get("control_mode", "")
    fig.suptitle(f"{result.info.get('robot', '')}: {Path(name).stem} ({mode} control)", fontsize=10, parse_math=False)
    fig.tight_layout()
    return fig


def save_figures(
    result: SimulationResult, out: Path | Callable[[str], Path], ideal_error: np.ndarray | None = None
) -> list[Path]:
    """Write positions.png, velocities.png, errors.png and torques.png.

    Args:
        result: the run.
        out: folder to write into (must exist), or a function giving the path for a
            file name (``RunDir.path_for``).
        ideal_error: the response of eq. (5) to overlay on errors.png, shape (N, nv), or None.

    Returns:
        the written paths.
    """
    import matplotlib.pyplot as plt

    path_for = out if callable(out) else (lambda name: Path(out) / name)
    paths = []
    for name in FIGURES:
        fig = _figure(result, name, ideal_error)
        try:
            path = path_for(name)
            fig.savefig(path, dpi=110)
        finally:
            plt.close(fig)
        paths.append(path)
    return paths
