"""No import cycles among metaopt's own modules, function-level imports counted.

A cycle hidden in a function body still ties the modules together: each needs the other to be
understood, tested or replaced. The graph is read from every ``import`` statement of the source
(``if TYPE_CHECKING:`` blocks aside, which run only under a type checker); ``from package import
name`` counts as an import of ``package.name`` when that is a module, else of ``package``.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("metaopt", "problems", "hydra_plugins")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            out[_module_name(path)] = path
    return out


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST, name: str, is_package: bool) -> list[tuple[str, list[str]]]:
    """(module, names imported from it) of every import statement outside TYPE_CHECKING blocks."""
    found: list[tuple[str, list[str]]] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.extend((alias.name, []) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = name.split(".")
                if not is_package:
                    parts = parts[:-1]
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join([*parts, base] if base else parts)
            found.append((base, [alias.name for alias in node.names]))
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph() -> dict[str, set[str]]:
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), str(path))
        for base, names in _imports(tree, name, path.name == "__init__.py"):
            targets = [f"{base}.{n}" for n in names if f"{base}.{n}" in modules] or [base]
            for target in targets:
                # importing a.b.c runs a and a.b first; only the named module is an edge here
                if target in modules and target != name:
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    import sys

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10_000))
    try:
        for v in sorted(graph):
            if v not in index:
                strong(v)
    finally:
        sys.setrecursionlimit(limit)
    return out


def test_the_graph_sees_function_level_imports() -> None:
    tree = ast.parse("def f():\n    from metaopt import cli\n")
    assert _imports(tree, "metaopt.x", False) == [("metaopt", ["cli"])]
    tree = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import metaopt.cli\n")
    assert _imports(tree, "metaopt.x", False) == [("typing", ["TYPE_CHECKING"])]
    tree = ast.parse("from .b import c\n")
    assert _imports(tree, "problems.imu.a", False) == [("problems.imu.b", ["c"])]
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]


def test_no_import_cycles() -> None:
    found = cycles(import_graph())
    assert not found, "import cycles (function-level imports counted):\n" + "\n".join(" -> ".join(c) for c in found)


def test_nothing_below_the_command_line_imports_it() -> None:
    graph = import_graph()
    users = sorted(m for m, targets in graph.items() if any(t.split(".")[:2] == ["metaopt", "cli"] for t in targets))
    # the command line's own Hydra plugins (its sweeper) stand beside it; everything else is below it
    below = [m for m in users if m.split(".")[:2] != ["metaopt", "cli"] and m.split(".")[0] != "hydra_plugins"]
    below = [m for m in below if m != "metaopt.__main__"]
    assert not below, f"modules below the command line import it: {below}"
