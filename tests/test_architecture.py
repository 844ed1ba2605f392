"""The package's import graph has no cycle.

The graph is read from the source with ``ast``: every ``import aw…`` and ``from aw… import``
anywhere in a module — at its top, inside a function (a lazy import hides a cycle from the
interpreter, not from the reader), under ``TYPE_CHECKING`` — is an arrow from that module to
the module it names (``from aw.x import y`` names ``aw.x.y`` when that is a module, else
``aw.x``; a package's ``__init__`` re-exports, so arrows into a package's ``__init__`` from
its own submodules are not followed). The expected result — no strongly connected component
with more than one module — is the architecture's rule, not the code's output.
"""

from __future__ import annotations

import ast
from pathlib import Path

AW = Path(__file__).resolve().parents[1] / "aw"


def _modules() -> dict[str, Path]:
    out = {}
    for path in AW.rglob("*.py"):
        parts = path.relative_to(AW.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "aw"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                mod = f"{base}.{node.module}" if node.module else base
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "aw":
                continue
            subs = {f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in modules}
            found |= subs or {mod}
            if subs and len(subs) < len(node.names):
                found.add(mod)
    targets = set()
    for mod in found:
        while mod not in modules and "." in mod:
            mod = mod.rpartition(".")[0]
        if mod in modules and mod != name and not (
                modules[mod].name == "__init__.py" and name.startswith(mod + ".")):
            targets.add(mod)
    return targets


def import_graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read():
    graph = import_graph()
    assert "aw.synthesis" in graph and "aw.analysis" in graph["aw.synthesis"]
    assert "aw.lmi.problem" in graph["aw.lmi.farkas"] or "aw.lmi.inequality" in graph[
        "aw.lmi.farkas"]


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_between_modules():
    assert cycles(import_graph()) == []
