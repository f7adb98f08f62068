"""The README's quick start, and the library guide's example (docs/guides/library.md), run as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
LIBRARY = ROOT / "docs" / "guides" / "library.md"


def library_blocks() -> list[str]:
    """The ```python blocks of the library guide's first part (up to its first sub-heading), in order."""
    text = LIBRARY.read_text()
    section = text[text.index("# The library") :]
    end = section.find("\n## ", 1)
    return re.findall(r"```python\n(.*?)```", section if end < 0 else section[:end], re.S)


def test_readme_library_example_runs():
    """The first ```python block of "The library" runs and its result tracks within the 1 ms-hold error."""
    scope: dict = {}
    exec(compile(library_blocks()[0], str(LIBRARY), "exec"), scope)
    result = scope["result"]
    assert result.status == "completed" and result.info.engine in ("generated", "kernel", "python")
    assert 1e-5 < result.max_abs_error().max() < 1e-2


def test_readme_library_blocks_run_in_turn_with_the_public_names(tmp_path, monkeypatch):
    """Every block of "The library" runs after the ones before it (in a scratch folder), with ctc.* names only.

    The run spec made from objects, saved and run again into a folder, gives the run the objects give.
    """
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    blocks = library_blocks()
    assert len(blocks) >= 3
    for code in blocks:
        assert "ctc.plant." not in code and "ctc.simulation." not in code  # no module paths: the public names
        exec(compile(code, str(LIBRARY), "exec"), scope)
    spec, again = scope["spec"], scope["again"]
    direct = scope["ctc"].simulate(scope["plant"], scope["adaptive"], scope["ctc"].paper_trajectory(), duration=2.0)
    assert (tmp_path / "adaptive.toml").is_file() and (tmp_path / "runs/adaptive/config.toml").is_file()
    assert spec.simulation.duration == 2.0 and spec.plant.payload[0].mass == 0.5
    for name in ("q", "v", "tau", "phi"):
        assert (getattr(again, name) == getattr(direct, name)).all(), name  # bit for bit


def test_readme_quick_start_is_two_commands():
    """The quick start shows exactly `make demo` and `make test`."""
    text = README.read_text()
    block = re.search(r"## Quick start.*?```sh\n(.*?)```", text, re.S).group(1)
    commands = [line.split("#")[0].strip() for line in block.splitlines() if line.split("#")[0].strip()]
    assert commands == ["make demo", "make test"]


@pytest.mark.slow
def test_readme_shell_example_runs_command_by_command(tmp_path, monkeypatch, capsys):
    """Every `ctc` command of the README's "From the shell" block exits 0, in order, in a scratch folder."""
    import shlex
    import shutil

    from ctc.cli import main

    text = README.read_text()
    block = re.search(r"## From the shell.*?```sh\n(.*?)```", text, re.S).group(1)
    commands = [c.strip() for line in block.splitlines() for c in line.split("#")[0].split("&&") if c.strip()]
    assert len(commands) >= 5
    shutil.copytree(ROOT / "docs", tmp_path / "docs")
    monkeypatch.chdir(tmp_path)
    for command in commands:
        argv = shlex.split(command)
        assert argv[0] == "ctc", command
        assert main([*argv[1:], "--quiet"] if argv[1] != "view" else argv[1:]) == 0, (command, capsys.readouterr().err)
