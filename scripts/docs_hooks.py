"""MkDocs hook (``hooks:`` in mkdocs.yml): adds the generated reference pages of :mod:`docs_pages` to the build.

The pages are made in memory at every build (``make docs``), so the site's command-line and configuration
references are those of the code being built; nothing generated is written into ``docs/``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

sys.path.insert(0, str(Path(__file__).resolve().parent))

from docs_pages import PAGES


def on_files(files: Files, config: Any) -> Files:
    """Add ``reference/cli.md`` and ``reference/config.md``, generated from the parser and the run spec."""
    for path, page in PAGES.items():
        files.append(File.generated(config, path, content=page()))
    return files
