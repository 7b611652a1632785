"""`pogc equilibrium FILE`: an operating point, f(x, u) = 0."""

from __future__ import annotations

import argparse
import sys

from pogc.compiler.overrides import values
from pogc.front.api import equilibrium
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_file, add_overrides
from pogc.front.views import EQUILIBRIUM_FORMATS

DESCRIPTION = ("Solve L x' = 0 (and the kinematic rates = 0) for the states at given inputs: exactly for a linear "
               "model, by Newton's method from the initial state otherwise; the states a singular case leaves free "
               "are named; then whether the point is stable, from the eigenvalues of the linearisation there.")
EPILOG = ("examples:\n  pogc equilibrium models/dc_motor.pog --input V=12\n"
          "  pogc equilibrium models/pendulum.pog --guess theta=3   # the upright point: unstable")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_file(parser)
    parser.add_argument("--input", action="append", metavar="NAME=VALUE", help="an input's value (repeatable)")
    parser.add_argument("--fix", action="append", metavar="NAME=VALUE", help="hold a state at a value (repeatable)")
    parser.add_argument("--guess", action="append", metavar="NAME=VALUE",
                        help="start Newton's method with a state at this value (repeatable; the others start at "
                             "their initial values)")
    add_overrides(parser)
    parser.add_argument("--format", choices=tuple(EQUILIBRIUM_FORMATS), default="text", help="text or json")


def run(args, invocation: Invocation) -> int:
    model = invocation.compile(args.file, invocation.overrides(args))
    point = equilibrium(model, values(args.input, model.conversion), values(args.fix, model.conversion, "--fix"),
                        values(args.guess, model.conversion, "--guess"))
    sys.stdout.write(EQUILIBRIUM_FORMATS[args.format](model, point))
    return 0
