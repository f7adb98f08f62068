"""Every ```python block of the README and of the site's pages (docs/**/*.md) runs, in order, as a reader would.

A block may need files a command makes first: the ``<!-- before: ctc ...; ctc ... -->`` comment right
above it (invisible on the rendered page) names those commands, which run through ``ctc.cli.main``
before the block. Each document runs in a scratch folder holding a copy of ``docs/`` (blocks read
``docs/...`` files as from the repository root), its blocks in one namespace, top to bottom.
"""

from __future__ import annotations

import re
import shlex
import shutil
import textwrap
from pathlib import Path

import pytest

from ctc.cli import main

ROOT = Path(__file__).resolve().parents[2]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
BLOCK = re.compile(r"^([ \t]*)```python\n(.*?)^\1```", re.S | re.M)
BEFORE = re.compile(r"<!-- before: (.*?) -->")


def blocks(text: str) -> list[tuple[list[str], str]]:
    """(the commands to run first, the code) of each ```python block, in order; indented blocks dedented."""
    out, start = [], 0
    for match in BLOCK.finditer(text):
        between = text[start : match.start()].rstrip().splitlines()
        last = between[-1].strip() if between else ""
        found = BEFORE.fullmatch(last)
        commands = [c.strip() for c in found.group(1).split(";")] if found else []
        out.append((commands, textwrap.dedent(match.group(2))))
        start = match.end()
    return out


def test_every_document_with_python_has_its_blocks_found():
    """The block finder sees every ```python fence of each document (indented ones in lists too)."""
    for doc in DOCUMENTS:
        text = doc.read_text()
        assert len(blocks(text)) == text.count("```python"), doc.name


WITH_PYTHON = [d for d in DOCUMENTS if "```python" in d.read_text()]


@pytest.mark.parametrize("doc", WITH_PYTHON, ids=lambda d: d.relative_to(ROOT).as_posix())
def test_every_python_block_runs(doc, tmp_path, monkeypatch, capsys):
    """Each block runs after the ones before it and its `before` commands (each exits 0)."""
    shutil.copytree(ROOT / "docs", tmp_path / "docs")
    monkeypatch.chdir(tmp_path)
    scope: dict = {"__name__": "__docs__"}
    for k, (commands, code) in enumerate(blocks(doc.read_text())):
        for command in commands:
            argv = shlex.split(command)
            assert argv[0] == "ctc", command
            assert main(argv[1:]) == 0, f"{doc.name} block {k + 1}: `{command}`: {capsys.readouterr().err}"
        exec(compile(code, f"{doc.name} block {k + 1}", "exec"), scope)
