"""The package's import graph: no cycles (eager or lazy), no private names across modules, no root imports."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "ctc"


def module_name(path: Path) -> str:
    """``ctc/a/b.py`` -> ``ctc.a.b``; ``ctc/a/__init__.py`` -> ``ctc.a``."""
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    """The package's Python modules by name."""
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def compiled() -> set[str]:
    """The compiled extension modules (``ctc/engines/_kernel.cpp`` builds ``ctc.engines._kernel``)."""
    return {module_name(p.with_suffix(".py")) for p in PACKAGE.rglob("*.cpp")}


def absolute_base(node: ast.ImportFrom, package: str) -> str:
    """The module a ``from X import ...`` names, a relative ``X`` made absolute from ``package``."""
    base = node.module or ""
    if node.level:
        anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
        base = ".".join([*anchor, base] if base else anchor)
    return base


def imports(path: Path, known: set[str]) -> list[tuple[str, list[str], int]]:
    """Every import in the file, at any depth (module level, functions, TYPE_CHECKING blocks).

    Returns:
        (the ctc module it loads, the names taken from it, line) for each import of a ctc module:
        ``from ctc.a import b`` loads ``ctc.a.b`` when that is a module, else ``ctc.a``.
    """
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "ctc":
                    found.append((alias.name, [], node.lineno))
        elif isinstance(node, ast.ImportFrom):
            base = absolute_base(node, package)
            if base.split(".")[0] != "ctc":
                continue
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.append((sub, [], node.lineno) if sub in known else (base, [alias.name], node.lineno))
    return found


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods) | compiled()
    return {name: {target for target, _, _ in imports(path, known) if target != name} for name, path in mods.items()}


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules (first = last), or None (depth-first search)."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_import_graph_has_no_cycle():
    """No chain of imports, module-level or inside functions, leads from a ctc module back to itself."""
    cycle = find_cycle(graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_cycle_finder_finds_a_planted_cycle():
    """The search itself works: a planted a -> b -> c -> a cycle is found, a tree is not."""
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_module_imports_the_package_root():
    """Modules import the module that defines a name, never the package root ``ctc`` (which imports them all)."""
    known = set(modules()) | compiled()
    offenders = [
        f"{module_name(path)}:{line}"
        for path in PACKAGE.rglob("*.py")
        if path != PACKAGE / "__init__.py"
        for target, _, line in imports(path, known)
        if target == "ctc"
    ]
    assert offenders == []


def test_no_private_name_is_imported_across_modules():
    """A name used across modules is public in its module: no ``from ctc.x import _y``."""
    known = set(modules()) | compiled()
    offenders = [
        f"{module_name(path)}:{line} imports {name} from {target}"
        for path in PACKAGE.rglob("*.py")
        for target, names, line in imports(path, known)
        for name in names
        if name.startswith("_") and name != "__version__"
    ]
    assert offenders == []


TESTS = PACKAGE.parent / "tests"


def _dotted(node: ast.expr) -> str | None:
    """``a.b.c`` of a chain of names and attributes, else None."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return ".".join([node.id, *reversed(parts)])


def private_uses(source: str, known: set[str]) -> list[str]:
    """Where a test reaches a private ctc name: ``from ctc.x import _y``, or ``x._y`` on a ctc module it imported."""
    tree = ast.parse(source)
    local: set[str] = set()  # the names that stand for ctc modules here
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            local.update((a.asname or a.name.split(".")[0]) for a in node.names if a.name.split(".")[0] == "ctc")
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "ctc":
            for a in node.names:
                if a.name.startswith("_") and not a.name.startswith("__"):
                    found.append(f"{node.lineno}: from {node.module} import {a.name}")
                if f"{node.module}.{a.name}" in known:
                    local.add(a.asname or a.name)
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            base = _dotted(node.value)
            if base is not None and base.split(".")[0] in local:
                found.append(f"{node.lineno}: {base}.{node.attr}")
    return sorted(found, key=lambda use: int(use.split(":")[0]))


def test_tests_use_no_private_name_of_ctc():
    """Tests hold ctc to its public names: no private import and no private attribute of a ctc module."""
    known = set(modules()) | compiled()
    offenders = [
        f"{p.relative_to(TESTS)}:{use}" for p in TESTS.rglob("*.py") for use in private_uses(p.read_text(), known)
    ]
    assert offenders == []


def test_the_private_use_finder_finds_planted_uses():
    """The search works: a private import and a private attribute of an imported ctc module are found."""
    known = set(modules())
    planted = "from ctc.simulation import _bound\nfrom ctc.engines import kernel\nkernel._run()\nimport ctc\nctc.a._b\n"
    assert private_uses(planted, known) == ["1: from ctc.simulation import _bound", "3: kernel._run", "5: ctc.a._b"]
    assert private_uses("from ctc.engines import kernel\nkernel.run_cases()\nx._y\n", known) == []


# ------------------------------------------------------------ import time, by sub-package


def _type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def import_time_targets(path: Path, known: set[str]) -> set[str]:
    """The ctc modules that importing the file runs.

    Its module-level imports (not inside functions or ``if TYPE_CHECKING:``) and, for each, the package
    ``__init__`` of every package on the way (the root's is lazy).
    """
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    nodes: list[ast.stmt] = []
    todo = list(tree.body)
    while todo:  # module level, including try/if blocks, excluding TYPE_CHECKING and definitions
        node = todo.pop()
        if isinstance(node, ast.If):
            if not _type_checking(node):
                todo += node.body + node.orelse
        elif isinstance(node, ast.Try):
            todo += node.body + node.orelse + node.finalbody + [s for h in node.handlers for s in h.body]
        elif isinstance(node, ast.Import | ast.ImportFrom):
            nodes.append(node)
    targets: set[str] = set()
    for node in nodes:
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names if a.name.split(".")[0] == "ctc"]
        else:
            base = absolute_base(node, package)
            if base.split(".")[0] != "ctc":
                continue
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        for name in names:
            parts = name.split(".")
            targets |= {".".join(parts[:k]) for k in range(2, len(parts) + 1)}  # ctc.a, ctc.a.b, ... (not ctc)
    return targets & known


def unit_of(module: str) -> str:
    """The sub-package (``ctc.engines``) or core module (``ctc.robot``) a module belongs to."""
    return ".".join(module.split(".")[:2])


def unit_graph(edges: dict[str, set[str]]) -> dict[str, set[str]]:
    """The module graph collapsed onto sub-packages and core modules (edges inside one unit dropped)."""
    out: dict[str, set[str]] = {}
    for src, targets in edges.items():
        out.setdefault(unit_of(src), set()).update(unit_of(t) for t in targets if unit_of(t) != unit_of(src))
    return out


def import_time_graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods) | compiled()
    return {name: import_time_targets(path, known) - {name} for name, path in mods.items() if name != "ctc"}


def test_no_import_time_cycle_between_sub_packages():
    """Counting the package ``__init__`` each import runs, no sub-package (or core module) imports itself back."""
    cycle = find_cycle(unit_graph(import_time_graph()))
    assert cycle is None, "import-time cycle between sub-packages: " + " -> ".join(cycle or [])


def test_the_sub_package_graph_finds_a_planted_cycle(tmp_path):
    """A planted cycle through a package ``__init__`` is found: ``a/x.py`` imports ``b.y``, ``b/__init__``, ``a.x``."""
    root = tmp_path / "ctc"
    for rel, text in {
        "a/__init__.py": "",
        "a/x.py": "from ctc.b.y import f\n",
        "b/__init__.py": "from ctc.a import x\n",
        "b/y.py": "def f(): pass\n",
        "c.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ctc.a import x\n",
    }.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    global PACKAGE
    saved, PACKAGE = PACKAGE, root
    try:
        units = unit_graph(import_time_graph())
    finally:
        PACKAGE = saved
    assert find_cycle(units) == ["ctc.a", "ctc.b", "ctc.a"]
    assert units["ctc.c"] == set()  # a TYPE_CHECKING import runs nothing


def _loaded_by(module: str) -> set[str]:
    import subprocess
    import sys

    code = f"import sys, {module}; print('\\n'.join(sorted(m for m in sys.modules if m.startswith('ctc'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_the_simulation_and_the_controller_load_no_workflow():
    """``import ctc.simulation`` and ``import ctc.controller`` load no module of identification, runs or sweeps."""
    for module in ("ctc.simulation", "ctc.controller"):
        loaded = _loaded_by(module)
        workflow = sorted(m for m in loaded if unit_of(m) in ("ctc.identification", "ctc.runs", "ctc.sweeps"))
        assert module in loaded and workflow == [], f"{module} loads {workflow}"
