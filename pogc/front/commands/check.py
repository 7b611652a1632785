"""`pogc check FILE...`: parse and check each model, derive its state space, report every error."""

from __future__ import annotations

import argparse

from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_overrides
from pogc.ground.diagnostics import PogError

DESCRIPTION = "Parse and check each model, derive its state space, and report every error found, with its position."
EPILOG = "examples:\n  pogc check models/engine.pog models/rlc.pog\n  pogc check --units strict models/rlc.pog"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="model files")
    parser.add_argument("--units", choices=("off", "check", "strict"), default="check",
                        help="check the units the model declares (check), and that every quantity has one "
                             "(strict), or not at all (off; values written in a unit are converted either way); "
                             "see docs/language.md, \"Units\" (default: check)")
    add_overrides(parser)


def _count(number: int, noun: str) -> str:
    return f"{number} {noun}" + ("" if number == 1 else "s")


def run(args, invocation: Invocation) -> int:
    """Every file is checked, whatever the ones before it held: one error report per bad file, exit 2."""
    settings = invocation.overrides(args)
    status = 0
    for path in args.files:
        try:
            model = invocation.check(path, settings, args.units)
        except PogError as error:
            invocation.report(error)
            status = 2
            continue
        if isinstance(model, int):
            print(f"ok: {path}: a library of {_count(model, 'subsystem')}, each instantiated with its defaults")
        else:
            units = f"; {model.units.text()}" if model.units is not None else ""
            print(f"ok: {path}: model `{model.name}`, {_count(len(model.states), 'state')}, "
                  f"{_count(len(model.inputs), 'input')}{units}")
    return status
