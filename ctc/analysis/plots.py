"""Figures of an analysis: Bode and Nyquist of each joint's loop gain with its margins, and its stability region.

python-control draws the Bode (``control.bode_plot``, margins shown) and Nyquist (``control.nyquist_plot``)
plots of L(z) (:func:`ctc.analysis.margins.loop_gain`); the Nyquist plot gets the unit circle, −1, the
phase-margin point and the gain-margin crossing marked. The region is ρ over the (K_p, K_d) plane
(:func:`ctc.analysis.region.stability_region`) with its ρ = 1 boundary and the run's gains marked.
matplotlib and python-control are imported when a figure is drawn.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ctc.analysis.margins import frequencies, loop_gain, response
from ctc.analysis.region import stability_region

if TYPE_CHECKING:
    from ctc.analysis.report import Analysis, JointAnalysis

__all__ = ["bode_figure", "nyquist_figure", "region_figure", "write_figures"]


def _pyplot() -> Any:
    try:
        import matplotlib

        if not os.environ.get("DISPLAY") and "pyplot" not in str(matplotlib.get_backend()).lower():
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        from ctc.exceptions import CtcError

        raise CtcError("figures need matplotlib: pip install 'ctc[plots]'") from None
    return plt


def bode_figure(joint: JointAnalysis) -> Any:
    """The Bode plot of the joint's L(e^{jωT}) up to Nyquist, gain and phase margins marked (python-control)."""
    import control as ct

    plt = _pyplot()
    fig = plt.figure(figsize=(7, 6))
    w = frequencies(joint.loop, 2000)
    ct.bode_plot(loop_gain(joint.loop), w, display_margins=True, title=f"{joint.joint}: loop gain L(z)")
    return fig


def nyquist_figure(joint: JointAnalysis) -> Any:
    """The Nyquist plot of L, the unit circle, −1 and the margin points marked."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    loop = joint.loop
    w = frequencies(loop, 4000)
    h = response(loop_gain(loop), w, loop.period)
    keep = np.abs(h) < 20.0  # the double integrator's branch to infinity, cut
    ax.plot(h.real[keep], h.imag[keep], label="L(e^{jωT}), ω > 0")
    ax.plot(h.real[keep], -h.imag[keep], "--", color="C0", alpha=0.5, label="ω < 0")
    th = np.linspace(0, 2 * math.pi, 361)
    ax.plot(np.cos(th), np.sin(th), ":", color="grey", label="|L| = 1")
    ax.plot([-1], [0], "r+", markersize=14, label="−1")
    m = joint.margins
    if math.isfinite(m.gain_crossover_rad_s):
        p = response(loop_gain(loop), np.array([m.gain_crossover_rad_s]), loop.period)[0]
        ax.plot([p.real], [p.imag], "o", color="C2", label=f"phase margin {m.phase_margin_deg:.3g}°")
    if math.isfinite(m.phase_crossover_rad_s):
        p = response(loop_gain(loop), np.array([m.phase_crossover_rad_s]), loop.period)[0]
        ax.plot([p.real], [p.imag], "s", color="C3", label=f"gain margin {m.gain_margin_db:.3g} dB")
    ax.set_xlim(-3, 1.5)
    ax.set_ylim(-2.5, 2.5)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.set_title(f"{joint.joint}: Nyquist, ρ = {joint.spectral_radius:.4g}")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(True, alpha=0.3)
    return fig


def region_figure(joint: JointAnalysis, n: int = 61) -> Any:
    """ρ over (K_p, K_d), its ρ = 1 boundary, the run's gains and the K_p limit marked."""
    plt = _pyplot()
    region = stability_region(joint.loop, n=n)
    fig, ax = plt.subplots(figsize=(7, 5))
    rho = np.clip(region.spectral_radius, 0.8, 1.2)  # blue: decays per period, red: grows; white at ρ = 1
    mesh = ax.pcolormesh(region.kp, region.kd, rho, shading="auto", cmap="RdBu_r", vmin=0.8, vmax=1.2)
    fig.colorbar(mesh, ax=ax, label="spectral radius ρ (clipped to 0.8 … 1.2)")
    ax.contour(region.kp, region.kd, region.spectral_radius, levels=[1.0], colors="k", linewidths=2)
    ax.plot(
        [joint.loop.kp],
        [joint.loop.kd],
        "r*",
        markersize=14,
        label=f"run: K_p {joint.loop.kp:.4g}, K_d {joint.loop.kd:.4g}",
    )
    if math.isfinite(joint.kp_limit):
        ax.plot([joint.kp_limit], [joint.loop.kd], "kx", markersize=10, label=f"K_p limit {joint.kp_limit:.4g}")
    loop = joint.loop
    ax.set_xlabel("K_p [1/s²]")
    ax.set_ylabel("K_d [1/s]")
    ax.set_title(
        f"{joint.joint}: stable where ρ < 1 (inside the black line); T = {loop.period:g} s, d = {loop.delay_periods}, "
        f"T_a = {loop.actuator_time_constant:g} s, {loop.velocity}",
        fontsize=9,
    )
    ax.legend(loc="upper right", fontsize=8)
    return fig


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name) or "joint"


def write_figures(analysis: Analysis, out: str | os.PathLike[str]) -> list[Path]:
    """Write ``<joint>_bode.png``, ``<joint>_nyquist.png`` and ``<joint>_region.png`` for each joint into ``out``."""
    plt = _pyplot()
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for joint in analysis.joints:
        for kind, draw in (("bode", bode_figure), ("nyquist", nyquist_figure), ("region", region_figure)):
            fig = draw(joint)
            path = folder / f"{_safe(joint.joint)}_{kind}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
    return written
