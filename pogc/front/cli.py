"""The `pogc` command line: parse, dispatch to the command's module, map errors to exit codes.

The commands are the table of `pogc.front.commands`; only the one named on the command line is imported
(`pogc --help` imports none).  Exit codes: 0 success, 1 `gen --check` found stale files, 2 bad input
(a model error, a bad option, a missing file), 130 interrupted (`pogc.front.launch`).
"""

from __future__ import annotations

import argparse
import sys
from types import ModuleType

from pogc.front.commands import COMMANDS, CommandInfo, find, load
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import Parser, common_options
from pogc.ground.diagnostics import PogError
from pogc.ground.limits import DEFAULT_LIMITS

DESCRIPTION = "pogc compiles Power-Oriented Graphs (.pog files) into their state space L x' = A x + B u."


class _Version(argparse.Action):
    """`pogc --version`: the installed distribution's version, looked up only when asked."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, help="print pogc's version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        import importlib.metadata

        try:
            version = importlib.metadata.version("pogc")
        except importlib.metadata.PackageNotFoundError:
            version = "(not installed: a source checkout)"
        sys.stdout.write(f"pogc {version}\n")
        parser.exit(0)


def build_parser(chosen: CommandInfo | None = None, module: ModuleType | None = None) -> Parser:
    """The parser of `pogc`: every command of the table by its summary; the `chosen` one with its arguments
    (from its `module`)."""
    parser = Parser(prog="pogc", description=DESCRIPTION, epilog="run `pogc COMMAND --help` for each command",
                    formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action=_Version)
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    commands.required = True
    common = common_options()
    for info in COMMANDS.values():
        if info is chosen and module is not None:
            command = commands.add_parser(info.name, aliases=list(info.aliases), parents=[common], help=info.summary,
                                          description=getattr(module, "DESCRIPTION", None),
                                          epilog=getattr(module, "EPILOG", None),
                                          formatter_class=argparse.RawDescriptionHelpFormatter)
            module.add_arguments(command)
        else:
            commands.add_parser(info.name, aliases=list(info.aliases), help=info.summary, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    chosen = find(argv[0]) if argv else None
    module = load(chosen.module) if chosen is not None else None
    args = build_parser(chosen, module).parse_args(argv)  # without a known command: the help, or its error
    invocation = Invocation(DEFAULT_LIMITS, error_format=args.error_format)  # until --limit is read
    try:
        invocation = Invocation.of(args)
        assert module is not None  # parse_args exits on an unknown command
        return module.run(args, invocation)
    except PogError as error:
        invocation.report(error)
        return 2
    except BrokenPipeError:  # `pogc derive ... | head`
        return 0

