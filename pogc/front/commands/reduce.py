"""`pogc reduce FILE --rigid NAME...`: springs taken as rigid, inductances as negligible, eliminated by the
congruent transformation that ties the states they joined; the result written as a `.pog` model
(docs/operations.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pogc.analyses.congruence import reduce
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_file, add_overrides
from pogc.ground.writer import check_output, said_written, write_output

DESCRIPTION = ("Eliminate stiff couplings: each --rigid store (a spring taken as rigid, an inductance as "
               "negligible) leaves the constraint it wrote (two inertias across a rigid shaft turn together), and "
               "the model is transformed congruently by the T that ties the states it joined (J_1 + J_2 n^2 "
               "through a gear n).  The reduced model is written as a .pog file that every command takes.")
EPILOG = ("examples:\n  pogc reduce models/drivetrain.pog --rigid tau_s\n"
          "  pogc reduce models/drivetrain.pog --rigid tau_s -o stiff.pog\n"
          "  pogc reduce models/drivetrain.pog --rigid tau_s -o -     # on standard output")


def add_output(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument("-o", dest="destination", metavar="OUT.pog", default=None,
                        help=f"where to write the model (default: {default} beside FILE; `-` standard output)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_file(parser)
    parser.add_argument("--rigid", action="append", metavar="NAME", required=True,
                        help="an energy store joined by connections only, to take as rigid (repeatable)")
    add_output(parser, "NAME_reduced.pog")
    add_overrides(parser)


def destination(args, suffix: str) -> Path:
    source = Path(args.file)
    return Path(args.destination) if args.destination else source.with_name(f"{source.stem}_{suffix}.pog")


def write_model(path: Path, operated) -> int:
    """The operation's model text (compiled already by `pogc.analyses.congruence`), written whole."""
    write_output(path, operated.text)
    said_written(str(path))
    for note in operated.notes:
        print(f"note: {note}", file=sys.stderr)
    return 0


def run(args, invocation: Invocation) -> int:
    path = destination(args, "reduced")
    check_output(path)
    model = invocation.compile(args.file, invocation.overrides(args))
    words = ["pogc", "reduce", args.file, *[word for name in args.rigid for word in ("--rigid", name)]]
    operated = reduce(model, args.rigid, words)
    return write_model(path, operated)
