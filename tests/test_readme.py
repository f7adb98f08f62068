"""The README's library example runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_library_example_runs():
    """The ```python block of "The library" section runs and its result tracks within the 1 ms-hold error."""
    text = README.read_text()
    section = text[text.index("## The library") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    scope: dict = {}
    exec(compile(code, str(README), "exec"), scope)
    result = scope["result"]
    assert result.status == "completed" and result.info["engine"] in ("generated", "kernel", "python")
    assert 1e-5 < result.max_abs_error().max() < 1e-2


def test_readme_quick_start_is_two_commands():
    """The quick start shows exactly `make demo` and `make test`."""
    text = README.read_text()
    block = re.search(r"## Quick start.*?```sh\n(.*?)```", text, re.S).group(1)
    commands = [line.split("#")[0].strip() for line in block.splitlines() if line.split("#")[0].strip()]
    assert commands == ["make demo", "make test"]
