"""`pogc derive FILE`: print L x' = A x + B u and its split A = A_s + A_w."""

from __future__ import annotations

import argparse
import sys

from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_file, add_overrides
from pogc.ground.diagnostics import Diagnostic, PogError, terminal_text
from pogc.network.text import pog_text
from pogc.targets.state_space import FORMATS

DESCRIPTION = ("Derive L x' = A x + B u, the dissipation part A_s and the redistribution part A_w, and print "
               "them.")
EPILOG = ("examples:\n  pogc derive models/engine.pog\n"
          "  pogc derive models/engine.pog --format latex --set n=6\n"
          "  pogc derive models/rlc.pog --format json --set R=2.5\n"
          "  pogc derive models/engine_circuit.pog --format pog   # the POG a network became")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_file(parser)
    parser.add_argument("--format", choices=sorted([*FORMATS, "pog"]), default="text",
                        help="text for a terminal, latex for a paper, json for scripts, pog for the chains a "
                             "network became, as .pog text (default: text)")
    add_overrides(parser, ", e.g. --set n=6")


def run(args, invocation: Invocation) -> int:
    model = invocation.compile(args.file, invocation.overrides(args))
    if args.format == "pog":
        assert model.origin is not None, "a compiled model keeps its source"
        text = pog_text(model.origin.source, model.file, invocation.limits)
        if text is None:
            raise PogError([Diagnostic("P502", f"`{args.file}` has no network: its chains are its POG already", None,
                                       hints=("`--format pog` prints the chains a `network` statement became",))])
        # model text: no control character reaches the terminal (a file without any prints as it is)
        sys.stdout.write("\n".join(terminal_text(line) for line in text.split("\n")))
        return 0
    sys.stdout.write(FORMATS[args.format](model))
    return 0
