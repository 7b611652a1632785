"""`pogc transfer FILE --input U --output Y`: H(s) = C (s L - A)⁻¹ B + D between chosen inputs and outputs
(docs/control.md, "Transfer functions")."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import sympy as sp

from pogc.front.api import transfer
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.linearize import point
from pogc.front.commands.options import add_file, add_overrides
from pogc.ground.diagnostics import terminal_text
from pogc.ground.writer import check_output, output_banner, write_output
from pogc.report.plots import bode

DESCRIPTION = ("The transfer functions H(s) = C (s L - A)^-1 B + D from each chosen input to each chosen output (a "
               "state, y_<input>: what a source sees, or a named output): for a linear model a ratio of "
               "polynomials in s with the parameters as symbols, with det(s L - A); for a nonlinear one, of its "
               "linearisation at a point.  At the defaults: poles, zeros, DC gain; --plot draws the Bode plot.")
EPILOG = ("examples:\n  pogc transfer models/rlc.pog --input V --output v\n"
          "  pogc transfer models/dc_motor.pog --input V --output speed --plot bode.png\n"
          "  pogc transfer models/engine.pog --numeric --format json")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_file(parser)
    parser.add_argument("--input", action="append", metavar="NAME", help="an input (repeatable; default: all)")
    parser.add_argument("--output", action="append", metavar="NAME",
                        help="a state, y_<input> or a named output (repeatable; default: y_<input> and the outputs)")
    parser.add_argument("--at", default=None, metavar="POINT",
                        help="linearise there first: initial, equilibrium, or a JSON file of {state: value} (a "
                             "nonlinear model, or one with a gain that moves, is linearised at `initial` by default)")
    parser.add_argument("--numeric", action="store_true",
                        help="put the parameters' defaults in first: polynomials in s alone (for a model of many "
                             "parameters)")
    parser.add_argument("--format", choices=("text", "latex", "json"), default="text")
    parser.add_argument("--plot", metavar="OUT.png", help="write the Bode plot (at the defaults) here")
    add_overrides(parser)


def _complex(values) -> list:
    return [[v.real, v.imag] for v in values]


def _finite(value: float) -> float | str:
    return value if math.isfinite(value) else str(value)


def text(matrix) -> str:
    lines = [f"transfer functions of `{matrix.model}`" + (f" (linearised at {matrix.point})" if matrix.point else ""),
             f"  det(s L - A) = {sp.sstr(matrix.determinant)}", ""]
    for entry in matrix.entries:
        lines += [f"H(s) from {entry.input} to {entry.output}:",
                  f"  numerator:   {sp.sstr(entry.numerator)}",
                  f"  denominator: {sp.sstr(entry.denominator)}",
                  "  at the defaults:",
                  "    poles: " + (", ".join(f"{p:.6g}" for p in entry.poles) or "none"),
                  "    zeros: " + (", ".join(f"{z:.6g}" for z in entry.zeros) or "none"),
                  f"    DC gain: {entry.dc_gain:.6g}", ""]
    return "\n".join(lines)


def latex(matrix) -> str:
    lines = [rf"\det(sL - A) = {sp.latex(matrix.determinant)}"]
    for entry in matrix.entries:
        lines.append(rf"H_{{{sp.latex(sp.Symbol(entry.output))},{sp.latex(sp.Symbol(entry.input))}}}(s) = "
                     rf"\frac{{{sp.latex(entry.numerator)}}}{{{sp.latex(entry.denominator)}}}")
    return "\n".join(lines) + "\n"


def as_json(matrix) -> str:
    record = {"model": matrix.model, "symbolic": matrix.symbolic, "point": matrix.point,
              "determinant": sp.sstr(matrix.determinant), "inputs": list(matrix.inputs),
              "outputs": list(matrix.outputs),
              "entries": [{"input": e.input, "output": e.output, "numerator": sp.sstr(e.numerator),
                           "denominator": sp.sstr(e.denominator), "numerator_at_defaults": list(e.numeric_numerator),
                           "denominator_at_defaults": list(e.numeric_denominator), "poles": _complex(e.poles),
                           "zeros": _complex(e.zeros), "dc_gain": _finite(e.dc_gain)} for e in matrix.entries]}
    return json.dumps(record, indent=2) + "\n"


def run(args, invocation: Invocation) -> int:
    if args.plot:
        check_output(Path(args.plot))
    model = invocation.compile(args.file, invocation.overrides(args))
    at = point(args, invocation) if args.at is not None else None
    matrix = transfer(model, args.input, args.output, at, args.numeric)
    rendered = {"text": text, "latex": latex, "json": as_json}[args.format](matrix)
    sys.stdout.write(rendered if rendered.endswith("\n") else rendered + "\n")
    if args.plot:
        write_output(Path(args.plot), bode(matrix, output_banner(["pogc", "transfer", args.file])))
        print(f"wrote {terminal_text(args.plot)}", file=sys.stderr)
    return 0
