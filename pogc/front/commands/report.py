"""`pogc report FILE`: where the model stores, dissipates and redistributes energy (and, with --simulate, the
energy books of a run), as text, Markdown or HTML."""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import replace
from pathlib import Path

from pogc.front.api import analyse, transfer
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_file, add_method, add_overrides, add_signals, add_simulator, check_steps
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.limits import DEFAULT_ROWS
from pogc.ground.writer import check_output, said_written, write_output
from pogc.report.view import interactive_view, render_report
from pogc.running.runs import plan, refuse_above_limits
from pogc.running.signals import parse_assignments
from pogc.running.simulation import columns_of, runner

DESCRIPTION = ("Where the model stores, dissipates and redistributes energy, the power through every section, "
               "passivity, the modes of L^-1 A, and with --simulate the energy books of a run.")
EPILOG = ("examples:\n  pogc report models/drivetrain.pog\n"
          "  pogc report models/engine.pog --simulate --target c --t-end 1 --dt 1e-5 --method midpoint \\\n"
          "      --every 100 --input 'R_t=pwl(0:140, 0.3:140, 0.3:40, 0.6:40, 0.6:140)' \\\n"
          "      -o generated/engine_report.html -o generated/engine_report.md")
FORMATS = {".txt": "text", ".md": "md", ".html": "html", ".htm": "html"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_file(parser)
    parser.add_argument("--format", choices=("text", "md", "html"),
                        help="text, md (Markdown with LaTeX) or html (self-contained); default: from -o, else text")
    parser.add_argument("-o", "--output", action="append", metavar="PATH",
                        help="write here instead of stdout; the format follows the extension (repeatable)")
    add_overrides(parser)
    parser.add_argument("--simulate", action="store_true", help="add the energy books of a simulation")
    add_simulator(parser, what="simulator for --simulate")
    parser.add_argument("--t-end", type=float, metavar="T", help="end time of the simulation [s]")
    parser.add_argument("--dt", type=float, metavar="H", help="time step of the simulation [s]")
    add_method(parser, "rk4", ", as pogc simulate: the run it reports is the run simulate makes; midpoint keeps the "
                              "balance exactly for quadratic energies, gradient for any")
    parser.add_argument("--every", type=int, default=None, metavar="K",
                        help=f"keep every K-th step (default: at most {DEFAULT_ROWS:_} rows)")
    add_signals(parser, brief=True)
    parser.add_argument("--transfer", action="store_true",
                        help="add the transfer functions H(s) from every input to every output (`pogc transfer`)")
    parser.add_argument("--interactive", action="store_true",
                        help="html only: embed the model's JavaScript simulator, with a slider per parameter and "
                             "input, so that a reader reruns the model in the page, offline")


def command_line(args) -> str:
    """The command that regenerates the report (its banner)."""
    parts = ["pogc", "report", args.file]
    for item in args.set or ():
        parts += ["--set", item]
    if args.transfer:
        parts.append("--transfer")
    if args.interactive:
        parts.append("--interactive")
    if args.simulate:
        parts += ["--simulate", "--target", args.target, "--t-end", f"{args.t_end:g}", "--dt", f"{args.dt:g}",
                  "--method", args.method, "--every", str(args.every)]
        for item in args.input or ():
            parts += ["--input", item]
    for path in args.output or ():
        parts += ["-o", path]
    return " ".join(shlex.quote(p) for p in parts)


def _check_options(args) -> None:
    for path in args.output or ():
        if Path(path).suffix.lower() not in FORMATS and not args.format:
            raise PogError([Diagnostic("P502", f"cannot tell the format of `{path}` from its extension", None,
                                       hints=("use .txt, .md or .html, or give --format",))])
    if args.interactive:
        styles = [args.format] if args.format else [FORMATS.get(Path(p).suffix.lower()) for p in args.output or ()]
        if not styles or any(style != "html" for style in styles):
            raise PogError([Diagnostic("P502", "`--interactive` makes an HTML page, and this report is not one", None,
                                       hints=("give `--format html` or an output ending in .html, such as "
                                              "`-o report.html`",))])
    if args.simulate:
        if args.t_end is None or args.dt is None:
            raise PogError([Diagnostic("P502", "`--simulate` needs `--t-end` and `--dt`", None,
                                       hints=("for example `--simulate --t-end 1 --dt 1e-4`",))])
        args.every = check_steps(args.t_end, args.dt, args.every)
    for path in args.output or ():
        check_output(Path(path))


def run(args, invocation: Invocation) -> int:
    _check_options(args)
    model = invocation.compile(args.file, invocation.overrides(args))
    signals = parse_assignments(args.input, model.inputs + tuple(model.params), Path.cwd(), invocation.limits,
                                model.conversion, model.value_bounds)
    trajectory = None
    if args.simulate:
        refuse_above_limits(args.t_end, args.dt, args.every, len(columns_of(model)), invocation.limits)
        simulator = runner(model, args.target)
        plan(simulator, args, signals)
        trajectory = simulator.run(args.t_end, args.dt, args.method, signals, args.every)
    report = analyse(model, trajectory, signals)
    if args.transfer:
        report = replace(report, transfer=transfer(model))
    command = command_line(args)
    page = interactive_view(report, signals) if args.interactive else None
    if not args.output:
        sys.stdout.write(render_report(report, args.format or "text", command, page))
        return 0
    for path in args.output:
        style = args.format or FORMATS[Path(path).suffix.lower()]
        write_output(Path(path), render_report(report, style, command, page))
        said_written(path)
    return 0
