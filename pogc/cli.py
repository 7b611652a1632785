"""The `pogc` command line.  The only module that touches files and exit codes.

Exit codes: 0 success, 2 bad input (a model error, a bad option, a missing file).
"""

from __future__ import annotations

import argparse
import re
import sys
from fractions import Fraction

from .diagnostics import Diagnostic, PogError, render_json
from .formats import FORMATS
from .pipeline import compile_source, read_source

EXAMPLES = {
    "check": "example:\n  pogc check models/engine.pog models/rlc.pog",
    "derive": ("examples:\n  pogc derive models/engine.pog\n"
               "  pogc derive models/engine.pog --format latex --set n=6\n"
               "  pogc derive models/rlc.pog --format json --set R=2.5"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own errors: same shape as ours, exit 2
        self.print_usage(sys.stderr)
        sys.stderr.write(f"error[P502]: {message}\n  = help: run `{self.prog} --help` for the options\n")
        raise SystemExit(2)


def _parse_setting(text: str) -> tuple[str, Fraction]:
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise PogError([Diagnostic("P502", f"`--set {text}` is not of the form NAME=VALUE", None,
                                   hints=("for example `--set n=6` or `--set R_t=250`",))])
    try:
        return name, Fraction(value.strip())
    except (ValueError, ZeroDivisionError):
        raise PogError([Diagnostic("P502", f"`{value.strip()}` is not a number (in `--set {text}`)", None,
                                   hints=("values are numbers such as `6`, `0.25` or `4.5e-4`",))]) from None


def _settings(items) -> dict[str, Fraction]:
    found = {}
    for text in items or ():
        name, value = _parse_setting(text)
        found[name] = value
    return found


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pogc", description="pogc compiles Power-Oriented Graphs (.pog files) into their "
                     "state space L x' = A x + B u.",
                     epilog="run `pogc COMMAND --help` for each command", formatter_class=argparse.RawDescriptionHelpFormatter)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--error-format", choices=("full", "short", "json"), default="full",
                        help="how errors are printed: full (with source), short (file:line:col), json")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True

    check = commands.add_parser("check", parents=[common], help="check .pog files and report every error",
                                description="Parse and check each model, derive its state space, and report "
                                            "every error found, with its position.",
                                epilog=EXAMPLES["check"], formatter_class=argparse.RawDescriptionHelpFormatter)
    check.add_argument("files", nargs="+", metavar="FILE", help="model files")
    check.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="override a dim, param or input default (repeatable)")

    derive = commands.add_parser("derive", parents=[common], help="print the state space L, A, B of a model",
                                 description="Derive L x' = A x + B u, the dissipation part A_s and the "
                                             "redistribution part A_w, and print them.",
                                 epilog=EXAMPLES["derive"], formatter_class=argparse.RawDescriptionHelpFormatter)
    derive.add_argument("file", metavar="FILE", help="model file")
    derive.add_argument("--format", choices=sorted(FORMATS), default="text",
                        help="text for a terminal, latex for a paper, json for scripts (default: text)")
    derive.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help="override a dim, param or input default, e.g. --set n=6 (repeatable)")
    return parser


def _report(error: PogError, style: str) -> None:
    if style == "json":
        sys.stderr.write(render_json(error.diagnostics) + "\n")
    elif style == "short":
        sys.stderr.write(error.render_short() + "\n")
    else:
        sys.stderr.write(error.render())


def _compile(path: str, settings):
    return compile_source(read_source(path), path, settings)


def _count(number: int, noun: str) -> str:
    return f"{number} {noun}" + ("" if number == 1 else "s")


def run_check(args) -> int:
    settings = _settings(args.set)
    status = 0
    for path in args.files:
        try:
            model = _compile(path, settings)
        except PogError as error:
            _report(error, args.error_format)
            status = 2
            continue
        print(f"ok: {path}: model `{model.name}`, {_count(len(model.states), 'state')}, "
              f"{_count(len(model.inputs), 'input')}")
    return status


def run_derive(args) -> int:
    model = _compile(args.file, _settings(args.set))
    sys.stdout.write(FORMATS[args.format](model))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return {"check": run_check, "derive": run_derive}[args.command](args)
    except PogError as error:
        _report(error, args.error_format)
        return 2
    except BrokenPipeError:  # `pogc derive ... | head`
        return 0


def entry_point() -> None:
    raise SystemExit(main())
