"""`pogc fit FILE --data MEASURED.csv --params NAMES --dt H`: calibrate parameters by least squares."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from pogc.analyses.studies import override_file, read_measured
from pogc.front.api import fit
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import STUDY_OPTIONS, add_study_arguments, check_steps, names_of, positive, provenance
from pogc.front.views import fit_text
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.writer import check_output, output_banner, said_written, write_output
from pogc.running.signals import parse_assignments, read_data_file
from pogc.running.simulation import columns_of

DESCRIPTION = ("Fit parameters so that the simulated columns match a measured CSV (a `t` column and columns named "
               "as the trajectory's), by nonlinear least squares; print the estimates with 95 % confidence "
               "intervals and write them as an override file that --set-file reads.")
EPILOG = ("example:\n  pogc fit models/msd.pog --data measured.csv --params c,k --dt 1e-3 -o fitted.pog\n"
          "  pogc simulate models/msd.pog --set-file fitted.pog --t-end 5 --dt 1e-3")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_study_arguments(parser)
    parser.add_argument("--data", required=True, metavar="MEASURED.csv", help="the measured trajectory")
    parser.add_argument("--params", required=True, metavar="NAMES", help="comma-separated parameters to fit")
    parser.add_argument("--bounds", action="append", metavar="NAME=LO:HI", help="a parameter's bounds (repeatable)")
    parser.add_argument("-o", "--output", metavar="FITTED.pog", help="write the estimates here (for --set-file)")


def parse_bounds(items) -> dict[str, tuple[float | None, float | None]]:
    """`NAME=LO:HI` each, LO or HI may be empty (open)."""
    found: dict[str, tuple[float | None, float | None]] = {}
    for text in items or ():
        name, _, rest = text.partition("=")
        lo, sep, hi = rest.partition(":")
        try:
            values = (float(lo) if lo else None, float(hi) if hi else None)
        except ValueError:
            values = (float("nan"), float("nan"))
        if not name or not sep or any(v is not None and not math.isfinite(v) for v in values):
            raise PogError([Diagnostic("P502", f"bad bounds `{text}`", None,
                                       hints=("--bounds NAME=LO:HI for a fitted parameter, LO or HI may be empty",))])
        found[name] = values
    return found


def run(args, invocation: Invocation) -> int:
    if args.output:
        check_output(Path(args.output))
    positive(args.dt, "--dt")
    model = invocation.compile(args.file, invocation.overrides(args))
    # bounded and checked as a signal file is: a regular file, at most the input-file-size limit, UTF-8
    text = read_data_file(Path(args.data), "--data", invocation.limits, "measured data")
    times, measured = read_measured(text, args.data, columns_of(model))
    if args.t_end is None:
        args.t_end = math.ceil(times[-1] / args.dt - 1e-9) * args.dt
    args.every = check_steps(args.t_end, args.dt, args.every)
    signals = parse_assignments(args.input, model.inputs + tuple(model.params), Path.cwd(), invocation.limits,
                                model.conversion, model.value_bounds)
    names = names_of(args.params) or []
    result = fit(model, times, measured, names, args.dt, args.t_end, parse_bounds(args.bounds), args.target,
                 args.method, args.every, signals, invocation.limits)
    sys.stdout.write(fit_text(result, tuple(measured)))
    if args.output:
        banner = output_banner(["pogc", "fit", args.file, *provenance(args, ("data", "params", "bounds")
                                                                          + STUDY_OPTIONS)])
        write_output(Path(args.output), override_file(result, banner))
        said_written(args.output, f": use it with --set-file {args.output}")
    return 0
