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
