"""The package's imports go one way down, with no circle and no hidden route (docs/design.md, "Layers").

Every module of `pogc/` is in one layer; a module imports only from its own layer or the ones
below; the module-level imports make no circle; and no function imports a first-party module:
the one lazy import of the package is `pogc.commands.load` (the commands table's, which the lazy
API and the warm start use too).  Each rule is shown failing on a planted package.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Lowest first.  A module is in the layer of the longest prefix that names it.
LAYERS = (
    ("the vocabulary", ("pogc.limits", "pogc.methods", "pogc.resources", "pogc.cache", "pogc.units", "pogc.reserved",
                        "pogc.language.diagnostics", "pogc.language.numbers")),
    ("the language and the writer", ("pogc.kinds", "pogc.language", "pogc.writer")),
    ("the model and its files", ("pogc.model", "pogc.targets", "pogc.pipeline", "pogc.overrides", "pogc.signals",
                                 "pogc.toolchain")),
    ("running a model", ("pogc.runtime", "pogc.runs", "pogc.simulation", "pogc.runcard", "pogc.operating")),
    ("studies, the report and the views", ("pogc.report", "pogc.studies", "pogc.views", "pogc.notebook")),
    ("the API", ("pogc.api",)),
    ("the commands", ("pogc.commands", "pogc.warm", "pogc.cli", "pogc.launch", "pogc", "pogc.__main__")),
)
LAZY_LOADER = "pogc.commands"  # the module whose `load` is the package's one lazy import


def modules_of(root: Path, package: str) -> dict[str, Path]:
    """Every module of a package by its dotted name (a package by its own name, for its __init__)."""
    found = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def _type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def _imported(node: ast.ImportFrom | ast.Import, name: str, is_package: bool, known: set[str]) -> set[str]:
    """The first-party modules one import statement of module `name` imports."""
    if isinstance(node, ast.Import):
        return {alias.name for alias in node.names if alias.name in known}
    here = name.split(".") if is_package else name.split(".")[:-1]
    base = here[:len(here) - node.level + 1] if node.level else []
    module = ".".join(base + ([node.module] if node.module else []))
    found = {f"{module}.{alias.name}" for alias in node.names if f"{module}.{alias.name}" in known}
    if len(found) < len(node.names) and module in known:
        found.add(module)  # a name from the module itself, not a submodule
    return found


def import_graph(root: Path, package: str) -> tuple[dict[str, set[str]], list[str]]:
    """The module-level first-party imports of each module (not those under `if TYPE_CHECKING:`, which never
    run), and every import of a first-party module inside a function, as `module:line`."""
    modules = modules_of(root, package)
    known = set(modules)
    graph: dict[str, set[str]] = {}
    local: list[str] = []
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        is_package = path.name == "__init__.py"
        edges: set[str] = set()
        for node in tree.body:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                edges |= _imported(node, name, is_package, known)
        graph[name] = edges - {name}
        for function in ast.walk(tree):
            if isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for node in ast.walk(function):
                    if isinstance(node, (ast.Import, ast.ImportFrom)) and _imported(node, name, is_package, known):
                        local.append(f"{name}:{node.lineno}")
                    if isinstance(node, ast.Attribute) and node.attr == "import_module" and name != LAZY_LOADER:
                        local.append(f"{name}:{node.lineno} (importlib)")
        del tree
    return graph, local


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import circles, each once (Tarjan's strongly connected components of more than one module)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for other in sorted(graph.get(node, ())):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def layer_of(module: str, layers=LAYERS) -> int:
    matches = [(len(prefix), rank) for rank, (_, prefixes) in enumerate(layers) for prefix in prefixes
               if module == prefix or module.startswith(prefix + ".")]
    assert matches, f"{module} is in no layer: add it to LAYERS (and to docs/design.md)"
    return max(matches)[1]


def upward(graph: dict[str, set[str]], layers=LAYERS) -> list[str]:
    return [f"{module} ({layers[layer_of(module, layers)][0]}) imports {other} "
            f"({layers[layer_of(other, layers)][0]})"
            for module, edges in sorted(graph.items()) for other in sorted(edges)
            if layer_of(other, layers) > layer_of(module, layers)]


def test_every_import_goes_down_the_layers():
    graph, _ = import_graph(ROOT, "pogc")
    assert upward(graph) == []


def test_the_package_has_no_import_circle():
    graph, _ = import_graph(ROOT, "pogc")
    assert circles(graph) == []


def test_no_function_imports_a_first_party_module():
    _, local = import_graph(ROOT, "pogc")
    assert local == []


def _plant(tmp_path: Path, files: dict[str, str]) -> Path:
    for relative, text in files.items():
        path = tmp_path / "planted" / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


def test_a_planted_circle_is_found(tmp_path):
    root = _plant(tmp_path, {"__init__.py": "", "a.py": "from . import b\n", "b.py": "from .c import thing\n",
                             "c.py": "from .a import other\n", "d.py": "from . import a\n"})
    graph, _ = import_graph(root, "planted")
    assert circles(graph) == [["planted.a", "planted.b", "planted.c"]]
    # behind TYPE_CHECKING it never runs: not a circle
    (root / "planted" / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                           "    from .a import other\n")
    assert circles(import_graph(root, "planted")[0]) == []


def test_a_planted_function_local_import_is_found(tmp_path):
    root = _plant(tmp_path, {"__init__.py": "", "a.py": "import json\n\ndef f():\n    import os\n    return os\n",
                             "b.py": "def g():\n    from .a import f\n    return f\n",
                             "c.py": "import importlib\n\ndef h():\n    return importlib.import_module('planted.a')\n"})
    _, local = import_graph(root, "planted")
    assert local == ["planted.b:2", "planted.c:4 (importlib)"]  # os is not first-party


def test_a_planted_upward_import_is_found(tmp_path):
    root = _plant(tmp_path, {"__init__.py": "", "low.py": "from .high import x\n", "high.py": "x = 1\n"})
    layers = (("low", ("planted.low", "planted")), ("high", ("planted.high",)))
    graph, _ = import_graph(root, "planted")
    assert upward(graph, layers) == ["planted.low (low) imports planted.high (high)"]
    with pytest.raises(AssertionError, match="in no layer"):
        layer_of("planted.elsewhere", (("high", ("planted.high",)),))
