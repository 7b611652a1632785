"""The `pogc` process: a warm `pogc simulate` runs from its run card; everything else is the CLI.

The first run of a `pogc simulate` command line compiles the model and keeps a run card
(`pogc.runcard`); the next one, with every file the model was read from unchanged, loads the card's
C library and runs it without importing the compiler (no sympy, no lark): the process costs its run.
Anything the warm start does not cover (`--target python`, `--plot`, `--help`, a command line it cannot
parse, a card that does not hold) goes to `pogc.cli` from the start, which says what the CLI says.
"""

from __future__ import annotations

import sys
from pathlib import Path

from . import runcard
from .language.diagnostics import PogError, render_as
from .options import Parser, check_steps, limits_of, simulate_parser
from .runs import simulate_and_write
from .runtime import Library
from .signals import parse_assignments
from .writer import check_output


def entry_point() -> None:
    raise SystemExit(main(sys.argv[1:]))


def main(argv: list[str]) -> int:
    if argv[:1] == ["simulate"]:
        status = warm(argv)
        if status is not None:
            return status
    from .cli import main as cold  # the compiler, only when the run is not warm

    return cold(argv)


class _NotWarm(Exception):
    pass


class _Quiet(Parser):
    def error(self, message: str):  # the CLI will say it, from the start
        raise _NotWarm(message)


def warm(argv: list[str]) -> int | None:
    """The exit status of a warm run of this command line, or None when it is not one."""
    if "-h" in argv or "--help" in argv:
        return None
    try:
        args = simulate_parser(_Quiet).parse_args(argv)
    except _NotWarm:
        return None
    if args.target != "c" or args.plot or args.plot_states:
        return None
    found = runcard.find(args)
    if found is None:
        return None
    kernel, names = found
    try:
        args.every = check_steps(args.t_end, args.dt, args.every)
        if args.csv:
            check_output(Path(args.csv))
        limits = limits_of(args)
        signals = parse_assignments(args.input, names, Path.cwd(), limits)
        return simulate_and_write(Library(kernel), args, signals, limits)
    except PogError as error:
        sys.stderr.write(render_as(error, args.error_format))
        return 2
    except BrokenPipeError:
        return 0
