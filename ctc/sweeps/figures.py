"""The figures of a sweep: a heat map for two-axis grids, a CDF and scatter plots for the others.

- ``heatmap.png`` (a grid of two axes): max |e| over joints and time [rad] per case, log colour;
  the first axis across, the second up; diverged cases grey with ×, failed ones grey with !.
- ``cdf.png`` (any other sweep): the empirical CDF of max |e| over the completed cases (log axis),
  with the share of diverged and failed cases named.
- ``scatter.png`` (any other sweep): max |e| against each axis, one panel per axis, diverged cases
  as red × on the top edge.

matplotlib is imported here when a figure is drawn (``pip install 'ctc[plots]'``); figures are
drawn on :class:`matplotlib.figure.Figure` objects (no pyplot state, safe off the main thread).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ctc.sweeps.axes import Axis
from ctc.sweeps.spec import SweepSpec

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = ["CDF", "HEATMAP", "SCATTER", "figure_names", "save_figures"]

HEATMAP, CDF, SCATTER = "heatmap.png", "cdf.png", "scatter.png"


def figure_names(spec: SweepSpec) -> tuple[str, ...]:
    """The figures a sweep of this spec draws."""
    return (HEATMAP,) if spec.design == "grid" and len(spec.axes) == 2 else (CDF, SCATTER)


def _label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _peaks(table: pa.Table) -> tuple[np.ndarray, list[str]]:
    peaks = np.array([np.nan if x is None else x for x in table.column("peak_abs_error").to_pylist()], dtype=float)
    return peaks, table.column("status").to_pylist()


def _heatmap(table: pa.Table, spec: SweepSpec) -> Any:
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    ax0, ax1 = spec.axes
    shape = (len(ax0.values), len(ax1.values))
    peaks, statuses = _peaks(table)
    grid = np.full(shape, np.nan)
    marks: dict[tuple[int, int], str] = {}
    for index, peak, status in zip(table.column("index").to_pylist(), peaks, statuses, strict=True):
        i, j = np.unravel_index(index, shape)
        if status == "completed":
            grid[i, j] = peak
        else:
            marks[(int(i), int(j))] = "×" if status == "diverged" else "!"
    fig = Figure(figsize=(1.2 + 0.9 * shape[0], 1.4 + 0.6 * shape[1]), layout="constrained")
    ax = fig.add_subplot()
    positive = grid[np.isfinite(grid) & (grid > 0)]
    norm = LogNorm(vmin=positive.min(), vmax=max(positive.max(), positive.min() * 1.0001)) if positive.size else None
    import matplotlib

    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.8")
    image = ax.imshow(np.ma.masked_invalid(grid).T, origin="lower", aspect="auto", cmap=cmap, norm=norm)
    for (i, j), mark in marks.items():
        ax.text(i, j, mark, ha="center", va="center", fontsize=14, color="black")
    if shape[0] * shape[1] <= 120:
        for i in range(shape[0]):
            for j in range(shape[1]):
                if np.isfinite(grid[i, j]):
                    bright = norm is not None and grid[i, j] > 0 and norm(grid[i, j]) > 0.6
                    ax.text(i, j, f"{grid[i, j]:.2g}", ha="center", va="center", fontsize=7,
                            color="black" if bright else "white")  # fmt: skip
    ax.set_xticks(range(shape[0]), [_label(v) for v in ax0.values])
    ax.set_yticks(range(shape[1]), [_label(v) for v in ax1.values])
    ax.set_xlabel(ax0.key)
    ax.set_ylabel(ax1.key)
    ax.set_title("max |e| [rad] (log colour; × diverged, ! failed)", fontsize=9)
    if norm is not None:
        fig.colorbar(image, ax=ax, label="max |e| [rad]")
    return fig


def _cdf(table: pa.Table) -> Any:
    from matplotlib.figure import Figure

    peaks, statuses = _peaks(table)
    ok = np.sort(peaks[[s == "completed" for s in statuses]])
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    if ok.size:
        ax.step(ok, np.arange(1, ok.size + 1) / len(statuses), where="post")
        if np.all(ok > 0):
            ax.set_xscale("log")
    ax.set_xlabel("max |e| [rad]")
    ax.set_ylabel("share of all cases")
    ax.set_ylim(0, 1)
    ax.grid(True, alpha=0.3)
    lost = {s: statuses.count(s) for s in ("diverged", "failed")}
    ax.set_title(f"{len(statuses)} cases; {lost['diverged']} diverged, {lost['failed']} failed", fontsize=9)
    return fig


def _scatter(table: pa.Table, spec: SweepSpec) -> Any:
    from matplotlib.figure import Figure

    peaks, statuses = _peaks(table)
    done = np.array([s == "completed" for s in statuses], dtype=bool)
    diverged = np.array([s == "diverged" for s in statuses], dtype=bool)
    fig = Figure(figsize=(4.2 * len(spec.axes), 3.6), layout="constrained")
    top = np.nanmax(peaks[done]) if done.any() else 1.0
    for k, axis in enumerate(spec.axes):
        ax = fig.add_subplot(1, len(spec.axes), k + 1)
        x, ticks = _positions(axis, table.column(axis.key).to_pylist())
        ax.scatter(x[done], peaks[done], s=8, alpha=0.6, label="completed")
        if diverged.any():
            ax.scatter(x[diverged], np.full(diverged.sum(), top), marker="x", color="red", label="diverged")
            ax.legend(fontsize=7)
        if done.any() and np.all(peaks[done] > 0):
            ax.set_yscale("log")
        if ticks is not None:
            ax.set_xticks(range(len(ticks)), ticks, rotation=30, fontsize=7)
        ax.set_xlabel(axis.key)
        ax.set_ylabel("max |e| [rad]")
        ax.grid(True, alpha=0.3)
    return fig


def _positions(axis: Axis, values: list[Any]) -> tuple[np.ndarray, list[str] | None]:
    """Numbers as they are; other values at the position of their kind in the axis's list."""
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float), None
    labels = sorted({_label(v) for v in values})
    return np.array([labels.index(_label(v)) for v in values], dtype=float), labels


def save_figures(table: pa.Table, spec: SweepSpec, path_for: Callable[[str], str | os.PathLike[str]]) -> list[str]:
    """Draw the spec's figures and save each at ``path_for(name)``; the names written.

    Raises:
        CtcError: matplotlib is not installed.
    """
    from ctc.runs.targets import require

    require("figures", "leave them out (--no-figures)")
    names = figure_names(spec)
    for name in names:
        fig = _heatmap(table, spec) if name == HEATMAP else _cdf(table) if name == CDF else _scatter(table, spec)
        fig.savefig(path_for(name), dpi=110)
    return list(names)
