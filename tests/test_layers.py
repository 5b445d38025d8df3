"""The import graph, read from the source: no cycles, no upward imports, and every rule the
architecture page (``docs/architecture.md``) states — its tables are read here, a row each.

Layers, lowest first: the core (``streamer.*`` and ``web_viewer``), then ``adapters``, then
the front ends (``streamer.cli``, ``streamer.bench``). A module may import its own layer or
lower ones. Every import counts, also those inside functions (a deferred import is still a
dependency, and two modules importing each other inside functions are still a cycle).
Importing ``a.b.c`` is an edge to ``a.b.c`` only: that Python also runs the packages'
``__init__`` on the way is how packages work, not a dependency of the importer's design.
"""

from __future__ import annotations

import ast
import functools
import re
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("streamer", "adapters", "web_viewer")
ARCHITECTURE = ROOT / "docs" / "architecture.md"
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


@functools.cache
def _tree(path: Path) -> ast.Module:
    # each file parsed once per worker: seven tests read the same 200-odd files
    return ast.parse(path.read_text(encoding="utf-8"), str(path))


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


@functools.cache
def _graph() -> dict[str, dict[str, int]]:
    # read once per worker (the tests only read it): the source does not change in a run
    known = _modules()
    graph: dict[str, dict[str, int]] = {}
    for module, path in known.items():
        tree = _tree(path)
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


# -- the architecture page's rules --------------------------------------------------------

def _under(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def _names(cell: str) -> tuple[str, ...]:
    return tuple(re.findall(r"`([^`]+)`", cell))


def table(text: str, header: str) -> list[tuple[tuple[str, ...], ...]]:
    """The rows of the Markdown table whose header row is ``header`` (each cell's
    backquoted names)."""
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if line.strip() == header), None)
    assert start is not None, f"docs/architecture.md has no table {header!r}"
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append(tuple(_names(cell) for cell in line.strip().strip("|").split("|")))
    return rows


def _page() -> str:
    return ARCHITECTURE.read_text(encoding="utf-8")


RULES = "| Modules | never import | why |"
IO_RULES = "| Modules | never import (I/O) | why |"
PAIRS = "| Sans-I/O core | asyncio glue |"


def _all_imports(path: Path) -> Iterator[tuple[str, int]]:
    """Every absolute module name ``path`` imports (the standard library's too), with its
    line."""
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            yield node.module, node.lineno


def broken(rules: list[tuple[tuple[str, ...], ...]],
           imports: Mapping[str, Mapping[str, int]]) -> list[str]:
    """Each import that breaks a ``(modules, never import, ...)`` row."""
    out = []
    for row in rules:
        sources, banned = row[0], row[1]
        for module, edges in sorted(imports.items()):
            if not any(_under(module, s) for s in sources):
                continue
            for target, line in sorted(edges.items()):
                if any(_under(target, b) for b in banned):
                    out.append(f"{module} -> {target} (line {line})")
    return out


def test_the_rules_table_is_read_and_a_broken_rule_is_found() -> None:
    page = "| Modules | never import | why |\n| --- | --- | --- |\n" \
           "| `a.x`, `a.y` | `b` | it says why |\n\nafter"
    rules = table(page, RULES)
    assert rules == [(("a.x", "a.y"), ("b",), ())]
    imports = {"a.x.m": {"b.z": 3, "c": 4}, "a.y": {"c": 1}, "ab": {"b": 1}, "b": {"a.x": 1}}
    assert broken(rules, imports) == ["a.x.m -> b.z (line 3)"]


def test_every_rule_names_modules_that_exist() -> None:
    """A rule about a module that moved or was renamed would be true of nothing."""
    known = set(_modules()) | {"asyncio", "socket", "selectors", "threading", "subprocess",
                               "websockets"}
    page = _page()
    rows = table(page, RULES) + table(page, IO_RULES) + table(page, PAIRS)
    assert len(table(page, RULES)) >= 10 and len(table(page, PAIRS)) >= 8
    missing = [name for row in rows for cell in row[:2] for name in cell
               if not any(_under(module, name) for module in known)]
    assert missing == []


def test_the_architecture_pages_import_rules_hold() -> None:
    assert broken(table(_page(), RULES), _graph()) == []


def test_the_sans_io_cores_do_no_io() -> None:
    imports: dict[str, dict[str, int]] = {}
    for module, path in _modules().items():
        edges = imports.setdefault(module, {})
        for target, line in _all_imports(path):
            edges.setdefault(target, line)
    assert broken(table(_page(), IO_RULES), imports) == []


def test_each_stateful_protocols_glue_imports_its_sans_io_core() -> None:
    graph = _graph()
    unpaired = [f"{glue} does not import {core}"
                for (core,), glues, *_ in table(_page(), PAIRS) for glue in glues
                if core not in graph.get(glue, {})]
    assert unpaired == []
