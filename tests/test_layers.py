"""The package's imports go one way down, with no circle and no hidden route (docs/design.md, "Layers").

Every module of `pogc/` is in one layer; a module imports only from its own layer or the ones
below; the module-level imports make no circle; and no function imports a first-party module:
the one lazy import of the package is `pogc.front.commands.load` (the commands table's, which the lazy
API and the warm start use too).  Each rule is shown failing on a planted package.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Lowest first: the layers are pogc's packages (docs/design.md, "Layers"), each a folder of its own.  The
# package itself (`pogc/__init__.py`, the lazy API) and `python -m pogc` stand with the front ends.
LAYERS = (
    ("the ground", ("pogc.ground",)),
    ("the source text", ("pogc.source",)),
    ("the networks", ("pogc.network",)),
    ("the importers", ("pogc.importing",)),
    ("its meaning", ("pogc.semantics",)),
    ("the derivation", ("pogc.derivation",)),
    ("the compiler", ("pogc.compiler",)),
    ("the targets", ("pogc.targets",)),
    ("running a model", ("pogc.running",)),
    ("analyses and the report", ("pogc.analyses", "pogc.report")),
    ("the front ends", ("pogc.front", "pogc", "pogc.__main__")),
)
LAZY_LOADER = "pogc.front.commands"  # the module whose `load` is the package's one lazy import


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


def test_every_module_is_in_a_layer_package():
    """No module at pogc's top but the package's own two: a module's folder is its layer."""
    loose = [name for name in modules_of(ROOT, "pogc") if name.count(".") < 2 and name not in ("pogc", "pogc.__main__")
             and name not in {prefix for _, prefixes in LAYERS for prefix in prefixes}]
    assert loose == []
    packages = {path.parent.name for path in (ROOT / "pogc").glob("*/__init__.py")}
    assert packages == {prefix.split(".")[1] for _, prefixes in LAYERS for prefix in prefixes if "." in prefix
                        and prefix != "pogc.__main__"}


def test_a_planted_upward_import_between_layer_packages_is_found(tmp_path):
    """The real layers over a planted copy of two of their packages: the ground importing the compiler."""
    root = _plant(tmp_path, {"__init__.py": "", "ground/__init__.py": "", "compiler/__init__.py": "",
                             "ground/units.py": "from ..compiler import model\n",
                             "compiler/model.py": "from ..ground import units\n"})
    layers = tuple((name, tuple(prefix.replace("pogc", "planted", 1) for prefix in prefixes))
                   for name, prefixes in LAYERS)
    graph, _ = import_graph(root, "planted")
    assert upward(graph, layers) == ["planted.ground.units (the ground) imports planted.compiler.model (the compiler)"]
    assert circles(graph) == [["planted.compiler.model", "planted.ground.units"]]


def test_every_old_module_name_is_the_module_it_became():
    """`import pogc.model` (and every other name a module had before the layer packages) still works, and gives
    the module itself, so that a patch of the old name patches what runs."""
    import importlib

    import pogc
    from pogc.front.moved import MOVED
    assert pogc.front.moved.MovedModules in {type(finder) for finder in __import__("sys").meta_path}
    for old, new in MOVED.items():
        assert importlib.import_module(old) is importlib.import_module(new), old
        assert importlib.import_module(new).__spec__.name == new
    # every module that moved is in the table (a module at an old place would be a file again)
    assert not [old for old in MOVED if (ROOT / (old.replace(".", "/") + ".py")).exists()]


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


def test_the_design_names_every_module_under_its_package():
    """docs/design.md's tree of the package lists each module under the folder it is in (a command's module is
    in its table of commands)."""
    design = (ROOT / "docs" / "design.md").read_text()
    tree = design[design.index("## The package"):]
    tree = tree[:tree.index("\n## ")]
    package_lines = {line.split()[0].rstrip("/"): index for index, line in enumerate(tree.splitlines())
                     if line.startswith("  ") and not line.startswith("   ") and line.split()[0].endswith("/")}
    lines = tree.splitlines()
    missing = []
    for path in sorted((ROOT / "pogc").glob("*/*.py")):
        package, module = path.parent.name, path.name
        if module == "__init__.py":
            continue
        start = package_lines.get(package)
        end = min([index for index in package_lines.values() if start is not None and index > start] or [len(lines)])
        if start is None or not any(module in line.split() for line in lines[start + 1:end]):
            missing.append(f"{package}/{module}")
    assert missing == []
    for path in sorted((ROOT / "pogc" / "front" / "commands").glob("*.py")):
        assert path.name == "__init__.py" or f"commands/{path.name}" in design or path.stem in ("invocation", "options")


def test_no_package_holds_a_quarter_of_the_code():
    """A package past a quarter of pogc's lines is two concerns in one folder (docs/design.md, "Layers")."""
    sizes = {path.name: sum(len(file.read_text().splitlines()) for file in path.rglob("*.py"))
             for path in (ROOT / "pogc").iterdir() if (path / "__init__.py").exists()}
    total = sum(len(file.read_text().splitlines()) for file in (ROOT / "pogc").rglob("*.py"))
    assert len(sizes) >= 9
    assert {name: size for name, size in sizes.items() if size > total / 4} == {}
