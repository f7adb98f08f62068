"""The site's generated reference pages: the command line (from the parser) and the configuration (from the spec).

Neither page is written by hand, so neither can fall behind the code: ``reference/cli.md`` lists every command
of :func:`ctc.cli.build_parser` with every flag, its metavar, default and help; ``reference/config.md`` lists
every key of a run spec file, section by section, from the fields of :class:`ctc.RunSpec`'s dataclasses (type
from the annotation, default from the field, meaning and unit from the class docstring's ``Attributes``), and
every trajectory kind with its keys. ``scripts/docs_hooks.py`` adds both pages to the MkDocs build;
``python scripts/docs_pages.py DIR`` writes them into DIR.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
import sys
from pathlib import Path
from typing import Any

__all__ = ["PAGES", "cli_page", "config_page", "docstring_attributes", "markdown"]


# ---------------------------------------------------------------- the command line


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, tuple[argparse.ArgumentParser, str]]:
    """Each command's parser and its one-line help, in the order ``ctc --help`` lists them."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help or "" for a in action._choices_actions}
    return {name: (sub, helps.get(name, "")) for name, sub in action.choices.items()}


def markdown(text: str) -> str:
    """Docstring markup as markdown: ````x```` as ``x``, ``:func:`~a.b``` as ``b``, table bars escaped."""
    text = re.sub(r":\w+:`~?([^`]*?)`", lambda m: "`" + m.group(1).rsplit(".", 1)[-1] + "`", text)
    return text.replace("``", "`").replace("|", "\\|")


def _flag_row(action: argparse.Action) -> str:
    names = ", ".join(f"`{s}`" for s in action.option_strings) or f"`{action.metavar or action.dest}`"
    takes = "" if action.nargs == 0 else f" `{action.metavar or action.dest.upper()}`"
    default = action.default
    shown = "" if default in (None, False, argparse.SUPPRESS) or action.nargs == 0 else f"`{default}`"
    text = markdown((action.help or "").replace("%%", "%").replace("\n", " "))
    if action.choices and not isinstance(action.choices, dict):
        text += " (one of " + ", ".join(f"`{c}`" for c in action.choices) + ")"
    return f"| {names}{takes} | {shown} | {text} |"


def cli_page() -> str:
    """The markdown of the command-line reference: every command, its description and every flag."""
    from ctc.cli import build_parser

    parser = build_parser()
    out = [
        "# The command line",
        "",
        "Generated from the parser of `ctc` (`ctc COMMAND --help` prints the same). Exit codes: 0 success, 1 a",
        "check or run that failed on its own terms, 2 bad input (one line naming the problem), 130 interrupted",
        "(Ctrl-C or SIGTERM; what was done is written), 141 stdout closed by its reader.",
        "",
    ]
    for name, (sub, help_) in _subparsers(parser).items():
        about = (sub.description or help_).strip()
        out += [f"## `ctc {name}`", "", about, "", "```text", sub.format_usage().strip()]
        out += ["```", "", "| flag | default | meaning |", "|---|---|---|"]
        out += [_flag_row(a) for a in sub._actions if not isinstance(a, argparse._HelpAction)]
        if sub.epilog:
            out += ["", sub.epilog.strip()]
        out.append("")
    return "\n".join(out)


# ---------------------------------------------------------------- the configuration


def docstring_attributes(cls: type) -> dict[str, str]:
    """The ``Attributes:`` entries of a class docstring (Google style), by name, continuation lines joined."""
    doc = inspect.getdoc(cls) or ""
    found: dict[str, str] = {}
    if "Attributes:" not in doc:
        return found
    body = doc.split("Attributes:", 1)[1]
    current = None
    for line in body.splitlines():
        entry = re.match(r"^    (\w+)(?: \([^)]*\))?: (.*)$", line)
        if entry:
            current = entry.group(1)
            found[current] = entry.group(2).strip()
        elif current and line.startswith("        "):
            found[current] += " " + line.strip()
        elif line.strip() and not line.startswith(" "):
            break
    return found


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        if dataclasses.is_dataclass(value):
            return "(a table)"
    else:
        return "required"
    return "none" if value is None else f"`{value!r}`".replace("|", "\\|")


def _section_rows(cls: type, prefix: str) -> tuple[list[str], list[tuple[str, type]]]:
    """The table rows of a section's keys, and the nested tables (dotted prefix, class) it holds."""
    from ctc.spec import schema
    from ctc.spec.paths import table_class

    meaning = docstring_attributes(cls)
    rows, nested = [], []
    types = schema.field_types(cls)
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        tp = types[f.name]
        expected = f.metadata.get("what") or schema.what(tp)
        inner = table_class(tp)
        if inner is not None and dataclasses.is_dataclass(inner):
            nested.append((f"{prefix}.{f.name}", inner))
        text = markdown(meaning.get(f.name, ""))
        rows.append(f"| `{f.name}` | {expected.replace('|', '/')} | {_default(f)} | {text} |")
    return rows, nested


def _trajectory_kinds() -> list[str]:
    from ctc.trajectories import config

    out = ["## `[trajectory]`", "", "The desired motion: `kind` and that kind's keys (a `?` marks an optional key;",
           "what each holds: `joint` one number or one per joint, `rows` one row per point, `times` the times [s],",
           "`limit` `\"urdf\"` or numbers, `pose` `[x, y, z(, rx, ry, rz)]` in m and rad).",
           "See the trajectories guide.", "",
           "| kind | keys |", "|---|---|"]  # fmt: skip
    for kind, keys in config._SCHEMAS.items():
        listed = ", ".join(f"`{k}` ({v})" for k, v in keys.items()) or "(none)"
        out.append(f"| `{kind}` | {listed} |")
    return [*out, ""]


def config_page() -> str:
    """The markdown of the configuration reference: every key of every section of a run spec file."""
    import ctc

    out = [
        "# The configuration file",
        "",
        "Generated from the fields of `ctc.RunSpec`: a run's `config.toml`, the file `ctc simulate --config` reads",
        "and a sweep's `base`. Every key, its type, its default and its meaning with its unit. A section or key",
        "left out takes its default; an unknown key is refused by name.",
        "",
    ]
    for f in dataclasses.fields(ctc.RunSpec):
        if f.name == "trajectory":
            out += _trajectory_kinds()
            continue
        pending: list[tuple[str, Any]] = [(f.name, f.default_factory())]  # type: ignore[misc]
        while pending:
            prefix, section = pending.pop(0)
            cls = section if isinstance(section, type) else type(section)
            rows, nested = _section_rows(cls, prefix)
            summary = markdown((inspect.getdoc(cls) or "").split("\n\n")[0].replace("\n", " "))
            out += [f"## `[{prefix}]`", "", summary, "", "| key | type | default | meaning |", "|---|---|---|---|"]
            out += [*rows, ""]
            pending += nested
    return "\n".join(out)


#: The generated pages: their path in the site and the function that writes each.
PAGES = {"reference/cli.md": cli_page, "reference/config.md": config_page}


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "site-pages")
    for path, page in PAGES.items():
        (folder / path).parent.mkdir(parents=True, exist_ok=True)
        (folder / path).write_text(page())
        print(folder / path)
