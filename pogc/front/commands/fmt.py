"""`pogc fmt FILE... [--check] [--diff]`: model files in the one canonical layout (docs/formatting.md)."""

from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path

from pogc.front.commands.invocation import Invocation
from pogc.ground.diagnostics import PogError
from pogc.ground.writer import rewrite_source
from pogc.source.formatter import format_source

DESCRIPTION = ("Rewrite each model file in pogc's one canonical layout: the spaces between tokens, continuation "
               "lines under their bracket, runs of declarations in columns, at most one blank line; comments and "
               "doc strings are kept exactly, and the tokens never change.  A file that does not parse is left "
               "alone, with its syntax errors.")
EPILOG = ("exit status: 0 when every file is (or now is) formatted, 1 with --check when one would change, 2 for "
          "a file that cannot be read or parsed\n"
          "examples:\n  pogc fmt models/*.pog\n  pogc fmt --check models/*.pog    # in CI\n"
          "  pogc fmt --diff models/rlc.pog")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="model files")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if a file would change (for CI)")
    parser.add_argument("--diff", action="store_true", help="write nothing; print a unified diff of each change")


def run(args, invocation: Invocation) -> int:
    status = 0
    for path in args.files:
        try:
            text = invocation.read(path)
            formatted = format_source(text, path)
        except PogError as error:
            invocation.report(error)
            status = 2
            continue
        if formatted == text:
            continue
        if args.diff:
            sys.stdout.writelines(difflib.unified_diff(text.splitlines(True), formatted.splitlines(True),
                                                       f"{path} (now)", f"{path} (formatted)"))
        if args.check or args.diff:
            print(f"would reformat {path}", file=sys.stderr)
            status = max(status, 1) if args.check else status
            continue
        rewrite_source(Path(path), formatted)
        print(f"reformatted {path}", file=sys.stderr)
    return status
