"""The import graph, read from the source: no cycles, no upward imports.

Layers, lowest first: the core (``streamer.*`` and ``web_viewer``), then ``adapters``, then
the front ends (``streamer.cli``, ``streamer.bench``). A module may import its own layer or
lower ones. Every import counts, also those inside functions (a deferred import is still a
dependency, and two modules importing each other inside functions are still a cycle).
Importing ``a.b.c`` is an edge to ``a.b.c`` only: that Python also runs the packages'
``__init__`` on the way is how packages work, not a dependency of the importer's design.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("streamer", "adapters", "web_viewer")
#: Front ends: nothing below may import them.
TOP = ("streamer.cli", "streamer.bench", "streamer.__main__")


def _modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _imported(tree: ast.AST, module: str, is_package: bool,
              known: Mapping[str, Path]) -> Iterator[tuple[str, int]]:
    """``(module imported, line)`` for every import of a project module in ``tree``."""
    package = module if is_package else module.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in known:
                    yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                target = f"{base}.{alias.name}"
                if target in known:
                    yield target, node.lineno
                elif base in known:
                    yield base, node.lineno


def _graph() -> dict[str, dict[str, int]]:
    known = _modules()
    graph: dict[str, dict[str, int]] = {}
    for module, path in known.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        edges = graph.setdefault(module, {})
        for target, line in _imported(tree, module, path.name == "__init__.py", known):
            if target != module:
                edges.setdefault(target, line)
    return graph


def layer(module: str) -> int:
    if any(module == top or module.startswith(top + ".") for top in TOP):
        return 2
    return 1 if module.split(".")[0] == "adapters" else 0


def _cycles(graph: Mapping[str, Mapping[str, int]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in graph.get(node, {}):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_the_graph_is_read_from_the_source() -> None:
    graph = _graph()
    # Known edges of each kind: plain, from-package-import-module, relative and deferred.
    assert "streamer.engine.clock" in graph["streamer.engine.engine"]
    assert "streamer.contract.registry" in graph["adapters.ws_server"]
    assert "adapters.registry" in graph["streamer.cli.serve_cmd"]  # inside a function
    assert layer("streamer.cli.serve_cmd") == 2 and layer("adapters.osc_in") == 1
    assert layer("streamer.engine.engine") == 0 and layer("streamer.bench.engine") == 2


def test_cycles_are_found() -> None:
    graph = {"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b": 1}, "b": {}}) == []


def test_no_import_cycles() -> None:
    assert _cycles(_graph()) == []


@pytest.mark.parametrize("low", [0, 1], ids=["core", "adapters"])
def test_no_upward_imports(low: int) -> None:
    upward = [f"{module} -> {target} (line {line})"
              for module, edges in sorted(_graph().items()) if layer(module) == low
              for target, line in edges.items() if layer(target) > low]
    assert upward == []
