"""The package's import graph has no cycle and no upward import; the folders are the layers.

Layers, from the ground up (``LAYERS``): ``errors``; ``core`` (the loop, the LMIs, analysis
and synthesis); ``sim``; ``iqc``; ``designs`` (the one interface to every synthesis method,
which takes the IQC's L2 design too); ``bench``; ``io``; ``study``; ``examples``; ``cli``;
``__main__``. A module may import its own layer and the layers below it, never one above;
``aw/__init__.py`` (the package's face, which imports nothing at import time) is exempt.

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
    assert "aw.core.synthesis" in graph and "aw.core.analysis" in graph["aw.core.synthesis"]
    farkas = graph["aw.core.lmi.farkas"]
    assert "aw.core.lmi.problem" in farkas or "aw.core.lmi.inequality" in farkas


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_between_modules():
    assert cycles(import_graph()) == []


#: the layers, from the ground up: a module of ``aw.<layer>`` imports only its own and lower
LAYERS = ("errors", "core", "sim", "iqc", "designs", "bench", "io", "study", "examples", "cli",
          "__main__")
#: the top of aw/: the package's face and at most five more modules
TOP = {"__init__.py", "__main__.py", "errors.py", "examples.py", "designs.py"}


def layer(module: str) -> int:
    return LAYERS.index(module.split(".")[1])


def upward(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """The arrows from a lower layer to a higher one (``aw`` itself, the face, exempt)."""
    return sorted((a, b) for a, targets in graph.items() if a != "aw" for b in targets
                  if b != "aw" and layer(b) > layer(a))


def test_every_module_is_in_a_layer():
    assert all(m == "aw" or m.split(".")[1] in LAYERS for m in import_graph())


def test_the_upward_finder_finds_one():
    assert upward({"aw.core.loop": {"aw.study.record"}, "aw.study.record": {"aw.core.loop"}}
                  ) == [("aw.core.loop", "aw.study.record")]


def test_no_upward_import():
    assert upward(import_graph()) == []


def test_the_top_of_the_package_is_its_face():
    top = {p.name for p in AW.glob("*.py")}
    assert top <= TOP and len(top) <= 8, top


#: modules over the limit, not split yet: the list may only shrink
LONG: set[str] = set()


def test_no_module_over_700_lines():
    long = {str(p.relative_to(AW)) for p in AW.rglob("*.py")
            if len(p.read_text(encoding="utf-8").splitlines()) > 700}
    assert long <= LONG, long - LONG
