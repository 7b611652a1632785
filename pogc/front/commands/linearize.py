"""`pogc linearize FILE`: the linearised model A, B, C, D at a point, or its Jacobians before one."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from pogc.compiler.overrides import values
from pogc.front.api import linearize, linearize_symbolic
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_file, add_overrides, names_of
from pogc.front.views import LINEARIZATION_FORMATS, SYMBOLIC_FORMATS
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.running.signals import read_data_file

DESCRIPTION = ("dz' = A dz + B du, dy = C dz + D du at the initial state, at an equilibrium, or at the states of a "
               "JSON file, for the chosen inputs and outputs (y_<input>: what each source sees; the model's "
               "outputs).")
EPILOG = "example:\n  pogc linearize models/dc_motor.pog --at equilibrium --inputs V --outputs speed"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_file(parser)
    parser.add_argument("--at", default="initial", metavar="POINT",
                        help="initial (default), equilibrium, or a JSON file of {state: value}")
    parser.add_argument("--input", action="append", metavar="NAME=VALUE", help="an input's value (repeatable)")
    parser.add_argument("--inputs", metavar="NAMES", help="comma-separated inputs (default: all)")
    parser.add_argument("--outputs", metavar="NAMES", help="comma-separated outputs (default: all)")
    add_overrides(parser)
    parser.add_argument("--average", action="append", metavar="STATE[=PERIOD]",
                        help="average a kinematic state out over its period (a number, `pi`, `4*pi`; default "
                             "2*pi): a mean-value model without it")
    parser.add_argument("--symbolic", action="store_true",
                        help="the Jacobians L dx' = A dz + B du, dy = C dz + D du in the states, inputs and "
                             "parameters, before a point is put in")
    parser.add_argument("--format", choices=tuple(LINEARIZATION_FORMATS), default="text", help="text, json or latex")


_PERIOD = re.compile(r"\s*(?:(?P<factor>[0-9.eE+-]+)\s*\*?\s*)?pi\s*")


def period(text: str, option: str) -> float:
    """A period: a number, or a multiple of pi (`pi`, `4*pi`, `4pi`)."""
    match = _PERIOD.fullmatch(text)
    try:
        value = float(match.group("factor") or 1) * math.pi if match else float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value > 0):
        raise PogError([Diagnostic("P502", f"bad period `{text}` in `{option}`", None,
                                   hints=("a positive number or a multiple of pi: --average theta=4*pi",))])
    return value


def averages(items) -> dict[str, float]:
    found = {}
    for text in items or ():
        name, _, given = text.partition("=")
        found[name.strip()] = period(given, f"--average {text}") if given else 2 * math.pi
    return found


def point(args, invocation: Invocation):
    """`--at`: initial, equilibrium, or the states of a JSON file (`pogc equilibrium --format json` writes one)."""
    if args.at in ("initial", "equilibrium"):
        return args.at
    text = read_data_file(Path(args.at), "--at", invocation.limits, "a JSON point")  # regular, bounded, UTF-8
    try:
        at = json.loads(text)
    except (ValueError, RecursionError) as error:
        raise PogError([Diagnostic("P501", f"cannot read the point `{args.at}`: {error}", None,
                                   hints=("give initial, equilibrium, or a JSON file {\"state\": value, ...} "
                                          "(`pogc equilibrium --format json` writes one under \"states\")",))]) \
            from None
    return at.get("states", at) if isinstance(at, dict) else at


def run(args, invocation: Invocation) -> int:
    model = invocation.compile(args.file, invocation.overrides(args))
    inputs, outputs = names_of(args.inputs), names_of(args.outputs)
    if args.symbolic:
        sys.stdout.write(SYMBOLIC_FORMATS[args.format](model, linearize_symbolic(model, inputs, outputs)))
        return 0
    result = linearize(model, point(args, invocation), values(args.input, model.conversion), inputs, outputs,
                       averages(args.average))
    sys.stdout.write(LINEARIZATION_FORMATS[args.format](model, result))
    return 0
