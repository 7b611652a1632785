"""The command line's vocabulary: the options shared by every command, the `simulate` command's, and the
checks of their values that need no model.

Light on purpose (argparse and pogc's limits): the warm start (`pogc.launch`) parses a `pogc simulate`
command line with exactly the CLI's options before the compiler is imported.
"""

from __future__ import annotations

import argparse
import sys

from .language.diagnostics import Diagnostic, PogError
from .limits import DEFAULT_LIMITS, DEFAULT_ROWS, LIMIT_NAMES, Limits, parse_limit

METHODS = ("rk4", "midpoint", "gradient", "adaptive")
SIMULATE_EXAMPLES = (
    "examples:\n  pogc simulate models/rlc.pog --t-end 0.5 --dt 1e-4 --csv rlc.csv --plot rlc.png\n"
    "  pogc simulate models/engine.pog --target c --t-end 1 --dt 1e-5 --method midpoint \\\n"
    "      --input 'R_t=pwl(0:140, 0.3:140, 0.3:40, 0.6:40, 0.6:140)' --csv engine.csv --plot engine.png")


class Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own errors: same shape as ours, exit 2
        self.print_usage(sys.stderr)
        sys.stderr.write(f"error[P502]: {message}\n  = help: run `{self.prog} --help` for the options\n")
        raise SystemExit(2)


def common_options(kind: type[Parser] = Parser) -> Parser:
    """The options every command takes (a parent parser)."""
    common = kind(add_help=False)
    common.add_argument("--error-format", choices=("full", "short", "json"), default="full",
                        help="how errors are printed: full (with source), short (file:line:col), json")
    common.add_argument("--path", action="append", metavar="DIR", default=[],
                        help="a directory where `import` looks for files after the importing file's own "
                             "(repeatable; then $POGC_PATH, then pogc's block library)")
    common.add_argument("--root", metavar="DIR", default=None,
                        help="where the model's relative imports may lead (default: the model file's "
                             "directory tree); an import that leaves it, an absolute path, a device or a file "
                             "that is not .pog is refused (P211)")
    common.add_argument("--limit", action="append", metavar="NAME=N",
                        help="raise a bound on the work a model may ask for (repeatable); the limits are "
                             + ", ".join(f"{name} (default {getattr(DEFAULT_LIMITS, field):_})"
                                         for name, field in LIMIT_NAMES.items()))
    return common


def add_simulate(commands, common: Parser) -> argparse.ArgumentParser:
    """The `simulate` command's parser, under `commands` (the CLI's, or the warm start's alone)."""
    sim = commands.add_parser("simulate", parents=[common], help="generate, build and run a simulation",
                              description="Generate the model's simulator, build it (C) or import it (Python), "
                                          "run it and write the trajectory as CSV and/or a plot.",
                              epilog=SIMULATE_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    sim.add_argument("file", metavar="FILE", help="model file")
    sim.add_argument("--target", choices=("python", "c"), default="python", help="simulator to run (default: python)")
    sim.add_argument("--t-end", type=float, required=True, metavar="T", help="end time [s]")
    sim.add_argument("--dt", type=float, required=True, metavar="H", help="time step (output step for adaptive) [s]")
    sim.add_argument("--method", choices=METHODS, default="rk4",
                     help="rk4 (fixed step), midpoint (fixed step, exact power balance for quadratic energies), "
                          "gradient (fixed step, discrete gradient: exact balance for any stored energy; the "
                          "midpoint rule on a linear model), adaptive (Dormand-Prince 5(4))")
    sim.add_argument("--every", type=int, default=None, metavar="K",
                     help=f"write every K-th step (default: every step up to {DEFAULT_ROWS:_} rows, "
                          "then as many steps per row as keeps the rows within that)")
    sim.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a default (repeatable)")
    sim.add_argument("--input", action="append", metavar="NAME=SPEC",
                     help="drive an input or a parameter with a signal: a number, step(T,V0,V1), "
                          "ramp(T0,T1,V0,V1), pwl(T:V,...), csv(PATH[,COLUMN]), noise(MEAN,COV,HOLD,SEED) "
                          "(repeatable)")
    sim.add_argument("--csv", metavar="OUT.csv", help="write the trajectory here")
    sim.add_argument("--plot", metavar="OUT.png", help="plot the main states and the power balance here")
    sim.add_argument("--plot-states", metavar="NAMES", help="comma-separated blocks to plot (default: the first four)")
    sim.add_argument("--set-file", metavar="FILE.pog", help="overrides, one `NAME = VALUE` a line "
                     "(what `pogc fit -o` writes); --set wins over it")
    return sim


def simulate_parser(kind: type[Parser] = Parser) -> Parser:
    """`pogc simulate` alone, with the CLI's own options: the warm start parses with it."""
    parser = kind(prog="pogc", add_help=False)
    commands = parser.add_subparsers(dest="command", parser_class=kind)
    add_simulate(commands, common_options(kind))
    return parser


def check_steps(t_end: float, dt: float, every: int | None) -> int:
    """Check the time grid; returns the output cadence (`--every`, or the default that bounds the rows)."""
    positive(t_end, "--t-end")
    positive(dt, "--dt")
    if every is not None and every < 1:
        raise PogError([Diagnostic("P502", "`--every` must be 1 or more", None, hints=("--every 10",))])
    steps = round(t_end / dt)
    if steps < 1 or abs(steps * dt - t_end) > 1e-9 * max(1.0, t_end):
        raise PogError([Diagnostic("P502", f"`--t-end {t_end:g}` is not a whole number of steps `--dt {dt:g}`",
                                   None, hints=("pick --dt that divides --t-end",))])
    return every if every is not None else max(1, -(-steps // DEFAULT_ROWS))


def positive(value: float, option: str) -> None:
    if not value > 0 or value != value or value == float("inf"):
        raise PogError([Diagnostic("P502", f"`{option}` must be a positive number, not {value}", None,
                                   hints=("for example `--t-end 0.2 --dt 1e-5`",))])


def limits_of(args) -> Limits:
    """The limits of this run: the defaults, raised by each `--limit NAME=N`."""
    settings = {}
    for text in getattr(args, "limit", None) or ():
        try:
            field, value = parse_limit(text)
        except ValueError as why:
            raise PogError([Diagnostic("P502", f"{why} (in `--limit {text}`)", None,
                                       hints=("for example `--limit dimension=5000`",))]) from None
        settings[field] = value
    return DEFAULT_LIMITS.raised(settings)
