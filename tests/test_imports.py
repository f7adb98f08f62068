"""The package's import graph: no cycles (eager or lazy), no private names across modules, no root imports."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "ctc"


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
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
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
