"""The site: built offline and strict, its command-line and configuration references generated from the code.

``make docs`` is ``mkdocs build --strict``: a broken link, a missing page or image, or a docstring the API
reference cannot read fails the build, and so this test. The reference pages are made from the parser and the
run spec's fields at every build, so they list every command, flag and key there is.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

import ctc
from ctc.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]


def _docs_pages():
    spec = importlib.util.spec_from_file_location("docs_pages", ROOT / "scripts" / "docs_pages.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _commands() -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_the_cli_page_lists_every_command_and_every_flag():
    page = _docs_pages().cli_page()
    sections = page.split("\n## ")
    commands = _commands()
    assert len(sections) - 1 == len(commands)
    for name, parser in commands.items():
        section = next(s for s in sections if s.startswith(f"`ctc {name}`"))
        for action in parser._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help"):
                    assert f"`{flag}`" in section, (name, flag)


def _sections():
    """(dotted prefix, dataclass) of every table of a run spec file but the trajectory's."""
    out, pending = [], [(f.name, type(f.default_factory())) for f in dataclasses.fields(ctc.RunSpec)
                        if f.name != "trajectory"]  # fmt: skip
    from ctc.spec import schema
    from ctc.spec.paths import table_class

    while pending:
        prefix, cls = pending.pop(0)
        out.append((prefix, cls))
        for name, tp in schema.field_types(cls).items():
            inner = table_class(tp)
            if inner is not None and dataclasses.is_dataclass(inner):
                pending.append((f"{prefix}.{name}", inner))
    return out


def test_the_config_page_lists_every_key_of_every_section_with_its_default():
    page = _docs_pages().config_page()
    sections = _sections()
    assert {p for p, _ in sections} >= {"robot", "controller", "plant", "plant.payload", "sensor", "simulation"}
    for prefix, cls in sections:
        start = page.index(f"## `[{prefix}]`")
        end = page.find("\n## ", start + 1)
        section = page[start : end if end > 0 else None]
        for f in dataclasses.fields(cls):
            if f.init:
                assert f"| `{f.name}` |" in section, (prefix, f.name)
    assert "| `dt` | a number of seconds | `0.001` |" in page  # type, default, then the docstring's meaning
    from ctc.trajectories.config import TRAJECTORY_KINDS

    for kind in TRAJECTORY_KINDS:
        assert f"| `{kind}` |" in page, kind


def test_docstring_attributes_are_read_with_their_continuation_lines():
    class Section:
        """A section.

        Attributes:
            duration: simulated time [s], a whole
                number of steps.
            dt: the step [s].

        More text.
        """

    assert _docs_pages().docstring_attributes(Section) == {
        "duration": "simulated time [s], a whole number of steps.",
        "dt": "the step [s].",
    }


@pytest.mark.slow
def test_the_site_builds_offline_and_strict(tmp_path):
    """`mkdocs build --strict` (what `make docs` runs) ends with 0 and writes every page of the nav."""
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=1200,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    for page in ("index", "getting-started", "guides/paper", "reference/cli", "reference/config", "reference/api"):
        assert (tmp_path / "site" / f"{page}.html").is_file(), page
    api = (tmp_path / "site" / "reference" / "api.html").read_text()
    assert "ctc.simulation.simulate" in api and "Raises" in api  # the docstrings, not an empty page
