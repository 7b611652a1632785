"""`pogc sweep FILE --grid ... | --samples N --dist ...`: many runs, a table of their metrics."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pogc.analyses.studies import Cluster, parse_distributions, parse_grid
from pogc.front.api import sweep
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import STUDY_OPTIONS, add_study_arguments, check_steps, positive, provenance
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.writer import check_output, output_banner, said_written, write_output
from pogc.running.runtime import Progress
from pogc.running.signals import parse_assignments

DESCRIPTION = ("Run the model for every point of a parameter grid (--grid) or for random samples (--samples, "
               "--dist) and write a table of metrics (CSV, or Parquet for a .parquet name).  Runs are batched (the "
               "loop in C) and spread over all cores, or over a Dask cluster with --scheduler.")
EPILOG = ("examples:\n  pogc sweep models/msd.pog --t-end 5 --dt 1e-3 --grid c=0.1:1:10 --grid k=2:8:4 "
          "--metric max:v -o sweep.csv\n"
          "  pogc sweep models/msd.pog --t-end 5 --dt 1e-3 --samples 1000 --dist 'k=normal(4,0.4)' --seed 1 "
          "-o mc.parquet --scheduler tcp://HOST:8786")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_study_arguments(parser)
    parser.add_argument("--grid", action="append", metavar="NAME=LO:HI:N", help="a parameter's values "
                        "(LO:HI:N, or V1,V2,...); several --grid make a full grid (repeatable)")
    parser.add_argument("--samples", type=int, metavar="N", help="this many random samples of --dist")
    parser.add_argument("--dist", action="append", metavar="NAME=DIST", help="uniform(LO,HI), normal(MEAN,SD) "
                        "or lognormal(MEDIAN,SIGMA) (repeatable)")
    parser.add_argument("--seed", type=int, default=0, help="the samples' seed (default: 0)")
    parser.add_argument("--metric", action="append", metavar="KIND:COLUMN", help="final, max, min, mean or ptp "
                        "of a column (repeatable; default: the final states, outputs and energy books)")
    parser.add_argument("-o", "--output", metavar="TABLE", help="write the table here (.csv or .parquet; "
                        "default: CSV on standard output)")
    parser.add_argument("--workers", type=int, metavar="N", help="processes on this machine (default: one per core)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster of this scheduler, "
                        "tcp://HOST:PORT or tls://HOST:PORT; pogc trusts its workers with code, as Dask does (what "
                        "they return is unpickled here): see docs/trust.md")
    parser.add_argument("--tls-ca", metavar="CA.pem", help="with tls://: the CA that signed the scheduler's "
                        "certificate (default: Dask's configuration)")
    parser.add_argument("--tls-cert", metavar="CERT.pem", help="with tls://: this client's certificate")
    parser.add_argument("--tls-key", metavar="KEY.pem", help="with tls://: this client's key (unless in --tls-cert)")
    parser.add_argument("--connect-timeout", type=float, default=30.0, metavar="S",
                        help="seconds to reach the scheduler (default: 30)")
    parser.add_argument("--chunk-timeout", type=float, default=600.0, metavar="S",
                        help="stop when no chunk of runs finishes for this long (default: 600)")
    parser.add_argument("--chunk-size", type=int, metavar="N",
                        help="runs per task (one batch call); default: about four tasks per worker process, or "
                             "per worker thread of the cluster")


def _refuse(message: str, hint: str) -> PogError:
    return PogError([Diagnostic("P502", message, None, hints=(hint,))])


def _check_options(args) -> None:
    if args.t_end is None:
        raise _refuse("`pogc sweep` needs `--t-end`", "for example --t-end 2")
    if bool(args.grid) == bool(args.samples or args.dist):
        raise _refuse("give either --grid or --samples with --dist",
                      "--grid R_t=40:140:11, or --samples 1000 --dist 'R_t=uniform(40,140)'")
    if args.samples is not None and (args.samples < 1 or not args.dist):
        raise _refuse("--samples needs a positive count and at least one --dist",
                      "--samples 1000 --dist 'R_t=normal(140,10)'")
    if args.seed < 0 or args.seed >= 2 ** 128:
        raise _refuse(f"`--seed {args.seed}` is not a whole number from 0 to 2^128 - 1", "--seed 1")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise _refuse(f"`--chunk-size {args.chunk_size}` is not a positive count",
                      "--chunk-size 50, or leave it out for about four chunks per worker")
    if args.workers is not None and args.workers < 1:
        raise _refuse(f"`--workers {args.workers}` is not a positive count",
                      "--workers 4, or leave it out for one process per core")
    for option, value in (("--connect-timeout", args.connect_timeout), ("--chunk-timeout", args.chunk_timeout)):
        positive(value, option)
    if not args.scheduler and (args.tls_ca or args.tls_cert or args.tls_key):
        raise _refuse("--tls-ca, --tls-cert and --tls-key are for a cluster: give --scheduler tls://HOST:PORT",
                      "--scheduler tls://10.0.0.5:8786 --tls-ca ca.pem --tls-cert me.pem --tls-key me.key")
    args.every = check_steps(args.t_end, args.dt, args.every)


def cluster_of(args) -> Cluster | None:
    if not args.scheduler:
        return None
    return Cluster(args.scheduler, args.tls_ca, args.tls_cert, args.tls_key, args.connect_timeout, args.chunk_timeout)


def _banner(args) -> str:
    """The command that remakes the table: every option that decides it, not only the design."""
    design = ("grid",) if args.grid else ("samples", "seed", "dist")
    return output_banner(["pogc", "sweep", args.file, *provenance(args, STUDY_OPTIONS + design + ("metric",))])


def run(args, invocation: Invocation) -> int:
    _check_options(args)
    grid = parse_grid(args.grid) if args.grid else None
    distributions = parse_distributions(args.dist) if grid is None else None
    if args.output:
        check_output(Path(args.output))
    model = invocation.compile(args.file, invocation.overrides(args))
    signals = parse_assignments(args.input, model.inputs + tuple(model.params), Path.cwd(), invocation.limits,
                                model.conversion)
    progress = Progress()
    try:
        result = sweep(model, args.t_end, args.dt, grid, args.samples if grid is None else None, distributions,
                       args.seed, args.metric, args.target, args.method, args.every, signals, args.workers,
                       cluster_of(args), progress, invocation.limits, args.chunk_size)
    finally:
        progress.close()
    if args.output and args.output.endswith(".parquet"):  # the command that made it, in the table's metadata
        write_output(Path(args.output), result.parquet(_banner(args)))
    elif args.output:  # a CSV opens with its header row, as every reader expects
        write_output(Path(args.output), result.csv())
    else:
        sys.stdout.write(result.csv())
    if args.output:
        said_written(args.output, f": {len(result.rows)} runs, {len(result.metrics)} metrics")
    return 0
