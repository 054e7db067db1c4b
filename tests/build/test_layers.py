"""The package's import graph: every module of fmu_src/helifmu parsed with ast (imports at
module level and inside functions, absolute and relative); no cycle between modules, no
import of another module's ``_private`` name, imports only down the layers of LAYERS."""
from __future__ import annotations

import ast
from pathlib import Path


from tests.helpers import REPO

#: The layers of the package, bottom to top (COMMON.md's map): a module may import its own
#: layer and those below. Names are the first part of the module's name below ``helifmu``.
#: ssp stands below build (the build writes the SSP files through it); cli, the commands'
#: shared parts (UserError to one line and exit 2), below everything that has a command.
LAYERS = (
    ("errors", "paths", "steptable", "cli"),
    ("codegen", "trace", "integrator", "equations", "derivation", "generated", "variables"),
    ("models",),
    ("runtime",),        # C only: no Python module but its __init__
    ("ssp",),
    ("build",),
    ("export",),         # helifmu-export: a pythonfmu slave as an FMU, on the build's machinery
    ("report",),         # the step metrics and the figure, which the co-simulation streams and draws
    ("cosim",),
    ("campaign",),
    ("compare", "linearize"),
)
C_ONLY = {"runtime"}
PACKAGE = REPO / "fmu_src" / "helifmu"
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its own name)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = ("helifmu", *path.relative_to(PACKAGE).with_suffix("").parts)
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path):
    """``(imported module, imported name or None)`` of every import in *name*, within helifmu."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "helifmu":
                    yield alias.name, None
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base.split(".")[0] != "helifmu":
                continue
            for alias in node.names:
                if f"{base}.{alias.name}" in MODULES:
                    yield f"{base}.{alias.name}", None
                else:
                    yield base, alias.name


GRAPH = {name: sorted(set(_imports(name, path)), key=str) for name, path in MODULES.items()}


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None   # the package itself: no layer


def _cycles(graph=GRAPH) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    edges = {m: {t for t, _ in graph[m] if t in graph and t != m} for m in graph}
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read():
    """The parser sees the package: its modules, and imports of each kind."""
    assert "helifmu.errors" in MODULES and len(MODULES) > 20
    assert sum(len(v) for v in GRAPH.values()) > 50


def test_imports_are_read_inside_functions_and_relative(tmp_path):
    path = tmp_path / "fake.py"
    path.write_text("import os\nimport helifmu.paths\nfrom .. import errors\nfrom ..errors import UserError\n\n"
                    "def f():\n    from ...elsewhere import x\n    from ..errors import _hidden\n")
    assert sorted(_imports("helifmu.cosim.fake", path), key=str) == [
        ("helifmu.errors", "UserError"), ("helifmu.errors", "_hidden"), ("helifmu.errors", None),
        ("helifmu.paths", None)]


def test_each_rule_names_the_importer_the_imported_and_the_rule():
    """The checks themselves, on a made-up package: a cycle, a private name, an import up the
    layers, a module in no layer, a Python module in runtime/."""
    modules = {m: Path(m.replace(".", "/") + ".py") for m in (
        "helifmu.errors", "helifmu.models.a", "helifmu.cosim.b", "helifmu.cosim.c", "helifmu.odd", "helifmu.runtime.x")}
    graph = {m: [] for m in modules}
    graph["helifmu.models.a"] = [("helifmu.cosim.b", None), ("helifmu.errors", "_hidden")]
    graph["helifmu.cosim.b"] = [("helifmu.cosim.c", None)]
    graph["helifmu.cosim.c"] = [("helifmu.cosim.b", None), ("helifmu.errors", "UserError")]
    assert _cycle_messages(graph) == ["import cycle between helifmu.cosim.b, helifmu.cosim.c: "
                                      "helifmu.cosim.b imports helifmu.cosim.c; helifmu.cosim.c imports helifmu.cosim.b"]
    assert _private_imports(graph) == ["helifmu.models.a imports _hidden from helifmu.errors: another module's "
                                       "_private name"]
    assert _down_the_layers(modules, graph) == [
        "helifmu.models.a imports helifmu.cosim.b: up the layers (models is below cosim)",
        "helifmu.odd: in no layer of LAYERS", "helifmu.runtime.x: a Python module in runtime/, a layer of C only"]


def test_no_cycle_between_modules():
    wrong = _cycle_messages()
    assert not wrong, "\n".join(wrong)


def _cycle_messages(graph=GRAPH) -> list[str]:
    return ["import cycle between " + ", ".join(c) + ": " + "; ".join(
            sorted({f"{m} imports {t}" for m in c for t, _ in graph[m] if t in c and t != m})) for c in _cycles(graph)]


def test_no_import_of_another_modules_private_name():
    wrong = _private_imports()
    assert not wrong, "\n".join(wrong)


def _private_imports(graph=GRAPH) -> list[str]:
    return [f"{m} imports {name} from {t}: another module's _private name"
            for m, imports in graph.items() for t, name in imports
            if name and name.startswith("_") and not name.startswith("__") and t != m]


def _down_the_layers(modules=MODULES, graph=GRAPH) -> list[str]:
    wrong = []
    for m, path in modules.items():
        layer = _layer(m)
        if layer is None:
            continue
        if layer not in RANK:
            wrong.append(f"{m}: in no layer of LAYERS")
            continue
        if layer in C_ONLY and path.name != "__init__.py":
            wrong.append(f"{m}: a Python module in {layer}/, a layer of C only")
        for t, _ in graph[m]:
            target = _layer(t)
            if target is not None and target in RANK and RANK[target] > RANK[layer]:
                wrong.append(f"{m} imports {t}: up the layers ({layer} is below {target})")
    return wrong


def test_imports_run_down_the_layers():
    wrong = _down_the_layers()
    assert not wrong, "\n".join(wrong)
