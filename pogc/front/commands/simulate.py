"""`pogc simulate FILE --t-end T --dt H`: build the model's simulator, run it, write the trajectory.

Its options are `options.add_simulate_arguments`, which the warm start (`pogc.front.warm`) parses with too.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pogc.analyses.starting import initial_state
from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_simulate_arguments, check_steps
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.writer import check_output, output_banner
from pogc.report.plots import plot
from pogc.running import runcard
from pogc.running.runs import refuse_above_limits, simulate_and_write
from pogc.running.signals import parse_assignments
from pogc.running.simulation import CLibrary, columns_of, runner

DESCRIPTION = ("Generate the model's simulator, build it (C) or import it (Python), run it and write the "
               "trajectory as CSV and/or a plot.")
EPILOG = ("examples:\n  pogc simulate models/rlc.pog --t-end 0.5 --dt 1e-4 --csv rlc.csv --plot rlc.png\n"
          "  pogc simulate models/engine.pog --target c --t-end 1 --dt 1e-5 --method midpoint \\\n"
          "      --input 'R_t=pwl(0:140, 0.3:140, 0.3:40, 0.6:40, 0.6:140)' --csv engine.csv --plot engine.png\n"
          "  pogc simulate models/dc_motor.pog --t-end 0.1 --dt 1e-4 --init equilibrium --input tau_L=0.01")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_simulate_arguments(parser)


def _plot_groups(model, text: str | None) -> list[str] | None:
    """The blocks with a state and the named outputs to plot, one axis each."""
    groups = [g.strip() for g in text.split(",")] if text else None
    blocks = {b.name for b in model.state_blocks}
    outputs = {o.name for o in model.outputs}
    for group in groups or ():
        if group not in blocks | outputs:
            hint = "the blocks with a state are " + ", ".join(sorted(blocks))
            if outputs:
                hint += ", the outputs " + ", ".join(sorted(outputs))
            raise PogError([Diagnostic("P503", f"`{group}` in `--plot-states` is neither a block with a state nor an "
                                       "output", None, hints=(hint,))])
    return groups


def run(args, invocation: Invocation) -> int:
    args.every = check_steps(args.t_end, args.dt, args.every)
    for path in (args.csv, args.plot):
        if path:
            check_output(Path(path))
    model = invocation.compile(args.file, invocation.overrides(args))
    signals = parse_assignments(args.input, model.inputs + tuple(model.params), Path.cwd(), invocation.limits,
                                model.conversion, model.value_bounds)
    groups = _plot_groups(model, args.plot_states)
    initial = initial_state(model, args.init, signals, invocation.limits)
    # before a simulator is built
    refuse_above_limits(args.t_end, args.dt, args.every, len(columns_of(model)), invocation.limits)
    simulator = runner(model, args.target)
    if isinstance(simulator, CLibrary):
        runcard.record(args, model, simulator.kernel)  # the next run of this command line starts warm
    banner = output_banner(["pogc", "simulate", args.file])
    return simulate_and_write(simulator, args, signals, lambda trajectory: plot(model, trajectory, groups, banner),
                              initial)
