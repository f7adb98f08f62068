"""The figures of a run (Figs. 2-5): names are drawn as plain text, whatever they hold."""

from __future__ import annotations

import numpy as np

from ctc.record.info import RunInfo
from ctc.record.layout import FIELDS
from ctc.record.result import SimulationResult
from ctc.runs.plots import FIGURES, save_figures


def test_names_that_break_matplotlibs_math_parser_are_plain_text(tmp_path):
    r"""Joint and robot names such as "$\frac{$" (invalid mathtext) give the four figures, no ValueError."""
    names = ["$\\frac{$", "a_$x^$", "50% $"]
    rows = 5
    arrays = {"t": np.linspace(0.0, 0.4, rows)}
    for name, _, _ in FIELDS:
        arrays[name] = np.zeros((rows, len(names)))
    result = SimulationResult(
        **arrays, q_names=names, v_names=names, info=RunInfo(robot="$\\sqrt{$", control_mode="continuous")
    )
    paths = save_figures(result, tmp_path)
    assert [p.name for p in paths] == list(FIGURES)
    assert all(p.stat().st_size > 1000 for p in paths)


def test_long_lines_are_drawn_from_their_envelope(rng):
    """A 1e6-sample line keeps, per pixel column, its first, last, smallest and largest samples, in time order."""
    from ctc.runs.plots import PIXEL_COLUMNS, envelope

    t = np.arange(1_000_003) * 1e-3
    y = np.column_stack([np.sin(t) + 0.01 * rng.standard_normal(len(t)), np.cos(3 * t)])
    y[123_456, 0] = 50.0  # a one-sample spike
    te, ye = envelope(t, y)
    assert len(te) <= 4 * 2 * PIXEL_COLUMNS + PIXEL_COLUMNS and np.all(np.diff(te) > 0)
    assert ye[:, 0].max() == 50.0 and ye[:, 0].min() == y[:, 0].min() and ye[:, 1].min() == y[:, 1].min()
    assert te[0] == t[0] and te[-1] == t[-1]
    short_t, short_y = envelope(t[:5000], y[:5000])  # fewer than 4 samples a column: drawn whole
    assert len(short_t) == 5000 and short_y.shape == (5000, 2)


def _wheel_and_slider(rows: int = 200) -> tuple[SimulationResult, np.ndarray]:
    """A continuous joint turning on through 20 rad (as cos, sin) and a prismatic one, as a record; θ(t) too."""
    t = np.linspace(0.0, 5.0, rows)
    theta = 4.0 * t  # [rad], past 2π three times
    q = np.column_stack([np.cos(theta), np.sin(theta), 0.1 * t])  # (rows, nq = 3)
    q_des = np.column_stack([np.cos(theta + 0.01), np.sin(theta + 0.01), 0.1 * t])
    zeros = np.zeros((rows, 2))
    result = SimulationResult(
        t=t, q=q, v=zeros, q_des=q_des, v_des=zeros, a_des=zeros, tau=zeros, e=zeros, e_dot=zeros,
        q_names=["wheel[0]", "wheel[1]", "slider"], v_names=["wheel", "slider"], q_units=["1", "1", "m"],
        prismatic=[False, True], info=RunInfo(robot="cart", control_mode="continuous"),
    )  # fmt: skip
    return result, theta


def test_a_continuous_joint_is_plotted_as_its_unwrapped_angle_with_each_joints_unit():
    """positions.png: one axis per joint, the wheel's angle 0 → 20 rad (not cos, sin), "[rad]" and "[m]" axes."""
    from ctc.runs.plots import run_figure

    result, theta = _wheel_and_slider()
    fig = run_figure(result, "positions.png")
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in axes] == ["wheel", "slider"]
    assert [ax.get_ylabel() for ax in axes] == ["position [rad]", "position [m]"]
    actual, desired = (line.get_ydata() for line in axes[0].lines[:2])
    np.testing.assert_allclose(actual, theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(desired, theta + 0.01, rtol=0, atol=1e-12)
    torques = [ax.get_ylabel() for ax in run_figure(result, "torques.png").axes if ax.get_visible()]
    assert torques == ["joint torque τ [N m]", "joint torque τ [N]"]


def test_a_continuous_joints_angle_is_recorded_and_read_back(tmp_path):
    """The record holds position_wheel [rad] (the unwrapped angle) beside the cos, sin entries, in every format."""
    result, theta = _wheel_and_slider()
    assert "position_wheel [rad]" in result.columns() and "position_des_slider [m]" in result.columns()
    assert "q_wheel[0] [1]" in result.columns()
    for suffix in (".csv", ".parquet", ".npz"):
        back = SimulationResult.load(result.save(tmp_path / f"record{suffix}"))
        assert back.position is not None and back.q_units == ["1", "1", "m"]
        np.testing.assert_allclose(back.position[:, 0], theta, rtol=0, atol=1e-12)
        np.testing.assert_allclose(back.q, result.q, rtol=0, atol=0)


def test_robots_without_continuous_joints_keep_their_record_columns():
    """No position_* columns where the configuration already is the position (the paper's arm's record as before)."""
    rows = 3
    arrays = {name: np.zeros((rows, 2)) for name, _, _ in FIELDS}
    result = SimulationResult(t=np.zeros(rows), **arrays, q_names=["a", "b"], v_names=["a", "b"], q_units=["rad"] * 2)
    assert result.position is None and not any(c.startswith("position") for c in result.columns())
