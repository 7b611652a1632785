"""The command line's vocabulary: the options every command takes, the groups several share (defined
once here: overrides, signals, a simulation's grid and method), the `simulate` command's, and the checks of
their values that need no model.

Light on purpose (argparse, pogc's limits and method table): the warm start (`pogc.front.launch`) parses a
`pogc simulate` command line with exactly the CLI's options before the compiler is imported.
"""

from __future__ import annotations

import argparse
import sys

from pogc.ground.diagnostics import Diagnostic, PogError, terminal_text
from pogc.ground.limits import DEFAULT_LIMITS, DEFAULT_ROWS, LIMIT_NAMES, Limits, parse_limit
from pogc.ground.methods import method_help, method_names
from pogc.ground.toolchain import find_compiler

SIMULATORS = ("python", "c")  # the generated simulators a run can use (targets `python` and `c`)


class Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own errors: same shape as ours, exit 2
        self.print_usage(sys.stderr)
        # the message quotes what was typed (`unrecognized arguments: ...`): shown as text, as every diagnostic is
        sys.stderr.write(f"error[P502]: {terminal_text(message)}\n  = help: run `{self.prog} --help` for the "
                         "options\n")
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


def add_file(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="model file")


def add_overrides(parser: argparse.ArgumentParser, example: str = "") -> None:
    """--set and --set-file: every command that compiles a model takes both."""
    parser.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help=f"override a dim, param or input default{example} (repeatable)")
    parser.add_argument("--set-file", metavar="FILE.pog", help="overrides, one `NAME = VALUE` a line "
                        "(what `pogc fit -o` writes); --set wins over it")


def add_signals(parser: argparse.ArgumentParser, brief: bool = False) -> None:
    parser.add_argument("--input", action="append", metavar="NAME=SPEC",
                        help="a signal, as for simulate" if brief else
                        "drive an input or a parameter with a signal: a number, step(T,V0,V1), "
                        "ramp(T0,T1,V0,V1), pwl(T:V,...), csv(PATH[,COLUMN]), noise(MEAN,COV,HOLD,SEED) "
                        "(repeatable)")


def add_simulator(parser: argparse.ArgumentParser, default: str | None = None, what: str = "simulator to run") -> None:
    """--target; without a `default`, `c` where a C compiler is found (its runs are 10 to 100 times a Python
    simulator's), else `python`."""
    if default is None:
        chosen, said = ("c" if find_compiler() else "python"), "c where a C compiler is found, else python"
    else:
        chosen, said = default, default
    parser.add_argument("--target", choices=SIMULATORS, default=chosen, help=f"{what} (default: {said})")


def add_method(parser: argparse.ArgumentParser, default: str, why: str = "") -> None:
    parser.add_argument("--method", choices=method_names(), default=default,
                        help=f"{method_help()} (default: {default}{why})")


def add_grid(parser: argparse.ArgumentParser, t_end_required: bool, every_default: int | None,
             dt_required: bool = True) -> None:
    """--t-end, --dt and --every: the time grid of a run."""
    parser.add_argument("--t-end", type=float, required=t_end_required, metavar="T", help="end time [s]")
    parser.add_argument("--dt", type=float, required=dt_required, metavar="H",
                        help="time step (output step for adaptive) [s]")
    parser.add_argument("--every", type=int, default=every_default, metavar="K",
                        help="write every K-th step " + (f"(default: {every_default})" if every_default else
                                                         f"(default: every step up to {DEFAULT_ROWS:_} rows, then "
                                                         "as many steps per row as keeps the rows within that)"))


def add_simulate_arguments(sim: argparse.ArgumentParser) -> None:
    add_file(sim)
    add_simulator(sim)
    add_grid(sim, t_end_required=True, every_default=None)
    add_method(sim, "rk4")
    add_overrides(sim)
    add_signals(sim)
    sim.add_argument("--rtol", type=float, default=None, metavar="R",
                     help="with --method adaptive: the relative tolerance of each step (default 1e-8)")
    sim.add_argument("--atol", type=float, default=None, metavar="A",
                     help="with --method adaptive: the absolute tolerance, relative to each state's nominal size "
                          "(its initial value's magnitude, 1 where that is 0; default 1e-10)")
    sim.add_argument("--init", action="append", metavar="equilibrium|FILE.json|NAME=VALUE",
                     help="start elsewhere than the model's initial state (repeatable, a later one overriding): at "
                          "the equilibrium at the inputs' values at t = 0, at the states of a JSON file (as `pogc "
                          "equilibrium --format json` writes it), or with one state at a value")
    sim.add_argument("--csv", metavar="OUT.csv", help="write the trajectory here")
    sim.add_argument("--plot", metavar="OUT.png", help="plot the main states and the power balance here")
    sim.add_argument("--plot-states", metavar="NAMES", help="comma-separated blocks with a state and outputs to "
                     "plot, one axis each (default: the first four blocks)")


def simulate_parser(kind: type[Parser] = Parser) -> Parser:
    """`pogc simulate` alone, with the CLI's own options (no help text): the warm start parses with it."""
    parser = kind(prog="pogc", add_help=False)
    commands = parser.add_subparsers(dest="command", parser_class=kind)
    add_simulate_arguments(commands.add_parser("simulate", parents=[common_options(kind)]))
    return parser


def check_steps(t_end: float, dt: float, every: int | None) -> int:
    """Check the time grid; returns the output cadence (`--every`, or the default that bounds the rows)."""
    positive(t_end, "--t-end")
    positive(dt, "--dt")
    if every is not None and every < 1:
        raise PogError([Diagnostic("P502", "`--every` must be 1 or more", None, hints=("--every 10",))])
    if not t_end / dt < 1e15:  # a number of steps no run reaches (or no float holds: 1e308 / 1e-320)
        raise PogError([Diagnostic("P611", f"`--t-end {t_end:g} --dt {dt:g}` is more than 1e15 steps", None,
                                   hints=("a larger --dt or a shorter --t-end",))])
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


def add_study_arguments(parser: argparse.ArgumentParser) -> None:
    """What the runs of a sweep or a fit share: the model, its simulator, the time grid, the signals."""
    add_file(parser)
    add_simulator(parser, "c")
    add_grid(parser, t_end_required=False, every_default=1)
    add_method(parser, "rk4")
    add_overrides(parser)
    add_signals(parser, brief=True)


# The options of a sweep or a fit that decide its result (with the file and the command's own): what its
# table or fitted file records, so that the command can be run again to remake it.
STUDY_OPTIONS = ("t-end", "dt", "every", "target", "method", "set-file", "set", "input", "path", "root")


def provenance(args: argparse.Namespace, names) -> list[str]:
    """The options `names` of `args` as command-line words, `--name=value` (each value of a repeatable one;
    a float as it reads back exactly), those not given left out."""
    words = []
    for name in names:
        value = getattr(args, name.replace("-", "_"), None)
        for item in value if isinstance(value, list) else [value]:
            if item is not None and item is not False:
                words.append(f"--{name}={repr(item) if isinstance(item, float) else item}")
    return words


def names_of(text: str | None) -> list[str] | None:
    """A comma-separated list of names (`--params`, `--inputs`, `--outputs`); None when not given."""
    return [name.strip() for name in text.split(",") if name.strip()] if text else None
