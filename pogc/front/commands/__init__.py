"""The commands table: one `CommandInfo` record per `pogc` command, in the order of `pogc --help`.

A record says the command's name, its aliases, its one-line summary and the module that implements
it; nothing here imports a command.  `pogc --help` lists the table; `pogc NAME ...` imports the one
module named (with `load`, the package's one lazy import), which gives

    DESCRIPTION, EPILOG            the text of `pogc NAME --help`
    add_arguments(parser)          its arguments (the options every command takes are added before)
    run(args, invocation) -> int   the command: arguments -> pogc.front.api / pogc.compiler.pipeline -> the writer

So a command is one module and one line below (docs/design.md, "Adding a command").  `register`
adds one at run time (a plug-in, or the throw-away command of tests/test_commands.py).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType


@dataclass(frozen=True)
class CommandInfo:
    """One `pogc` command: its name, summary, module and aliases."""

    name: str
    summary: str  # one line of `pogc --help`
    module: str  # the absolute dotted name of the module that implements it
    aliases: tuple[str, ...] = ()


COMMANDS: dict[str, CommandInfo] = {}


def register(info: CommandInfo) -> None:
    taken = {name for known in COMMANDS.values() if known.name != info.name for name in (known.name, *known.aliases)}
    clash = taken & {info.name, *info.aliases}
    if clash:
        raise ValueError(f"command name {sorted(clash)[0]!r} is taken")
    COMMANDS[info.name] = info


def unregister(name: str) -> None:
    COMMANDS.pop(name, None)


def find(name: str) -> CommandInfo | None:
    """The command called `name` (or one of its aliases)."""
    return COMMANDS.get(name) or next((info for info in COMMANDS.values() if name in info.aliases), None)


def load(module: str) -> ModuleType:
    """Import a module only when it runs: the commands' (and the package's lazy API and warm start,
    pogc/__init__.py and pogc/launch.py).  The one lazy import of the package (tests/test_layers.py)."""
    return importlib.import_module(module)


for _info in (
    CommandInfo("check", "check .pog files and report every error", "pogc.front.commands.check"),
    CommandInfo("derive", "print the state space L, A, B of a model", "pogc.front.commands.derive"),
    CommandInfo("gen", "generate simulators, diagrams and state spaces", "pogc.front.commands.gen"),
    CommandInfo("simulate", "generate, build and run a simulation", "pogc.front.commands.simulate"),
    CommandInfo("report", "the energy-dissipation report of a model", "pogc.front.commands.report"),
    CommandInfo("sweep", "many simulations over a grid or samples", "pogc.front.commands.sweep"),
    CommandInfo("fit", "calibrate parameters against a measured trajectory", "pogc.front.commands.fit"),
    CommandInfo("equilibrium", "an operating point: f(x, u) = 0", "pogc.front.commands.equilibrium"),
    CommandInfo("linearize", "the linearised model A, B, C, D at a point", "pogc.front.commands.linearize"),
    CommandInfo("transfer", "transfer functions H(s) between inputs and outputs", "pogc.front.commands.transfer"),
    CommandInfo("reduce", "eliminate rigid springs and negligible inductances", "pogc.front.commands.reduce"),
    CommandInfo("invert", "swap an input and an output: the input an output needs", "pogc.front.commands.invert"),
    CommandInfo("scheme", "draw the POG scheme as SVG", "pogc.front.commands.scheme", ("diagram",)),
    CommandInfo("import", "a SPICE netlist or POG Modeler scheme as a .pog network", "pogc.front.commands.import_"),
    CommandInfo("fmt", "rewrite .pog files in the canonical layout", "pogc.front.commands.fmt"),
    CommandInfo("lsp", "the language server for editors (stdio)", "pogc.front.commands.lsp"),
):
    register(_info)
