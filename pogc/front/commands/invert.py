"""`pogc invert FILE --input U --output Y`: the model driven by what was its output, giving what was its input
(docs/operations.md)."""

from __future__ import annotations

import argparse

from pogc.analyses.congruence import invert
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_file, add_overrides
from pogc.front.commands.reduce import add_output, destination, write_model
from pogc.ground.writer import check_output

DESCRIPTION = ("Invert an input-output pair: the new model takes the output Y as its input and gives the input U "
               "it needs (u = D^-1 (y - C x): A - B D^-1 C, B D^-1, -D^-1 C, D^-1).  Y must reach U directly "
               "(a feedthrough D); one that reaches it only through integrations is refused, with its relative "
               "degree.  The inverse is written as a .pog file that every command takes.")
EPILOG = ("examples:\n  pogc invert motor.pog --input V --output v_L\n"
          "  pogc invert motor.pog --input V --output v_L -o needed.pog")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_file(parser)
    parser.add_argument("--input", required=True, metavar="U", help="the input to compute")
    parser.add_argument("--output", required=True, metavar="Y",
                        help="the output that drives the inverse: y_<input> or a named output")
    add_output(parser, "NAME_inverse.pog")
    add_overrides(parser)


def run(args, invocation: Invocation) -> int:
    path = destination(args, "inverse")
    check_output(path)
    model = invocation.compile(args.file, invocation.overrides(args))
    operated = invert(model, args.input, args.output,
                      ["pogc", "invert", args.file, "--input", args.input, "--output", args.output])
    return write_model(path, operated)
