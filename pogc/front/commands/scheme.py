"""`pogc scheme FILE -o OUT.svg`: the model's POG scheme, drawn as in the paper's figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from pogc.front.api import scheme
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_file, add_overrides
from pogc.ground.writer import check_output, said_written, write_output

DESCRIPTION = ("Draw the model's POG scheme as in the paper's figures: sections, elaboration blocks with their "
               "summation, connection blocks, the upper and lower lines, parallel branches below.")
EPILOG = "example:\n  pogc scheme models/engine.pog -o engine_scheme.svg"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_file(parser)
    parser.add_argument("-o", "--output", required=True, metavar="OUT.svg", help="the SVG file to write")
    add_overrides(parser)


def run(args, invocation: Invocation) -> int:
    check_output(Path(args.output))
    model = invocation.compile(args.file, invocation.overrides(args))
    write_output(Path(args.output), scheme(model, f"pogc {args.command} {args.file} -o {args.output}"))
    said_written(args.output)
    return 0
