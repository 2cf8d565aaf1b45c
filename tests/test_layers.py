"""Imports go one way: down the layers of docs/architecture.md, with no cycles.

The graph is read from the source, not from a running interpreter: every ``import`` and
``from ... import`` of every module of the package, module level and inside functions
alike (a function-level import is a dependency too; it only runs later).  ``from a
import b`` counts as importing the module ``a.b`` when that module exists, else ``a``,
as import-linter counts it.  A new package must be given a layer here (the test says
so); the layers already name the packages being added (learning, envs, analysis.*,
studies.*).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "synergrid"

#: Bottom to top; a module may import its own layer and the layers below it.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("base", ("synergrid", "synergrid.errors", "synergrid._toml", "synergrid._jitcache",
              "synergrid._io", "synergrid.keys")),
    # The device models sit below the case layer: each model's ModelSpec declares its
    # table layout and its DYR mapping, which the readers derive (docs/architecture.md).
    ("devices", ("synergrid.devices",)),
    ("case", ("synergrid.case", "synergrid.cases", "synergrid.scenarios")),
    ("network", ("synergrid.network",)),
    ("engine", ("synergrid.engine",)),
    ("simulate", ("synergrid.simulate", "synergrid.dynamics")),
    ("control", ("synergrid.control",)),
    ("analysis", ("synergrid.analysis", "synergrid.tuning", "synergrid.learning",
                  "synergrid.envs", "synergrid.plots")),
    ("studies", ("synergrid.studies",)),
    ("cli", ("synergrid.cli",)),
]


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def import_graph() -> dict[str, dict[str, int]]:
    """module -> {imported module: line of the first import}."""
    mods = modules()
    graph: dict[str, dict[str, int]] = {}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges: dict[str, int] = {}
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    origin = ".".join(base + ([node.module] if node.module else []))
                else:
                    origin = node.module or ""
                targets = [f"{origin}.{a.name}" if f"{origin}.{a.name}" in mods else origin
                           for a in node.names]
            for target in targets:
                while target and target not in mods:  # "import a.b.c" of a non-module name
                    target = target.rpartition(".")[0]
                if target.startswith("synergrid") and target != name:
                    edges.setdefault(target, node.lineno)
        graph[name] = edges
    return graph


def layer_of(module: str) -> int:
    best, level = -1, None
    for k, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, level = len(prefix), k
    if level is None:
        raise AssertionError(f"{module} is in no layer: add it to LAYERS in {__file__} and to "
                             "the layer list of docs/architecture.md")
    return level


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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


def test_every_module_has_a_layer():
    for name in modules():
        layer_of(name)


def upward_imports(graph: dict[str, dict[str, int]]) -> list[str]:
    """``file:line: module (layer) imports module (layer)`` for every upward import."""
    mods = modules()
    bad = []
    for name, edges in graph.items():
        for target, line in edges.items():
            if layer_of(target) > layer_of(name):
                bad.append(f"{mods[name].relative_to(PACKAGE.parent)}:{line}: {name} "
                           f"({LAYERS[layer_of(name)][0]}) imports {target} "
                           f"({LAYERS[layer_of(target)][0]})")
    return bad


def test_no_upward_imports():
    bad = upward_imports(import_graph())
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_no_import_cycles_between_modules():
    graph = {k: set(v) for k, v in import_graph().items()}
    # A package's __init__ re-exporting its own modules is not a cycle with them.
    for name in graph:
        graph[name] = {t for t in graph[name] if not name.startswith(t + ".")}
    assert cycles(graph) == []


def test_no_import_cycles_between_packages():
    """The top-level packages (synergrid.case, synergrid.cases, ...) form a DAG."""
    def top(m: str) -> str:
        return ".".join(m.split(".")[:2])

    graph: dict[str, set[str]] = {}
    for name, edges in import_graph().items():
        graph.setdefault(top(name), set()).update(top(t) for t in edges if top(t) != top(name))
    assert cycles(graph) == []


@pytest.mark.parametrize("source, expected", [
    ("from synergrid.devices import pss\n", {"synergrid.devices.pss"}),
    ("def f():\n    from synergrid.control import laws\n", {"synergrid.control.laws"}),
    ("import synergrid.simulate.scenario.timeline as t\n",
     {"synergrid.simulate.scenario.timeline"}),
    ("from . import fields\n", {"synergrid.simulate.scenario.fields"}),
    ("from synergrid.simulate import Event\n", {"synergrid.simulate"}),
])
def test_the_graph_reader_sees_every_form_of_import(monkeypatch, source, expected):
    """The checks above can fail: each form of import is an edge, and an upward one is caught."""
    module = PACKAGE / "simulate" / "scenario" / "events.py"
    real = Path.read_text
    monkeypatch.setattr(Path, "read_text",
                        lambda self, *a, **k: source if self == module else real(self, *a, **k))
    graph = import_graph()
    assert set(graph["synergrid.simulate.scenario.events"]) == expected
    flagged = [b for b in upward_imports(graph) if "scenario/events.py" in b]
    assert bool(flagged) == ("control" in source)


#: Packages that must not know any file format: a reader converts its records into the
#: case tables (docs/architecture.md, "Layers").
FORMAT_FREE = ("synergrid.engine", "synergrid.devices")


def format_imports(graph: dict[str, dict[str, int]]) -> list[str]:
    """``module:line imports target`` for every import of ``synergrid.case.psse`` from a
    module of :data:`FORMAT_FREE`."""
    bad = []
    for name, edges in graph.items():
        if not any(name == p or name.startswith(p + ".") for p in FORMAT_FREE):
            continue
        for target, line in edges.items():
            if target == "synergrid.case.psse" or target.startswith("synergrid.case.psse."):
                bad.append(f"{name}:{line} imports {target}")
    return bad


def test_the_engine_and_the_devices_import_no_file_format():
    bad = format_imports(import_graph())
    assert not bad, "the engine reads case tables, not PSS/E records:\n" + "\n".join(bad)


def test_the_format_check_catches_an_import(monkeypatch):
    module = PACKAGE / "engine" / "grid.py"
    real = Path.read_text
    source = "from synergrid.case.psse.dyr import parse_dyr\n"
    monkeypatch.setattr(
        Path, "read_text", lambda self, *a, **k: source if self == module else real(self, *a, **k)
    )
    assert format_imports(import_graph()) == [
        "synergrid.engine.grid:1 imports synergrid.case.psse.dyr"
    ]
