"""The modules that moved when pogc's top level became one package per layer, still importable by their
old names (`import pogc.model`, `from pogc.language.diagnostics import PogError`).

Each old name is the new module itself, not a copy: `pogc.model.Model is pogc.compiler.model.Model`, and
a test that patches `pogc.simulation.x` patches what runs.  The finder answers only for the names below
and stands first on `sys.meta_path`, so that an old package's name (`pogc.language`) never makes Python
load one of the new modules a second time under a name of the old package.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
from types import ModuleType

from pogc.front import commands

MOVED = {
    "pogc.api": "pogc.front.api",
    "pogc.cache": "pogc.ground.cache",
    "pogc.cli": "pogc.front.cli",
    "pogc.commands": "pogc.front.commands",
    "pogc.kinds": "pogc.ground.kinds",
    "pogc.language.ast": "pogc.source.ast",
    "pogc.language.blocks": "pogc.semantics.blocks",
    "pogc.language.check": "pogc.semantics.check",
    "pogc.language.checked": "pogc.semantics.checked",
    "pogc.language.compose": "pogc.semantics.compose",
    "pogc.language.derive": "pogc.derivation.derive",
    "pogc.language.diagnostics": "pogc.ground.diagnostics",
    "pogc.language.expressions": "pogc.semantics.expressions",
    "pogc.language.formatter": "pogc.source.formatter",
    "pogc.language.lexer": "pogc.source.lexer",
    "pogc.language.lower": "pogc.derivation.lower",
    "pogc.language.names": "pogc.semantics.names",
    "pogc.language.navigation": "pogc.semantics.navigation",
    "pogc.language.numbers": "pogc.ground.numbers",
    "pogc.language.order": "pogc.ground.order",
    "pogc.language.parser_tables": "pogc.source.parser_tables",
    "pogc.language.sparse": "pogc.derivation.sparse",
    "pogc.language.syntax": "pogc.source.syntax",
    "pogc.language.unit_check": "pogc.derivation.unit_check",
    "pogc.language.unit_table": "pogc.semantics.unit_table",
    "pogc.language.values": "pogc.semantics.values",
    "pogc.launch": "pogc.front.launch",
    "pogc.limits": "pogc.ground.limits",
    "pogc.lsp": "pogc.front.lsp",
    "pogc.methods": "pogc.ground.methods",
    "pogc.model": "pogc.compiler.model",
    "pogc.notebook": "pogc.front.notebook",
    "pogc.operating": "pogc.analyses.operating",
    "pogc.overrides": "pogc.compiler.overrides",
    "pogc.pipeline": "pogc.compiler.pipeline",
    "pogc.reserved": "pogc.ground.reserved",
    "pogc.resources": "pogc.ground.resources",
    "pogc.runcard": "pogc.running.runcard",
    "pogc.runs": "pogc.running.runs",
    "pogc.runtime": "pogc.running.runtime",
    "pogc.signals": "pogc.running.signals",
    "pogc.simulation": "pogc.running.simulation",
    "pogc.studies": "pogc.analyses.studies",
    "pogc.toolchain": "pogc.ground.toolchain",
    "pogc.units": "pogc.ground.units",
    "pogc.views": "pogc.front.views",
    "pogc.warm": "pogc.front.warm",
    "pogc.writer": "pogc.ground.writer",
    "pogc.language": "pogc.semantics",  # the old language package: most of what it held means, now
}


class _MovedLoader(importlib.abc.Loader):
    def __init__(self) -> None:
        self._own_specs: dict[str, importlib.machinery.ModuleSpec | None] = {}

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        module = commands.load(MOVED[spec.name])
        self._own_specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        """The module ran under its new name already; the import system set its `__spec__` to the old
        name's, which is put back (`module.__spec__.name` stays the name it runs under)."""
        old = module.__spec__.name if module.__spec__ is not None else ""
        module.__spec__ = self._own_specs.pop(old, module.__spec__)


class MovedModules(importlib.abc.MetaPathFinder):
    """Finds an old module name as the module it became."""

    _loader = _MovedLoader()

    def find_spec(self, fullname: str, path=None, target=None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, self._loader)


def install() -> None:
    if not any(isinstance(finder, MovedModules) for finder in sys.meta_path):
        sys.meta_path.insert(0, MovedModules())
