"""Figures: of an identification (measured vs predicted torques, residuals, parameter bars), of an excitation.

Imports matplotlib (Agg backend) only when called.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ctc.identification.excitation import Excitation
    from ctc.identification.identify import Identification, Validation

#: The figure files, by name.
FIT_FIGURE = "torque_fit.png"
RESIDUAL_FIGURE = "residuals.png"
PARAMETER_FIGURE = "parameters.png"
VALIDATION_FIGURE = "torque_validation.png"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def torque_figure(t: np.ndarray, measured: np.ndarray, predicted: np.ndarray, names: list[str], title: str):
    """Measured and predicted torque per joint over time, with the difference."""
    plt = _pyplot()
    nv = measured.shape[1]
    fig, axes = plt.subplots(nv, 1, figsize=(8, 1.4 + 1.9 * nv), squeeze=False, sharex=True)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(t, measured[:, i], color="C0", lw=1.0, label="measured")
        ax.plot(t, predicted[:, i], "--", color="C1", lw=1.0, label="predicted")
        ax.plot(t, measured[:, i] - predicted[:, i], color="C3", lw=0.7, alpha=0.8, label="measured − predicted")
        ax.set_title(names[i], fontsize=9)
        ax.set_ylabel("τ [N m]", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def residual_figure(ident: Identification):
    """Histogram of the torque residuals per joint, with the normal density of the estimated noise."""
    plt = _pyplot()
    res = ident.fit.residual
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, name in enumerate(ident.robot.dof_names):
        ax.hist(res[:, i], bins=50, density=True, alpha=0.45, label=f"{name} (σ̂ = {ident.fit.noise_std[i]:.3g} N m)")
    sigma = float(np.max(ident.fit.noise_std))
    if sigma > 0:
        x = np.linspace(-4 * sigma, 4 * sigma, 200)
        ax.plot(
            x, np.exp(-0.5 * (x / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi)), "k--", lw=1, label="normal, largest σ̂"
        )
    ax.set_xlabel("residual τ − Y_b Φ̂_b [N m]")
    ax.set_ylabel("density [1/(N m)]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{ident.robot.name}: torque residuals ({ident.fit.method.upper()})", fontsize=10)
    fig.tight_layout()
    return fig


def parameter_figure(ident: Identification):
    """The base parameters with their intervals and nominal values, each scaled to fit in [−1, 1].

    The scale of a parameter is max(|nominal|, |value| + half its interval), so a parameter whose
    nominal value is 0 shows whether its interval holds 0.
    """
    plt = _pyplot()
    values, nominal, lo_hi = ident.values, ident.nominal, ident.intervals
    half = 0.5 * (lo_hi[:, 1] - lo_hi[:, 0])
    scale = np.maximum(np.maximum(np.abs(values) + half, np.abs(nominal)), 1e-300)
    y = np.arange(len(values))
    fig, ax = plt.subplots(figsize=(8, 1.2 + 0.32 * len(values)))
    err = np.abs(lo_hi - values[:, None]).T / scale
    ax.barh(
        y, values / scale, xerr=err, color="C0", alpha=0.7, capsize=3, label=f"identified, {ident.level:.0%} interval"
    )
    ax.plot(nominal / scale, y, "k|", markersize=12, mew=2, label="nominal (URDF)")
    ax.set_yticks(y, [f"{n}  ({e})" if e != n else n for n, e in zip(ident.names, ident.expressions, strict=True)])
    ax.tick_params(axis="y", labelsize=6)
    ax.invert_yaxis()
    ax.set_xlabel("value / max(|nominal|, |value| + interval half-width)")
    ax.grid(True, axis="x", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"{ident.robot.name}: {len(values)} base parameters", fontsize=10)
    fig.tight_layout()
    return fig


def save_figures(
    ident: Identification, out: Path | Callable[[str], Path], validation: Validation | None = None
) -> list[Path]:
    """Write torque_fit.png, residuals.png, parameters.png (and torque_validation.png with a validation).

    Args:
        ident: the identification.
        out: a folder, or a function giving the path for a file name (``RunDir.path_for``).
        validation: a validation run to plot, if any.
    """
    plt = _pyplot()
    path_for = out if callable(out) else (lambda name: Path(out) / name)
    data = ident.data
    names = ident.robot.dof_names
    figures = {
        FIT_FIGURE: torque_figure(
            data.t, data.tau, ident.predict(data.q, data.v, data.a), names, f"{ident.robot.name}: fit ({data.source})"
        ),
        RESIDUAL_FIGURE: residual_figure(ident),
        PARAMETER_FIGURE: parameter_figure(ident),
    }
    if validation is not None:
        figures[VALIDATION_FIGURE] = torque_figure(
            validation.times,
            validation.measured,
            validation.predicted,
            names,
            f"{ident.robot.name}: held-out prediction ({validation.source}), RMS {validation.rms_total:.3g} N m",
        )
    paths = []
    for name, fig in figures.items():
        path = path_for(name)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def excitation_figure(exc: Excitation):
    """Positions and velocities over one period, and cond of the random series against the optimum."""
    plt = _pyplot()
    t = np.linspace(0.0, exc.trajectory.period, 1001)
    s = exc.trajectory.sample(t)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8))
    for i, name in enumerate(exc.robot.dof_names):
        axes[0].plot(t, s.q[:, i], label=name)
        axes[1].plot(t, s.v[:, i], label=name)
    axes[0].set_ylabel("q_des [rad]")
    axes[1].set_ylabel("v_des [rad/s]")
    axes[1].set_xlabel("time t [s]")
    axes[2].hist(np.log10(exc.random_conds), bins=20, color="C7", label=f"{len(exc.random_conds)} random series")
    axes[2].axvline(np.log10(exc.cond), color="C3", lw=2, label=f"optimised: cond = {exc.cond:.3g}")
    axes[2].axvline(np.log10(exc.random_median_cond), color="k", ls="--", label="random median")
    axes[2].set_xlabel("log10 cond(W_b)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(
        f"{exc.robot.name}: {exc.trajectory.harmonics} harmonics, period {exc.trajectory.period:g} s; "
        f"{exc.improvement:.1f}× lower cond than the random median",
        fontsize=10,
    )
    fig.tight_layout()
    return fig
