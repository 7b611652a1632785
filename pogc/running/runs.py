"""A run as the command line makes it, once a simulator is at hand: plan it, run it, check its energy
balance, write the trajectory, say what was done.

Shared by the cold path (`pogc.front.cli`: a model compiled in this process) and the warm start (`pogc.front.launch`:
a run card's library, no compiler imported), so both print and write the same.  Light on purpose.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.limits import Limits
from pogc.ground.writer import STDOUT, is_pogc_csv, said_written, write_output
from pogc.running.runtime import ATOL, RTOL

if TYPE_CHECKING:
    from pogc.running.runtime import Trajectory
    from pogc.running.signals import Signal

# Above this many steps, a short pilot run times the simulator and the estimate is shown first.
PILOT_ABOVE = 200_000
PILOT_STEPS = 2_000


class Runner(Protocol):
    """A simulator ready to run (`runtime.Library`, or the CLI's Python one)."""

    name: str
    columns: tuple[str, ...]

    def step_warning(self, method: str, dt: float) -> str | None: ...

    def run(self, t_end: float, dt: float, method: str, signals: dict[str, Signal], every: int = 1,
            rtol: float = RTOL, atol: float = ATOL, initial: np.ndarray | None = None) -> Trajectory: ...


def tolerances(args) -> dict[str, float]:
    """The adaptive method's `--rtol` and `--atol` where the command line gives them."""
    return {name: value for name in ("rtol", "atol") if (value := getattr(args, name, None)) is not None}


def _steps_and_rows(t_end: float, dt: float, every: int) -> tuple[int, int]:
    steps = round(t_end / dt)
    return steps, steps // every + 1


def refuse_above_limits(t_end: float, dt: float, every: int, columns: int, limits: Limits,
                        keeps_rows: bool = True) -> int:
    """P611 for a run of more steps than the limit, or whose rows would take more memory than its limit (every
    command that simulates: simulate, report --simulate, sweep and fit, before a simulator is built; a run that
    `keeps_rows=False`, a sweep's on the C simulator, has no rows to hold).  Returns the bytes the run's rows
    take (0 if it keeps none)."""
    steps, rows = _steps_and_rows(t_end, dt, every)
    size = rows * columns * 22  # bytes of CSV: a double's repr and its comma
    if steps > limits.steps:
        raise PogError([Diagnostic("P611", f"`--t-end {t_end:g} --dt {dt:g}` is {steps:_} steps, more than "
                                   f"the limit of {limits.steps:_}; its output would be about {_bytes(size)}", None,
                                   hints=("a larger --dt (with --method midpoint, which is stable at any step), "
                                          "or a shorter --t-end",
                                          f"raise the limit with `--limit steps={steps}` if you mean it"))])
    memory = rows * columns * 8 if keeps_rows else 0
    if memory > limits.run_memory:
        raise PogError([Diagnostic("P611", f"the {rows:_} rows of {columns} columns this run keeps would take "
                                   f"{_bytes(memory)}, more than the limit of {_bytes(limits.run_memory)}", None,
                                   hints=("keep fewer rows with a larger --every",
                                          f"raise the limit with `--limit run-memory={memory}` if you mean it"))])
    return memory


def plan(runner: Runner, args, signals: dict[str, Signal]) -> None:
    """Say what the run risks (RK4 above its stability limit) and what a long one will cost before it starts;
    `refuse_above_limits` came first."""
    steps, rows = _steps_and_rows(args.t_end, args.dt, args.every)
    size = rows * len(runner.columns) * 22
    warning = runner.step_warning(args.method, args.dt)
    if warning:
        sys.stderr.write(f"warning: {warning}\n")
    if steps > PILOT_ABOVE:
        pilot = min(PILOT_STEPS, steps)
        start = time.monotonic()
        runner.run(args.dt * pilot, args.dt, args.method, signals, args.every)
        seconds = (time.monotonic() - start) * steps / pilot
        sys.stderr.write(f"pogc: {steps:_} steps, about {seconds:.3g} s and {_bytes(size)} of output\n")


def _bytes(size: int) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if size >= scale:
            return f"{size / scale:.3g} {unit}"
    return f"{size} bytes"


def check_balance(trajectory: Trajectory) -> None:
    """Warn when the energy balance does not close: the result is then not to be trusted."""
    energy, w_in, w_diss = (trajectory.column(name) for name in ("E", "W_in", "W_diss"))
    moved = max(float(np.ptp(energy)), float(np.max(np.abs(w_in))), float(np.max(np.abs(w_diss))), 1e-300)
    residual = abs(energy[-1] - energy[0] - w_in[-1] + w_diss[-1])
    # a run at rest moves nothing: there the books are held to the rounding of the energy stored
    if not residual <= max(1e-3 * moved, 1e-12 * float(np.max(np.abs(energy)))):
        sys.stderr.write(f"warning: the energy balance residual {residual:.3g} is {residual / moved:.2g} of the "
                         "energy moved: the step is too large for this method, or the model is stiff; try a "
                         "smaller --dt or --method midpoint\n")


def simulate_and_write(runner: Runner, args, signals: dict[str, Signal],
                       plot: Callable[[Trajectory], bytes] | None = None, initial: np.ndarray | None = None) -> int:
    """`pogc simulate` after its model and `refuse_above_limits`: the run (from `initial`, z at t = 0, where
    given), its checks, its CSV (and the plot `plot` draws)."""
    plan(runner, args, signals)
    trajectory = runner.run(args.t_end, args.dt, args.method, signals, args.every, **tolerances(args),
                            initial=initial)
    check_balance(trajectory)
    if args.csv:
        text = trajectory.to_csv()  # the header first: pandas, spreadsheets and numpy read it as it is
        write_output(Path(args.csv), text, lambda old: is_pogc_csv(old, text.split("\n", 1)[0]))
    if args.plot and plot is not None:
        write_output(Path(args.plot), plot(trajectory))
    final = trajectory.data[-1]
    energy = trajectory.column("E")
    residual = energy[-1] - energy[0] - final[trajectory.columns.index("W_in")] + final[
        trajectory.columns.index("W_diss")]
    summary = sys.stderr if STDOUT in (args.csv, args.plot) else sys.stdout  # not into the CSV on stdout
    summary.write(f"simulated `{runner.name}` to t = {args.t_end:g} s with {args.method} ({args.target}): "
                  f"{len(trajectory.data)} rows; energy balance residual {residual:.3g}\n")
    summary.flush()
    for path in (args.csv, args.plot):
        said_written(path)
    return 0
