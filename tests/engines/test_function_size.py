"""Every function of ``ctc/engines/`` is short and simple: at most 80 lines, McCabe complexity at most 15.

The complexity is counted here on the syntax tree, a little more strictly than ruff's C901: 1, plus
one per ``if``/``elif``, conditional expression, ``for``, ``while``, ``except`` clause, ``match`` case,
comprehension loop and comprehension ``if``, nested function, and one per extra operand of ``and`` /
``or`` (``with``, ``else`` and ``finally`` add nothing). Lines run from the ``def`` line to the last
line of the body, docstring included.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import pytest

ENGINES = Path(__file__).resolve().parents[2] / "ctc" / "engines"
MAX_LINES = 80
MAX_COMPLEXITY = 15

Function = ast.FunctionDef | ast.AsyncFunctionDef
BRANCHES = (ast.If, ast.IfExp, ast.For, ast.AsyncFor, ast.While, ast.ExceptHandler, ast.match_case)


class Measure(NamedTuple):
    """One function's size: where it is, its dotted name, its lines and its McCabe complexity."""

    where: str
    name: str
    lines: int
    complexity: int


def complexity(function: Function) -> int:
    """McCabe complexity of a function, its nested functions' branches included (see the module docstring)."""
    count = 1
    for node in ast.walk(function):
        if node is function:
            continue
        if isinstance(node, BRANCHES):
            count += 1
        elif isinstance(node, ast.BoolOp):
            count += len(node.values) - 1
        elif isinstance(node, ast.comprehension):
            count += 1 + len(node.ifs)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            count += 1
    return count


def measures(source: str, where: str) -> list[Measure]:
    """Every function and method in ``source`` (nested ones too), named ``Class.method`` / ``outer.inner``."""
    found: list[Measure] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = prefix + child.name
                lines = (child.end_lineno or child.lineno) - child.lineno + 1
                found.append(Measure(f"{where}:{child.lineno}", name, lines, complexity(child)))
                visit(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return found


def too_big(found: list[Measure]) -> list[str]:
    """The functions over either limit, each named with where it is and what it measures."""
    return [
        f"{m.where} {m.name}: {m.lines} lines, complexity {m.complexity}"
        for m in found
        if m.lines > MAX_LINES or m.complexity > MAX_COMPLEXITY
    ]


def engine_measures() -> list[Measure]:
    """Every function of every module under ``ctc/engines/``."""
    root = ENGINES.parent.parent
    return [
        m
        for path in sorted(ENGINES.rglob("*.py"))
        for m in measures(path.read_text(encoding="utf-8"), path.relative_to(root).as_posix())
    ]


def test_every_engine_function_is_short_and_simple():
    """No function or method under ctc/engines/ has more than 80 lines or a complexity above 15."""
    found = engine_measures()
    modules = {m.where.rpartition(":")[0] for m in found}
    assert {
        f"ctc/engines/{name}.py" for name in ("python_loop", "kernel", "contract", "dynamics_writer/writer")
    } <= modules
    assert too_big(found) == []


def test_the_check_names_a_long_or_tangled_function():
    """A planted 81-line function and a planted complexity-16 method fail the check, by name; their twins pass."""
    body = "".join(f"    x{i} = {i}\n" for i in range(80))
    branches = "".join(f"        if x == {i}:\n            return {i}\n" for i in range(15))
    planted = (
        f"def long_one():\n{body}\n"  # 81 lines
        f"def just_short():\n{body[: body.rindex('    x79')]}\n"  # 80 lines
        f"class C:\n    def tangled(self, x):\n{branches}\n"  # 15 ifs: complexity 16
        f"    def simple(self, x):\n        return x\n"
    )
    found = {m.name: m for m in measures(planted, "planted.py")}
    assert (found["long_one"].lines, found["just_short"].lines) == (81, 80)
    assert (found["C.tangled"].complexity, found["C.simple"].complexity) == (16, 1)
    assert too_big(list(found.values())) == [
        "planted.py:1 long_one: 81 lines, complexity 1",
        f"{found['C.tangled'].where} C.tangled: 31 lines, complexity 16",
    ]


#: Small functions with their hand-counted complexity, one kind of branch each.
KNOWN = {
    "straight": ("def f(x):\n    return x", 1),
    "if-elif-else": ("def f(x):\n    if x:\n        return 1\n    elif x > 1:\n        return 2\n    return 3", 3),
    "and-or": ("def f(a, b, c):\n    return a and b or c", 3),  # (a and b) or c: two extra operands
    "ternary": ("def f(x):\n    return 1 if x else 2", 2),
    "comprehension": ("def f(xs):\n    return [x for x in xs if x if x > 1]", 4),
    "loops": ("def f(xs):\n    for x in xs:\n        while x:\n            x -= 1\n    else:\n        pass", 3),
    "try": (
        "def f():\n    try:\n        g()\n    except A:\n        pass\n    except B:\n        pass\n"
        "    else:\n        pass\n    finally:\n        pass",
        3,
    ),
    "with-match": (
        "def f(x):\n    with x:\n        pass\n    match x:\n        case 1:\n            pass\n"
        "        case _:\n            pass",
        3,
    ),
    "nested": ("def f(x):\n    def g(y):\n        if y:\n            return y\n    return g", 3),
}


@pytest.mark.parametrize("case", sorted(KNOWN))
def test_complexity_counts_each_kind_of_branch(case):
    """The counter gives hand-counted complexities: one per branch of each kind, nested functions included."""
    source, expected = KNOWN[case]
    [outer, *_] = measures(source + "\n", "x.py")
    assert outer.complexity == expected


def test_the_counter_is_no_laxer_than_ruff():
    """On every function under ctc/engines/, ruff's C901 complexity is at most the one counted here."""
    ruff = Path(sys.executable).with_name("ruff")
    if not ruff.exists():
        pytest.skip(f"ruff is not installed beside {sys.executable}")
    command = [str(ruff), "check", "--no-cache", "--select", "C901", "--config", "lint.mccabe.max-complexity = 0",
               "--output-format", "concise", "--exit-zero", str(ENGINES)]  # fmt: skip
    report = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    theirs = {
        (Path(m[1]).resolve(), int(m[2])): int(m[3])
        for m in re.finditer(r"^(.+?):(\d+):\d+: C901 `.+?` is too complex \((\d+) > 0\)", report, re.MULTILINE)
    }
    root = ENGINES.parent.parent
    ours = {(root / path, int(line)): m for m in engine_measures() for path, _, line in [m.where.rpartition(":")]}
    assert len(theirs) == len(ours) > 50
    laxer = [f"{m.where} {m.name}: {m.complexity} < ruff's {theirs[key]}" for key, m in ours.items()
             if m.complexity < theirs[key]]  # fmt: skip
    assert laxer == []
