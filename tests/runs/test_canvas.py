"""The quick matplotlib import draws the same figures and leaves matplotlib as it found it (issue 25, item 4)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

DRAW = """
import sys
{setup}
fig = new_figure(4, 3, 80)
ax = fig.subplots()
ax.plot([0, 1, 2], [0, 1, 4], "--", label="q")
ax.set_title("joint 1"); ax.legend(); ax.grid(True)
fig.savefig(sys.argv[1])
import matplotlib.artist, matplotlib.lines
print(matplotlib.artist.kwdoc.__module__, matplotlib.artist.kwdoc.__name__)
print("agg_filter" in matplotlib.lines.Line2D.set.__doc__)  # the first property kwdoc lists
"""
QUICK = "from ctc.runs.canvas import new_figure"
PLAIN = """
from matplotlib.figure import Figure
from matplotlib.backends.backend_agg import FigureCanvasAgg
def new_figure(w, h, dpi):
    fig = Figure(figsize=(w, h), dpi=dpi); FigureCanvasAgg(fig); return fig
"""
ALREADY = "import matplotlib.figure\n" + QUICK


def _draw(setup: str, out: Path) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", DRAW.format(setup=setup), str(out)], capture_output=True, text=True, check=True
    )
    return done.stdout.split("\n")


def test_the_quick_import_draws_the_same_png_as_a_plain_one(tmp_path):
    quick, plain = tmp_path / "quick.png", tmp_path / "plain.png"
    _draw(QUICK, quick)
    _draw(PLAIN, plain)
    assert quick.read_bytes() == plain.read_bytes()


def test_the_quick_import_puts_kwdoc_back_and_shortens_only_the_set_docstrings(tmp_path):
    kwdoc, listed = _draw(QUICK, tmp_path / "a.png")[:2]
    assert kwdoc == "matplotlib.artist kwdoc"  # the original function, put back
    assert listed == "False"  # Line2D.set's docstring was built during the quick import: the short text
    kwdoc, listed = _draw(PLAIN, tmp_path / "b.png")[:2]
    assert listed == "True"


def test_matplotlib_imported_before_is_left_alone(tmp_path):
    assert _draw(ALREADY, tmp_path / "c.png")[1] == "True"
