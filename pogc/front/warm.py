"""The warm start of `pogc simulate`: a command line's run card, its library, the run (see pogc.front.launch)."""

from __future__ import annotations

import sys
from pathlib import Path

from pogc.front.commands.options import Parser, check_steps, limits_of, simulate_parser
from pogc.ground.diagnostics import PogError, render_as
from pogc.ground.writer import check_output
from pogc.running import runcard
from pogc.running.runs import refuse_above_limits, simulate_and_write
from pogc.running.runtime import Library
from pogc.running.signals import names_a_unit, parse_assignments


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
    if args.target != "c" or args.plot or args.plot_states or args.init:
        return None  # an initial state is the model's to read (an equilibrium, a state's unit)
    if any(names_a_unit(item) for item in (args.input or []) + (args.set or [])):
        return None  # a value with a unit is converted by the model, which a warm start does not load
    found = runcard.find(args)
    if found is None:
        return None
    kernel, names, bounds = found
    try:
        args.every = check_steps(args.t_end, args.dt, args.every)
        if args.csv:
            check_output(Path(args.csv))
        limits = limits_of(args)
        signals = parse_assignments(args.input, names, Path.cwd(), limits, bounds=bounds)
        refuse_above_limits(args.t_end, args.dt, args.every, len(kernel.columns), limits)
        return simulate_and_write(Library(kernel), args, signals)
    except PogError as error:
        sys.stderr.write(render_as(error, args.error_format))
        return 2
    except BrokenPipeError:
        return 0
