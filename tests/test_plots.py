"""The figures of a run (Figs. 2-5): names are drawn as plain text, whatever they hold."""

from __future__ import annotations

import numpy as np

from ctc.result import FIELDS, SimulationResult
from ctc.runs.plots import FIGURES, save_figures


def test_names_that_break_matplotlibs_math_parser_are_plain_text(tmp_path):
    r"""Joint and robot names such as "$\frac{$" (invalid mathtext) give the four figures, no ValueError."""
    names = ["$\\frac{$", "a_$x^$", "50% $"]
    rows = 5
    arrays = {"t": np.linspace(0.0, 0.4, rows)}
    for name, _, _ in FIELDS:
        arrays[name] = np.zeros((rows, len(names)))
    result = SimulationResult(**arrays, q_names=names, v_names=names, info={"robot": "$\\sqrt{$", "control_mode": "x"})
    paths = save_figures(result, tmp_path)
    assert [p.name for p in paths] == list(FIGURES)
    assert all(p.stat().st_size > 1000 for p in paths)
