"""The examples: one runnable script per user story, each also a notebook, each run here and writing its figures.

Every ``examples/*.py`` is a jupytext "percent" script paired with ``examples/*.ipynb`` (the same cells); the
notebooks are executed top to bottom in a fresh kernel (nbclient), in a scratch folder, with
``CTC_EXAMPLES_OUT`` pointing there, and each must write the figures the site shows.
"""

from __future__ import annotations

import os
from pathlib import Path

import jupytext
import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

#: The user stories and the figures each example writes (the site embeds them from docs/figures/).
STORIES = {
    "paper": ["paper_positions.png", "paper_errors.png"],
    "own_urdf": ["own_urdf_errors_torques.png"],
    "unknown_payload": ["unknown_payload_errors.png"],
    "sweep_gains_payload": ["sweep_heat_map.png"],
    "identify_and_control": ["identified_vs_measured.png"],
    "adaptive": ["adaptive_hold.png"],
    "task_space": ["task_space_line.png"],
    "export": ["export_replay.png"],
    "analysis": ["analysis_errors.png", "analysis_region.png", "joint1_bode.png", "joint1_nyquist.png"],
}


def test_every_story_has_a_script_and_its_notebook_and_nothing_else():
    scripts = {p.stem for p in EXAMPLES.glob("*.py")}
    notebooks = {p.stem for p in EXAMPLES.glob("*.ipynb")}
    assert scripts == set(STORIES) and notebooks == set(STORIES)


@pytest.mark.parametrize("name", sorted(STORIES))
def test_the_notebook_holds_the_scripts_cells(name):
    """The pair is in sync: the notebook's cells are the script's, in order, kind and source (jupytext --sync)."""
    script = jupytext.read(EXAMPLES / f"{name}.py")
    notebook = nbformat.read(EXAMPLES / f"{name}.ipynb", as_version=4)
    assert [(c.cell_type, c.source) for c in notebook.cells] == [(c.cell_type, c.source) for c in script.cells]
    assert all(not c.get("outputs") for c in notebook.cells if c.cell_type == "code")  # committed without outputs


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(STORIES))
def test_the_notebook_runs_and_writes_its_figures(name, tmp_path, monkeypatch):
    monkeypatch.setenv("CTC_EXAMPLES_OUT", str(tmp_path / "out"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    notebook = nbformat.read(EXAMPLES / f"{name}.ipynb", as_version=4)
    client = NotebookClient(notebook, timeout=1200, kernel_name="python3", resources={"metadata": {"path": tmp_path}})
    client.execute(env=dict(os.environ))
    errors = [o for c in notebook.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert errors == []
    for figure in STORIES[name]:
        path = tmp_path / "out" / name / figure
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", figure
