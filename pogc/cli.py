"""The `pogc` command line.  The only module that touches files and exit codes.

Exit codes: 0 success, 2 bad input (a model error, a bad option, a missing file).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shlex
import sys
from fractions import Fraction
from pathlib import Path
from typing import Any

from . import pipeline
from .language.diagnostics import Diagnostic, PogError, render_as
from .language.numbers import number_from_text
from .limits import DEFAULT_LIMITS, DEFAULT_ROWS, Limits
from .options import METHODS, Parser, add_simulate, check_steps, common_options, limits_of, positive
from .targets import TARGETS, all_target_names, target_names
from .targets.registry import visible
from .targets.state_space import FORMATS
from .writer import check_output, said_written, stale_files, write_files, write_output

EXAMPLES = {
    "scheme": "example:\n  pogc scheme models/engine.pog -o engine_scheme.svg",
    "report": ("examples:\n  pogc report models/drivetrain.pog\n"
               "  pogc report models/engine.pog --simulate --target c --t-end 1 --dt 1e-5 --method midpoint \\\n"
               "      --every 100 --input 'R_t=pwl(0:140, 0.3:140, 0.3:40, 0.6:40, 0.6:140)' \\\n"
               "      -o generated/engine_report.html -o generated/engine_report.md"),
    "gen": ("examples:\n  pogc gen models/engine.pog --target all -o generated\n"
            "  pogc gen models/*.pog --target all -o generated --check"),
    "check": "example:\n  pogc check models/engine.pog models/rlc.pog",
    "derive": ("examples:\n  pogc derive models/engine.pog\n"
               "  pogc derive models/engine.pog --format latex --set n=6\n"
               "  pogc derive models/rlc.pog --format json --set R=2.5"),
}


def _parse_setting(text: str) -> tuple[str, Fraction]:
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", name):  # `c1.C_c`
        raise PogError([Diagnostic("P502", f"`--set {text}` is not of the form NAME=VALUE", None,
                                   hints=("for example `--set n=6` or `--set R_t=250`",))])
    try:
        return name, number_from_text(value)
    except (ValueError, ZeroDivisionError) as why:
        raise PogError([Diagnostic("P502", f"{why} (in `--set {text}`)", None,
                                   hints=("values are finite numbers such as `6`, `0.25` or `4.5e-4`",))]) from None


def _settings(items) -> dict[str, Fraction]:
    found = {}
    for text in items or ():
        name, value = _parse_setting(text)
        found[name] = value
    return found


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="pogc", description="pogc compiles Power-Oriented Graphs (.pog files) into their "
                     "state space L x' = A x + B u.",
                     epilog="run `pogc COMMAND --help` for each command",
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    common = common_options()
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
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
    targets = "\n".join(f"  {name:<12} {target.summary}" for name, target in TARGETS.items())
    gen = commands.add_parser("gen", parents=[common], help="generate simulators, diagrams and state spaces",
                              description="Write the generated files of each model for one target, or all of "
                                          "them.\n\ntargets:\n" + targets + "\n  all          every target above but "
                                          + ", ".join(n for n in target_names() if n not in all_target_names()),
                              epilog=EXAMPLES["gen"], formatter_class=argparse.RawDescriptionHelpFormatter)
    gen.add_argument("files", nargs="+", metavar="FILE", help="model files")
    gen.add_argument("--target", choices=target_names() + ("all",), default="all",
                     help="what to generate (default: all)")
    gen.add_argument("-o", "--output", default="generated", metavar="DIR",
                     help="output directory (default: ./generated, relative to where pogc runs: in a project "
                          "that keeps its own generated/ there, pass -o; pogc never overwrites a file it did not "
                          "write)")
    gen.add_argument("--check", action="store_true",
                     help="write nothing; exit 1 and name the files that differ from what would be written")
    gen.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a default (repeatable)")

    add_simulate(commands, common)
    report = commands.add_parser("report", parents=[common], help="the energy-dissipation report of a model",
                                 description="Where the model stores, dissipates and redistributes energy, the "
                                             "power through every section, passivity, the modes of L^-1 A, and with "
                                             "--simulate the energy books of a run.",
                                 epilog=EXAMPLES["report"], formatter_class=argparse.RawDescriptionHelpFormatter)
    report.add_argument("file", metavar="FILE", help="model file")
    report.add_argument("--format", choices=("text", "md", "html"),
                        help="text, md (Markdown with LaTeX) or html (self-contained); default: from -o, else text")
    report.add_argument("-o", "--output", action="append", metavar="PATH",
                        help="write here instead of stdout; the format follows the extension (repeatable)")
    report.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a default (repeatable)")
    report.add_argument("--simulate", action="store_true", help="add the energy books of a simulation")
    report.add_argument("--target", choices=("python", "c"), default="python", help="simulator for --simulate")
    report.add_argument("--t-end", type=float, metavar="T", help="end time of the simulation [s]")
    report.add_argument("--dt", type=float, metavar="H", help="time step of the simulation [s]")
    report.add_argument("--method", choices=METHODS, default="midpoint",
                        help="integrator for --simulate (default: midpoint, which keeps the balance exactly "
                             "for quadratic energies; gradient does for any)")
    report.add_argument("--every", type=int, default=None, metavar="K",
                        help=f"keep every K-th step (default: at most {DEFAULT_ROWS:_} rows)")
    report.add_argument("--input", action="append", metavar="NAME=SPEC", help="a signal, as for simulate")
    def run_options(command, default_target: str = "c") -> None:
        command.add_argument("file", metavar="FILE", help="model file")
        command.add_argument("--target", choices=("c", "python"), default=default_target,
                             help=f"simulator to run (default: {default_target})")
        command.add_argument("--t-end", type=float, metavar="T", help="end time [s]")
        command.add_argument("--dt", type=float, required=True, metavar="H", help="time step [s]")
        command.add_argument("--method", choices=METHODS, default="rk4",
                             help="as for simulate (default: rk4)")
        command.add_argument("--every", type=int, default=1, metavar="K", help="keep every K-th step (default: 1)")
        command.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a default (repeatable)")
        command.add_argument("--set-file", metavar="FILE.pog", help="overrides, one `NAME = VALUE` a line "
                             "(what `pogc fit -o` writes)")
        command.add_argument("--input", action="append", metavar="NAME=SPEC", help="a signal, as for simulate")

    sweep = commands.add_parser("sweep", parents=[common], help="many simulations over a grid or samples",
                                description="Run the model for every point of a parameter grid (--grid) or for "
                                            "random samples (--samples, --dist) and write a table of metrics "
                                            "(CSV, or Parquet for a .parquet name).  Runs are batched (the loop "
                                            "in C) and spread over all cores, or over a Dask cluster with "
                                            "--scheduler.",
                                epilog="examples:\n  pogc sweep models/msd.pog --t-end 5 --dt 1e-3 --grid c=0.1:1:10 "
                                       "--grid k=2:8:4 --metric max:v -o sweep.csv\n"
                                       "  pogc sweep models/msd.pog --t-end 5 --dt 1e-3 --samples 1000 "
                                       "--dist 'k=normal(4,0.4)' --seed 1 -o mc.parquet --scheduler tcp://HOST:8786",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    run_options(sweep)
    sweep.add_argument("--grid", action="append", metavar="NAME=LO:HI:N", help="a parameter's values "
                       "(LO:HI:N, or V1,V2,...); several --grid make a full grid (repeatable)")
    sweep.add_argument("--samples", type=int, metavar="N", help="this many random samples of --dist")
    sweep.add_argument("--dist", action="append", metavar="NAME=DIST", help="uniform(LO,HI), normal(MEAN,SD) "
                       "or lognormal(MEDIAN,SIGMA) (repeatable)")
    sweep.add_argument("--seed", type=int, default=0, help="the samples' seed (default: 0)")
    sweep.add_argument("--metric", action="append", metavar="KIND:COLUMN", help="final, max, min, mean or ptp "
                       "of a column (repeatable; default: the final states, outputs and energy books)")
    sweep.add_argument("-o", "--output", metavar="TABLE", help="write the table here (.csv or .parquet; "
                       "default: CSV on standard output)")
    sweep.add_argument("--workers", type=int, metavar="N", help="processes on this machine (default: one per core)")
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster of this scheduler")

    fit = commands.add_parser("fit", parents=[common], help="calibrate parameters against a measured trajectory",
                              description="Fit parameters so that the simulated columns match a measured CSV "
                                          "(a `t` column and columns named as the trajectory's), by nonlinear "
                                          "least squares; print the estimates with 95 % confidence intervals "
                                          "and write them as an override file that --set-file reads.",
                              epilog="example:\n  pogc fit models/msd.pog --data measured.csv --params c,k "
                                     "--dt 1e-3 -o fitted.pog\n  pogc simulate models/msd.pog --set-file "
                                     "fitted.pog --t-end 5 --dt 1e-3",
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    run_options(fit)
    fit.add_argument("--data", required=True, metavar="MEASURED.csv", help="the measured trajectory")
    fit.add_argument("--params", required=True, metavar="NAMES", help="comma-separated parameters to fit")
    fit.add_argument("--bounds", action="append", metavar="NAME=LO:HI", help="a parameter's bounds (repeatable)")
    fit.add_argument("-o", "--output", metavar="FITTED.pog", help="write the estimates here (for --set-file)")
    point = commands.add_parser("equilibrium", parents=[common], help="an operating point: f(x, u) = 0",
                                description="Solve L x' = 0 (and the kinematic rates = 0) for the states at "
                                            "given inputs: exactly for a linear model, by Newton's method from "
                                            "the initial state otherwise; the states a singular case leaves "
                                            "free are named.",
                                epilog="example:\n  pogc equilibrium models/dc_motor.pog --input V=12",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    point.add_argument("file", metavar="FILE", help="model file")
    point.add_argument("--input", action="append", metavar="NAME=VALUE", help="an input's value (repeatable)")
    point.add_argument("--fix", action="append", metavar="NAME=VALUE", help="hold a state at a value (repeatable)")
    point.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a default (repeatable)")
    point.add_argument("--format", choices=("text", "json"), default="text", help="text or json")
    linear = commands.add_parser("linearize", parents=[common], help="the linearised model A, B, C, D at a point",
                                 description="dz' = A dz + B du, dy = C dz + D du at the initial state, at an "
                                             "equilibrium, or at the states of a JSON file, for the chosen "
                                             "inputs and outputs (y_<input>: what each source sees; the "
                                             "model's outputs).",
                                 epilog="example:\n  pogc linearize models/dc_motor.pog --at equilibrium "
                                        "--inputs V --outputs speed",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    linear.add_argument("file", metavar="FILE", help="model file")
    linear.add_argument("--at", default="initial", metavar="POINT",
                        help="initial (default), equilibrium, or a JSON file of {state: value}")
    linear.add_argument("--input", action="append", metavar="NAME=VALUE", help="an input's value (repeatable)")
    linear.add_argument("--inputs", metavar="NAMES", help="comma-separated inputs (default: all)")
    linear.add_argument("--outputs", metavar="NAMES", help="comma-separated outputs (default: all)")
    linear.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a default (repeatable)")
    linear.add_argument("--average", action="append", metavar="STATE[=PERIOD]",
                        help="average a kinematic state out over its period (a number, `pi`, `4*pi`; default "
                             "2*pi): a mean-value model without it")
    linear.add_argument("--symbolic", action="store_true",
                        help="the Jacobians L dx' = A dz + B du, dy = C dz + D du in the states, inputs and "
                             "parameters, before a point is put in")
    linear.add_argument("--format", choices=("text", "json", "latex"), default="text", help="text, json or latex")
    drawing = commands.add_parser("scheme", aliases=["diagram"], parents=[common], help="draw the POG scheme as SVG",
                                  description="Draw the model's POG scheme as in the paper's figures: sections, "
                                              "elaboration blocks with their summation, connection blocks, the "
                                              "upper and lower lines, parallel branches below.",
                                  epilog=EXAMPLES["scheme"], formatter_class=argparse.RawDescriptionHelpFormatter)
    drawing.add_argument("file", metavar="FILE", help="model file")
    drawing.add_argument("-o", "--output", required=True, metavar="OUT.svg", help="the SVG file to write")
    drawing.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a default (repeatable)")
    for command in commands.choices.values():  # every command that takes --set reads a --set-file too
        dests = {action.dest for action in command._actions}
        if "set" in dests and "set_file" not in dests:
            command.add_argument("--set-file", metavar="FILE.pog", help="overrides, one `NAME = VALUE` a line "
                                 "(what `pogc fit -o` writes); --set wins over it")
    return parser


def run_scheme(args) -> int:
    from .targets.scheme import draw_scheme

    check_output(Path(args.output))
    model = _compile(args.file, _overrides(args), limits_of(args))
    write_output(Path(args.output), draw_scheme(model, f"pogc {args.command} {args.file} -o {args.output}"))
    said_written(args.output)
    return 0


def _report_command(args) -> str:
    parts = ["pogc", "report", args.file]
    for item in args.set or ():
        parts += ["--set", item]
    if args.simulate:
        parts += ["--simulate", "--target", args.target, "--t-end", f"{args.t_end:g}", "--dt", f"{args.dt:g}",
                  "--method", args.method, "--every", str(args.every)]
        for item in args.input or ():
            parts += ["--input", item]
    for path in args.output or ():
        parts += ["-o", path]
    return " ".join(shlex.quote(p) for p in parts)


def run_report(args) -> int:
    from . import simulation
    from .report.view import render_report
    from .runs import plan, refuse_above_limits
    from .signals import parse_assignments

    formats = {".txt": "text", ".md": "md", ".html": "html", ".htm": "html"}
    outputs = args.output or []
    for path in outputs:
        if Path(path).suffix.lower() not in formats and not args.format:
            raise PogError([Diagnostic("P502", f"cannot tell the format of `{path}` from its extension", None,
                                       hints=("use .txt, .md or .html, or give --format",))])
    if args.simulate:
        if args.t_end is None or args.dt is None:
            raise PogError([Diagnostic("P502", "`--simulate` needs `--t-end` and `--dt`", None,
                                       hints=("for example `--simulate --t-end 1 --dt 1e-4`",))])
        args.every = check_steps(args.t_end, args.dt, args.every)
    for path in outputs:
        check_output(Path(path))
    limits = limits_of(args)
    model = _compile(args.file, _overrides(args), limits)
    signals = parse_assignments(args.input, model.inputs + tuple(model.params), Path.cwd(), limits)
    trajectory = None
    if args.simulate:
        refuse_above_limits(args, len(simulation.columns_of(model)), limits)
        runner = simulation.runner(model, args.target)
        plan(runner, args, signals)
        trajectory = runner.run(args.t_end, args.dt, args.method, signals, args.every)
    report = pipeline.analyse(model, trajectory, signals)
    command = _report_command(args)
    if not outputs:
        sys.stdout.write(render_report(report, args.format or "text", command))
        return 0
    for path in outputs:
        style = args.format or formats[Path(path).suffix.lower()]
        write_output(Path(path), render_report(report, style, command))
        said_written(path)
    return 0


def run_gen(args) -> int:
    settings = _overrides(args)
    directory = Path(args.output)
    files: dict[str, str | bytes] = {}
    seen: dict[str, str] = {}
    limits = limits_of(args)
    for path in args.files:
        model = _compile(path, settings, limits)
        if model.name in seen:  # their files would have the same names: one would silently replace the other
            raise PogError([Diagnostic("P509", f"`{seen[model.name]}` and `{path}` both declare model "
                                               f"`{model.name}`", None,
                                       hints=("rename one model, or generate them into different `-o` "
                                              "directories",))])
        seen[model.name] = path
        files.update(pipeline.generate(model, (args.target,)))
    if args.check:
        stale = stale_files(files, directory)
        for path in stale:
            print(f"stale: {path}")
        return 1 if stale else 0
    for path in write_files(files, directory):
        print(f"wrote {path}")
    return 0


def run_simulate(args) -> int:
    from . import runcard, simulation  # here, not at the top: `pogc check` never needs NumPy (start-up, #11)
    from .runs import refuse_above_limits, simulate_and_write
    from .signals import parse_assignments

    args.every = check_steps(args.t_end, args.dt, args.every)
    for path in (args.csv, args.plot):
        if path:
            check_output(Path(path))
    limits = limits_of(args)
    model = _compile(args.file, _overrides(args), limits)
    names = model.inputs + tuple(model.params)
    signals = parse_assignments(args.input, names, Path.cwd(), limits)
    groups = [g.strip() for g in args.plot_states.split(",")] if args.plot_states else None
    known = {b.name for b in model.state_blocks}
    for group in groups or ():
        if group not in known:
            raise PogError([Diagnostic("P503", f"`{group}` in `--plot-states` is not a dynamic block", None,
                                       hints=("the dynamic blocks are " + ", ".join(sorted(known)),))])
    refuse_above_limits(args, len(simulation.columns_of(model)), limits)  # before a simulator is built
    runner = simulation.runner(model, args.target)
    if isinstance(runner, simulation.CLibrary):
        runcard.record(args, model, runner.kernel)  # the next run of this command line starts warm
    command = visible(f"pogc simulate {args.file}")  # one inert line, whatever the file is called
    return simulate_and_write(runner, args, signals, lambda trajectory: _plot(model, trajectory, groups, command))


def _plot(model, trajectory, groups, command: str) -> bytes:
    from .report.plots import plot  # the report's modules only when a plot is asked for

    return plot(model, trajectory, groups, f"generated by pogc: {command}")


def _report(error: PogError, style: str) -> None:
    sys.stderr.write(render_as(error, style, _SOURCES))


# The text of each model read in this run, so that errors of later stages (generation, the report) show it too.
_SOURCES: dict[str, str] = {}


# The --path directories of this run, where `import` looks, and its --root.
_SEARCH_PATH: list[str] = []
_ROOT: list[str] = []


def _compile(path: str, settings, limits: Limits = DEFAULT_LIMITS):
    text = pipeline.read_source(path, limits)
    _SOURCES[path] = text
    return pipeline.compile_source(text, path, settings, limits, tuple(_SEARCH_PATH), _root())


def _root() -> str | None:
    return _ROOT[0] if _ROOT else None


def _count(number: int, noun: str) -> str:
    return f"{number} {noun}" + ("" if number == 1 else "s")


def run_check(args) -> int:
    settings = _overrides(args)
    limits = limits_of(args)
    status = 0
    for path in args.files:
        try:
            text = pipeline.read_source(path, limits)
            _SOURCES[path] = text
            model = pipeline.check_source(text, path, settings, limits, tuple(_SEARCH_PATH), _root())
            if isinstance(model, int):
                print(f"ok: {path}: a library of {_count(model, 'subsystem')}, each instantiated with its defaults")
                continue
        except PogError as error:
            _report(error, args.error_format)
            status = 2
            continue
        print(f"ok: {path}: model `{model.name}`, {_count(len(model.states), 'state')}, "
              f"{_count(len(model.inputs), 'input')}")
    return status


def _values(items, what: str) -> dict[str, float]:
    found = {}
    for text in items or ():
        name, value = _parse_setting(text)
        found[name] = float(value)
    return found


def run_equilibrium(args) -> int:
    from .linearize import equilibrium

    model = _compile(args.file, _overrides(args), limits_of(args))
    point = equilibrium(model, _values(args.input, "input"), _values(args.fix, "state"))
    if args.format == "json":
        sys.stdout.write(json.dumps({"model": model.name, "states": point.states, "inputs": point.inputs,
                                     "free": list(point.free), "residual": point.residual}, indent=2) + "\n")
        return 0
    print(f"equilibrium of `{model.name}` at " + (", ".join(f"{k} = {v:.6g}" for k, v in point.inputs.items())
                                                  or "no inputs"))
    for name, value in point.states.items():
        print(f"  {name} = {value:.12g}")
    if point.free:
        print("a line (or more) of equilibria: " + ", ".join(point.free) + " are not determined by the equations; "
              "they are shown at one point of it; hold them with --fix NAME=VALUE")
    return 0


_PERIOD = re.compile(r"\s*(?:(?P<factor>[0-9.eE+-]+)\s*\*?\s*)?pi\s*")


def _period(text: str, option: str) -> float:
    """A period: a number, or a multiple of pi (`pi`, `4*pi`, `4pi`)."""
    match = _PERIOD.fullmatch(text)
    try:
        value = float(match.group("factor") or 1) * math.pi if match else float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value > 0):
        raise PogError([Diagnostic("P502", f"bad period `{text}` in `{option}`", None,
                                   hints=("a positive number or a multiple of pi: --average theta=4*pi",))])
    return value


def _averages(items) -> dict[str, float]:
    found = {}
    for text in items or ():
        name, _, period = text.partition("=")
        found[name.strip()] = _period(period, f"--average {text}") if period else 2 * math.pi
    return found


def _point(args) -> Any:
    if args.at in ("initial", "equilibrium"):
        return args.at
    from .signals import read_data_file

    text = read_data_file(Path(args.at), "--at", limits_of(args), "a JSON point")  # a regular file, bounded, UTF-8
    try:
        at = json.loads(text)
    except (ValueError, RecursionError) as error:
        raise PogError([Diagnostic("P501", f"cannot read the point `{args.at}`: {error}", None,
                                   hints=("give initial, equilibrium, or a JSON file {\"state\": value, ...} "
                                          "(`pogc equilibrium --format json` writes one under \"states\")",))]) \
            from None
    return at.get("states", at) if isinstance(at, dict) else at


def run_linearize(args) -> int:
    from .linearize import AVERAGE_SAMPLES, linearize

    model = _compile(args.file, _overrides(args), limits_of(args))
    split = lambda text: [n.strip() for n in text.split(",") if n.strip()] if text else None  # noqa: E731
    if args.symbolic:
        return _print_symbolic(model, split(args.inputs), split(args.outputs), args.format)
    result = linearize(model, _point(args), _values(args.input, "input"), split(args.inputs), split(args.outputs),
                       _averages(args.average))
    matrices = {"A": result.A, "B": result.B, "C": result.C, "D": result.D}
    if args.format == "json":
        sys.stdout.write(json.dumps({"model": model.name, "states": result.states, "inputs": result.inputs,
                                     "outputs": result.outputs, "point": result.point,
                                     "averaged": dict(result.averaged),
                                     **{k: v.tolist() for k, v in matrices.items()}}, indent=2) + "\n")
    elif args.format == "latex":
        for name, value in matrices.items():
            rows = " \\\\ ".join(" & ".join(f"{x:.6g}" for x in row) for row in value)
            print(f"{name} = \\begin{{bmatrix}} {rows} \\end{{bmatrix}}")
    else:
        print(f"linearisation of `{model.name}`: dz' = A dz + B du, dy = C dz + D du")
        print(f"  z = [{', '.join(result.states)}]\n  u = [{', '.join(result.inputs)}]\n"
              f"  y = [{', '.join(result.outputs)}]")
        for name, period in result.averaged.items():
            print(f"  averaged over {name} in [0, {period:.12g}) ({AVERAGE_SAMPLES} points)")
        for name, value in matrices.items():
            print(f"{name} =")
            for row in value:
                print("  " + "  ".join(f"{x:12.6g}" for x in row))
    return 0


def _print_symbolic(model, inputs, outputs, fmt: str) -> int:
    import sympy as sp

    from .linearize import linearize_symbolic
    from .targets.printers import expr_text, readable

    result = linearize_symbolic(model, inputs, outputs)
    matrices = {"L": result.L, "A": result.A, "B": result.B, "C": result.C, "D": result.D}
    entries = {name: [(i, j, value) for (i, j), value in sorted(matrix.todok().items())]
               for name, matrix in matrices.items()}
    if fmt == "json":
        sys.stdout.write(json.dumps({"model": model.name, "states": result.states, "inputs": result.inputs,
                                     "outputs": result.outputs, **{name: {
                                         "shape": list(matrices[name].shape),
                                         "entries": [[i, j, expr_text(v)] for i, j, v in found]}
                                         for name, found in entries.items()}}, indent=2) + "\n")
    elif fmt == "latex":
        for name, matrix in matrices.items():
            print(f"{name} = {sp.latex(matrix)}")
    else:
        print(f"symbolic linearisation of `{model.name}`: L dx' = A dz + B du, dy = C dz + D du "
              "(at a point z, u)")
        print(f"  z = [{', '.join(result.states)}]\n  u = [{', '.join(result.inputs)}]\n"
              f"  y = [{', '.join(result.outputs)}]")
        names = {"L": (result.states, result.states), "A": (result.states, result.states),
                 "B": (result.states, result.inputs), "C": (result.outputs, result.states),
                 "D": (result.outputs, result.inputs)}
        for name, found in entries.items():
            rows, cols = names[name]
            print(f"{name} (nonzero entries)" + ("" if found else ": none"))
            for i, j, value in found:
                print(f"  {name}[{rows[i]}, {cols[j]}] = {readable(value)}")
    return 0


def _overrides(args) -> dict[str, Fraction]:
    """--set-file's values, then --set's over them."""
    found: dict[str, Fraction] = {}
    path = getattr(args, "set_file", None)
    if path:
        from .signals import read_data_file
        from .studies import read_overrides  # only here: the studies need NumPy, and `pogc check` does not

        # bounded and checked as a data file is: a regular file, at most the input-file-size limit, UTF-8
        text = read_data_file(Path(path), "--set-file", limits_of(args), "overrides")
        for name, value in read_overrides(text, path).items():
            found.update([_parse_setting(f"{name}={value}")])
    found.update(_settings(args.set))
    return found


def _study(args, model, settings: dict[str, Fraction], names: tuple[str, ...], metrics=()):
    from .runs import refuse_above_limits
    from .signals import parse_assignments
    from .simulation import columns_of
    from .studies import Study

    limits = limits_of(args)
    args.every = check_steps(args.t_end, args.dt, args.every)
    run_bytes = refuse_above_limits(args, len(columns_of(model)), limits)
    signals = parse_assignments(args.input, model.inputs + tuple(model.params), Path.cwd(), limits)
    unknown = [n for n in names if n not in model.params]
    if unknown:
        raise PogError([Diagnostic("P503", f"`{unknown[0]}` is not a parameter of `{model.name}`", None,
                                   hints=("its parameters are " + ", ".join(model.params),))])
    return Study(_SOURCES[args.file], args.file, tuple(sorted(settings.items())), tuple(_SEARCH_PATH),
                 args.target, args.t_end, args.dt, args.method, args.every,
                 tuple((n, sig.times, sig.values) for n, sig in signals.items()), names, tuple(metrics),
                 _root(), run_bytes)


def run_sweep(args) -> int:
    from .simulation import Progress, columns_of
    from .studies import (
        default_metrics,
        grid_sets,
        parse_distributions,
        parse_grid,
        parse_metrics,
        run_study,
        sample_sets,
        table_csv,
        table_parquet,
    )

    if args.t_end is None:
        raise PogError([Diagnostic("P502", "`pogc sweep` needs `--t-end`", None, hints=("for example --t-end 2",))])
    if bool(args.grid) == bool(args.samples or args.dist):
        raise PogError([Diagnostic("P502", "give either --grid or --samples with --dist", None,
                                   hints=("--grid R_t=40:140:11, or --samples 1000 --dist 'R_t=uniform(40,140)'",))])
    if args.samples is not None and (args.samples < 1 or not args.dist):
        raise PogError([Diagnostic("P502", "--samples needs a positive count and at least one --dist", None,
                                   hints=("--samples 1000 --dist 'R_t=normal(140,10)'",))])
    if args.seed < 0 or args.seed >= 2 ** 128:
        raise PogError([Diagnostic("P502", f"`--seed {args.seed}` is not a whole number from 0 to 2^128 - 1", None,
                                   hints=("--seed 1",))])
    if args.workers is not None and args.workers < 1:
        raise PogError([Diagnostic("P502", f"`--workers {args.workers}` is not a positive count", None,
                                   hints=("--workers 4, or leave it out for one process per core",))])
    limits = limits_of(args)
    grid = parse_grid(args.grid) if args.grid else None
    runs = math.prod(len(values) for values in grid.values()) if grid is not None else args.samples
    if runs > limits.runs:
        raise PogError([Diagnostic("P611", f"the sweep is {runs:_} runs, more than the limit of {limits.runs:_}",
                                   None, hints=("fewer grid points or samples",
                                                f"raise the limit with `--limit runs={runs}` if you mean it"))])
    if args.output:
        check_output(Path(args.output))
    settings = _overrides(args)
    model = _compile(args.file, settings, limits)
    names, rows = grid_sets(grid) if grid is not None else sample_sets(
        args.samples, parse_distributions(args.dist), args.seed)
    columns = columns_of(model)
    metrics = parse_metrics(args.metric, columns) if args.metric else default_metrics(columns)
    study = _study(args, model, settings, names, metrics)
    progress = Progress()
    try:
        values = run_study(study, rows, args.workers, args.scheduler, progress)
    finally:
        progress.close()
    design = [f"--grid={g}" for g in args.grid or ()] or [f"--samples={args.samples}", f"--seed={args.seed}",
                                                           *(f"--dist={d}" for d in args.dist)]
    # one line whatever the file names hold: a newline there must not start a row (or an override) of its own
    banner = "generated by pogc: " + visible(shlex.join(["pogc", "sweep", args.file, f"--t-end={args.t_end:g}",
                                                         f"--dt={args.dt:g}", *design]))
    if args.output and args.output.endswith(".parquet"):
        write_output(Path(args.output), table_parquet(names, rows, metrics, values, banner))
    else:
        text = table_csv(names, rows, metrics, values, banner)
        if args.output:
            write_output(Path(args.output), text)
        else:
            sys.stdout.write(text)
    if args.output:
        said_written(args.output, f": {len(rows)} runs, {len(metrics)} metrics")
    return 0


def run_fit(args) -> int:
    import numpy as np

    from .signals import read_data_file
    from .simulation import columns_of
    from .studies import fit, override_file, read_measured

    if args.output:
        check_output(Path(args.output))
    settings = _overrides(args)
    model = _compile(args.file, settings, limits_of(args))
    # bounded and checked as a signal file is: a regular file, at most the input-file-size limit, UTF-8
    text = read_data_file(Path(args.data), "--data", limits_of(args), "measured data")
    times, measured = read_measured(text, args.data, columns_of(model))
    names = tuple(n.strip() for n in args.params.split(",") if n.strip())
    if args.t_end is None:
        positive(args.dt, "--dt")
        steps = math.ceil(times[-1] / args.dt - 1e-9)
        args.t_end = steps * args.dt
    if not names:
        raise PogError([Diagnostic("P502", "--params names no parameter", None, hints=("--params R_t,R_i",))])
    study = _study(args, model, settings, names)
    records = {p.name: p for p in model.param_records}
    defaults = {name: float(record.default) for name, record in records.items()}
    low = np.array([0.0 if records[n].sign in ("positive", "nonnegative") else -np.inf for n in names])
    high = np.full(len(names), np.inf)
    for text_bound in args.bounds or ():
        name, _, rest = text_bound.partition("=")
        lo, sep, hi = rest.partition(":")
        try:
            values = (float(lo) if lo else None, float(hi) if hi else None)
        except ValueError:
            values = (float("nan"), float("nan"))
        if name not in names or not sep or any(v is not None and not math.isfinite(v) for v in values):
            raise PogError([Diagnostic("P502", f"bad bounds `{text_bound}`", None,
                                       hints=("--bounds NAME=LO:HI for a fitted parameter, LO or HI may be empty",))])
        k = names.index(name)
        low[k] = values[0] if values[0] is not None else low[k]
        high[k] = values[1] if values[1] is not None else high[k]
        if not low[k] < high[k]:
            raise PogError([Diagnostic("P502", f"the bounds `{text_bound}` are empty", None,
                                       hints=("give LO < HI",))])
    start = np.clip(np.array([defaults[n] for n in names]), low + 1e-300, high)
    result = fit(study, start, (low, high), times, measured)
    banner = "generated by pogc: " + visible(shlex.join(["pogc", "fit", args.file, "--data", args.data,
                                                         "--params", args.params]))
    print(f"fit of {', '.join(names)} to {result.points} measured values of {', '.join(measured)} "
          f"({result.evaluations} batch runs): {result.message}")
    print(f"  residual rms {result.residual_rms:.4g} of each column's range")
    for name, value, spread, lo, hi in zip(names, result.estimates, result.standard_errors, result.lower,
                                           result.upper):
        print(f"  {name} = {value:.8g}  (standard error {spread:.3g}; 95 % interval [{lo:.6g}, {hi:.6g}])")
    if args.output:
        write_output(Path(args.output), override_file(result, banner))
        said_written(args.output, f": use it with --set-file {args.output}")
    return 0


def run_derive(args) -> int:
    model = _compile(args.file, _overrides(args), limits_of(args))
    sys.stdout.write(FORMATS[args.format](model))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _SEARCH_PATH[:] = args.path
    _ROOT[:] = [args.root] if args.root else []
    try:
        return {"check": run_check, "derive": run_derive, "gen": run_gen, "simulate": run_simulate,
                "report": run_report, "scheme": run_scheme, "diagram": run_scheme,
                "equilibrium": run_equilibrium, "linearize": run_linearize, "sweep": run_sweep,
                "fit": run_fit}[args.command](args)
    except PogError as error:
        _report(error, args.error_format)
        return 2
    except BrokenPipeError:  # `pogc derive ... | head`
        return 0


