"""A matplotlib figure on the Agg canvas, matplotlib imported without the cost of its ``set()`` docstrings.

Importing ``matplotlib.figure`` builds, for each of its ~100 artist classes, a ``set()`` docstring that
lists every property (``matplotlib.artist.kwdoc``): 0.25 s of the 0.6 s that import takes here, for
text nobody reads while ``ctc simulate`` writes four PNG files. :func:`new_figure` imports matplotlib
with that listing replaced by a pointer to matplotlib's documentation, then puts ``kwdoc`` back, so
the figures are the same and only ``help(SomeArtist.set)`` of the classes created during that import
is shorter. When matplotlib was imported already (a notebook, pyplot), nothing is replaced.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["SHORT_KWDOC", "new_figure"]

#: What the ``set()`` docstrings of the artists created by a quick import say instead of their properties.
SHORT_KWDOC = "Properties: see the class's setters (matplotlib's documentation lists them)."


def _import_matplotlib() -> None:
    """Import matplotlib's Figure and Agg canvas, ``kwdoc`` short-cut during the import (module docstring)."""
    if "matplotlib.figure" in sys.modules:
        return
    import matplotlib.artist

    kwdoc = matplotlib.artist.kwdoc
    matplotlib.artist.kwdoc = lambda artist: SHORT_KWDOC
    try:
        import matplotlib.backends.backend_agg
        import matplotlib.figure
    finally:
        matplotlib.artist.kwdoc = kwdoc


def new_figure(width: float, height: float, dpi: float) -> Figure:
    """An empty matplotlib ``Figure`` of ``width`` × ``height`` inches at ``dpi``, on the Agg canvas (no pyplot)."""
    _import_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig
