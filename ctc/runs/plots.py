"""Figures of a run, as the paper's Figs. 2–5: positions, velocities, errors, torques.

Imports matplotlib (its Agg canvas, not pyplot, quickly: :mod:`ctc.runs.canvas`) only when called. A
long record is drawn from at most :data:`PIXEL_COLUMNS` buckets of samples per line, each kept as its
first, smallest, largest and last sample (:func:`envelope`): what a figure of that many pixels across can show, peaks
included, so a 1000-s run draws as fast as a 10-s one and looks the same.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ctc.record.result import SimulationResult
from ctc.runs.canvas import new_figure

#: The four figures, by file name: (record field, desired field or None, quantity, y label before the unit).
#: Positions are one per degree of freedom (a continuous joint's angle, not its cos and sin), and each
#: joint's axis carries its own unit (rad or m, N m or N).
FIGURES = {
    "positions.png": ("q", "q_des", "position", "position"),
    "velocities.png": ("v", "v_des", "velocity", "velocity"),
    "errors.png": ("e", None, "position", "position error e = q_des − q"),
    "torques.png": ("tau", None, "effort", "joint torque τ"),
}
#: The widest figure's width in pixels: lines are reduced to this many buckets of samples.
PIXEL_COLUMNS = 1600
DPI = 110


def envelope(t: np.ndarray, y: np.ndarray, columns: int = PIXEL_COLUMNS) -> tuple[np.ndarray, np.ndarray]:
    """The samples of lines that a plot ``columns`` pixels wide shows: per bucket its first, min, max and last.

    Args:
        t: sample times [s], shape (N,), increasing.
        y: values, shape (N, m): m lines on the same times.
        columns: buckets of N // columns samples (the record is returned whole below 4 samples a bucket).

    Returns:
        times (M,) and values (M, m), M ≤ 4·m·columns + columns: the samples at each bucket's first and
        last index and at each line's smallest and largest value there (a NaN where a bucket holds one),
        and the last N mod columns samples, in time order.
    """
    n = len(t)
    width = n // columns
    if width < 4:
        return t, y
    body = y[: columns * width].reshape(columns, width, y.shape[1])  # (bucket, sample, line)
    base = (width * np.arange(columns))[:, None]  # (columns, 1)
    keep = np.zeros(n, dtype=bool)
    keep[base] = keep[base + width - 1] = True
    keep[base + np.argmin(body, axis=1)] = True  # (columns, m) indices
    keep[base + np.argmax(body, axis=1)] = True
    keep[columns * width :] = True
    return t[keep], y[keep]


def _grid(n: int) -> tuple[int, int]:
    cols = 1 if n <= 3 else 2
    return (n + cols - 1) // cols, cols


def run_figure(result: SimulationResult, name: str, ideal_error: np.ndarray | None = None):
    """The figure ``name`` of :data:`FIGURES` (an unsaved matplotlib ``Figure``): one axis per joint."""
    key, des_key, quantity, ylabel = FIGURES[name]
    desired: np.ndarray | None
    if key == "q":
        values, desired = result.joint_positions()
    else:
        values, desired = getattr(result, key), getattr(result, des_key) if des_key else None
    labels = result.v_names if values.shape[1] == len(result.v_names) else result.q_names
    units = result.units(quantity) if values.shape[1] == len(result.v_names) else ["rad"] * values.shape[1]
    rows, cols = _grid(values.shape[1])
    width, height = (8 if cols == 1 else 11), 1.2 + 2.0 * rows
    fig = new_figure(width, height, DPI)
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    lines = [values] + ([desired] if desired is not None else [])
    lines += [ideal_error] if ideal_error is not None and key == "e" else []
    t, drawn = envelope(result.t, np.hstack(lines))
    n = values.shape[1]
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.set_visible(False)
            continue
        ax.plot(t, drawn[:, i], label="actual" if des_key else key, color="C0")
        if des_key:
            ax.plot(t, drawn[:, n + i], "--", label="desired", color="C1")
        if ideal_error is not None and key == "e":
            ax.plot(t, drawn[:, n + i], ":", label="ideal, eq. (5)", color="C3")
        ax.set_title(labels[i], fontsize=9, parse_math=False)  # a joint named "$\\frac{$" is text, not TeX
        ax.set_ylabel(f"{ylabel} [{units[i]}]", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.locator_params(nbins=5)  # ticks cost most of a draw: five per axis read as well as nine
        ax.legend(fontsize=7, loc="upper right")
    for col in range(cols):  # the lowest visible plot of each column carries the time axis
        lowest = max(r for r in range(rows) if axes[r, col].get_visible())
        axes[lowest, col].set_xlabel("time t [s]")
        axes[lowest, col].tick_params(labelbottom=True)
    mode = result.info.control_mode or ""
    unknown = result.info.unmodelled()  # what the plant holds that the controller does not know, on its own lines
    said = "the plant holds, unknown to the controller: " + ", ".join(unknown)
    plant = textwrap.wrap(said, int(11 * width)) if unknown else []  # ~11 characters an inch at 10 pt
    title = "\n".join([f"{result.info.robot or ''}: {Path(name).stem} ({mode} control)", *plant])
    fig.suptitle(title, fontsize=10, parse_math=False)
    # Fixed margins in inches (what tight_layout finds for these labels, without its extra draw).
    fig.subplots_adjust(
        left=0.85 / width, right=1 - 0.2 / width, bottom=0.55 / height, top=1 - (0.5 + 0.18 * len(plant)) / height,
        hspace=0.3, wspace=0.25,
    )  # fmt: skip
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
    path_for = out if callable(out) else (lambda name: Path(out) / name)
    paths = []
    for name in FIGURES:
        fig = run_figure(result, name, ideal_error)
        path = path_for(name)
        fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 1})  # fast zlib: the encoder is 1/5 of the time
        paths.append(path)
    if result.ex is not None and result.x is not None and result.x_des is not None:  # a task-space run
        for name, draw in (("task_errors.png", task_error_figure), ("path.png", path_figure)):
            path = path_for(name)
            draw(result).savefig(path, dpi=DPI, pil_kwargs={"compress_level": 1})
            paths.append(path)
    return paths


#: A task-space run's figures: its frame's error per task axis, and its path seen from above and from the side.
TASK_FIGURES = ("task_errors.png", "path.png")


def task_error_figure(result: SimulationResult):
    """The frame's error ex (p_des − p [m], log₃(R_des Rᵀ) [rad]) on each task axis against time."""
    from ctc.record.layout import POSE_AXES

    assert result.ex is not None
    task = result.info.task or {}
    names = [a for a, _ in POSE_AXES]
    axes_names = task.get("axes") or names
    cols = [names.index(a) for a in axes_names]
    rows, ncols = _grid(len(cols))
    width, height = (8 if ncols == 1 else 11), 1.2 + 2.0 * rows
    fig = new_figure(width, height, DPI)
    axes = fig.subplots(rows, ncols, squeeze=False, sharex=True)
    t, drawn = envelope(result.t, result.ex[:, cols])
    for i, ax in enumerate(axes.flat):
        if i >= len(cols):
            ax.set_visible(False)
            continue
        axis, unit = POSE_AXES[cols[i]]
        ax.plot(t, drawn[:, i], color="C0", label=f"ex_{axis}")
        ax.set_ylabel(f"task error [{unit}]", fontsize=8)
        ax.set_title(axis, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.locator_params(nbins=5)
    for col in range(ncols):
        lowest = max(r for r in range(rows) if axes[r, col].get_visible())
        axes[lowest, col].set_xlabel("time t [s]")
        axes[lowest, col].tick_params(labelbottom=True)
    frame = task.get("frame", "")
    fig.suptitle(f"{result.info.robot or ''}: task error of frame {frame!r}", fontsize=10, parse_math=False)
    fig.subplots_adjust(left=0.85 / width, right=1 - 0.2 / width, bottom=0.55 / height, top=1 - 0.5 / height,
                        hspace=0.3, wspace=0.25)  # fmt: skip
    return fig


def path_figure(result: SimulationResult):
    """The frame's desired and actual path [m], seen from above (x-y) and from the side (x-z)."""
    assert result.x is not None and result.x_des is not None
    fig = new_figure(11, 5, DPI)
    above, side = fig.subplots(1, 2, squeeze=True)
    step = max(1, len(result.t) // (4 * PIXEL_COLUMNS))
    for ax, (i, j), title in ((above, (0, 1), "from above (x-y)"), (side, (0, 2), "from the side (x-z)")):
        ax.plot(result.x_des[::step, i], result.x_des[::step, j], "--", color="C1", label="desired")
        ax.plot(result.x[::step, i], result.x[::step, j], color="C0", label="actual")
        ax.plot(result.x[:1, i], result.x[:1, j], "o", color="C0", label="start")
        ax.set_xlabel(f"{'xyz'[i]} [m]")
        ax.set_ylabel(f"{'xyz'[j]} [m]")
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    frame = (result.info.task or {}).get("frame", "")
    fig.suptitle(f"{result.info.robot or ''}: path of frame {frame!r}", fontsize=10, parse_math=False)
    return fig
