"""What is done with a compiled model: every verb of the command line, as a function over a `Model`.

    Model -simulate-> Trajectory                  (pogc.running.simulation, on a generated simulator)
    Model -simulate_batch-> Batch                 (many parameter sets, the loop in C)
    Model (+ Trajectory) -analyse-> Report        (pogc.report)
    Model -equilibrium-> Equilibrium              (pogc.linearize)
    Model -linearize-> Linearization              (pogc.linearize; `linearize_symbolic` before a point)
    Model -sweep-> Sweep                          (pogc.analyses.studies: a grid or samples, over cores or a cluster)
    Model + measured data -fit-> FitResult        (pogc.analyses.studies)
    Model -scheme-> SVG text                      (pogc.targets.scheme)

Each returns a record; what prints or writes it is its view or target (`pogc.front.views`, the report's
views, the studies' tables), so a notebook or a script does everything the CLI does.  Imports NumPy
(the compiler's front, `pogc.compiler.pipeline`, does not).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pogc.analyses import congruence
from pogc.analyses.operating import Equilibrium, Linearization, SymbolicLinearization, linearize_symbolic
from pogc.analyses.operating import equilibrium as solve_equilibrium
from pogc.analyses.operating import linearize as linearize_at
from pogc.analyses.starting import Initial, initial_state
from pogc.analyses.studies import (
    Cluster,
    FitResult,
    Study,
    Sweep,
    default_metrics,
    grid_sets,
    parse_metrics,
    run_study,
    sample_sets,
)
from pogc.analyses.studies import fit as least_squares
from pogc.analyses.transfer import TransferMatrix
from pogc.analyses.transfer import transfer as transfer_matrix
from pogc.compiler.model import Model
from pogc.compiler.pipeline import compile_source
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.kinds import UnsupportedKind
from pogc.ground.limits import DEFAULT_LIMITS, Limits
from pogc.importing.circuit import Circuit
from pogc.importing.load import import_file
from pogc.report.analysis import Report, with_trajectory
from pogc.report.analysis import analyse as structure
from pogc.running.runs import refuse_above_limits
from pogc.running.runtime import ATOL, RTOL
from pogc.running.signals import Signal
from pogc.running.simulation import Batch, Trajectory, columns_of
from pogc.running.simulation import simulate as run
from pogc.running.simulation import simulate_batch as run_batch
from pogc.targets.codegen import column_units
from pogc.targets.scheme import draw_scheme

__all__ = ["NetworkImport", "TransferMatrix", "import_network", "invert", "reduce", "transfer", "transform",
           "Equilibrium", "FitResult", "Linearization", "SymbolicLinearization", "Sweep", "analyse", "equilibrium",
           "fit", "linearize", "linearize_symbolic", "scheme", "simulate", "simulate_batch", "sweep"]


@dataclass(frozen=True)
class NetworkImport:
    """An imported circuit: the compiled model, its `.pog` text, the signals of its time-varying sources
    (by input name, for `simulate`) and the netlist's `.tran` (step, end), if it has one."""

    model: Model
    text: str
    signals: dict[str, Signal]
    transient: tuple[float, float] | None
    circuit: Circuit


def import_network(path, fmt: str | None = None, limits: Limits = DEFAULT_LIMITS, root=None) -> NetworkImport:
    """A SPICE netlist or a POG Modeler scheme as a model (`pogc import`); `fmt`: "spice" or "pog-modeler"
    (by default told from the file)."""
    imported = import_file(path, fmt, limits, root)
    name = f"{imported.circuit.name}.pog"
    model = compile_source(imported.text, name, {}, limits)
    signals = {s.name: Signal(*s.signal) for s in imported.circuit.sources if s.signal is not None}
    run_card = imported.circuit.transient
    return NetworkImport(model, imported.text, signals, (run_card.step, run_card.end) if run_card else None,
                         imported.circuit)


def transfer(model: Model, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
             at: Mapping[str, float] | str | None = None, numeric: bool = False) -> TransferMatrix:
    """H(s) = C (s L - A)⁻¹ B + D from `inputs` to `outputs` (`pogc transfer`): symbolic in the parameters for a
    linear model, of the linearisation at `at` for a nonlinear one; poles, zeros and DC gains at the defaults."""
    return transfer_matrix(model, inputs, outputs, at, numeric)


def transform(model: Model, T, Tu=None, names: Sequence[str] | None = None) -> Model:
    """The model in the coordinates `x = T z + Tu u` (T invertible, symbolic or numbers): Lt = Tᵀ L T,
    At = Tᵀ A T, Bt = Tᵀ (B + A Tu), its old states as outputs.  Its `.pog` text is `origin.source`."""
    return congruence.transform(model, T, Tu, names).model


def reduce(model: Model, rigid: Sequence[str]) -> Model:
    """`rigid` stores (springs taken as rigid, inductances as negligible) eliminated by the congruent
    transformation that ties the states they joined (`pogc reduce`).  Its `.pog` text is `origin.source`."""
    return congruence.reduce(model, rigid).model


def invert(model: Model, input_name: str, output_name: str) -> Model:
    """The model driven by its output `output_name`, giving the input `input_name` it needs (`pogc invert`).
    Its `.pog` text is `origin.source`."""
    return congruence.invert(model, input_name, output_name).model


def simulate(model: Model, target: str, t_end: float, dt: float, method: str = "rk4",
             signals: Mapping[str, Signal] | None = None, every: int = 1, rtol: float = RTOL,
             atol: float = ATOL, initial: Initial | None = None) -> Trajectory:
    """Run the model's generated simulator (`python` or `c`); `rtol` and `atol` are the adaptive method's
    tolerances of each step (`atol` relative to each state's nominal size, `Model.nominal_sizes`).  `initial`
    is where it starts, if not at the model's initial state: `"equilibrium"` (at the inputs' values at t = 0),
    a `.json` file's states, `{state: value}`, z itself, or a list of these (`pogc simulate --init`)."""
    signals = dict(signals or {})
    return run(model, target, t_end, dt, method, signals, every, rtol, atol, initial_state(model, initial, signals))


def simulate_batch(model: Model, target: str, t_end: float, dt: float, method: str = "rk4", params=None,
                   signals=None, every: int = 1) -> Batch:
    """Many runs at once: one per parameter set (`[{name: value}, ...]` or an array (runs, N_PARAMS)).

    `signals` is one `{name: Signal}` for every run, or a list with one per
    run.  With `target="c"` the loop over the runs is in C.
    """
    return run_batch(model, target, t_end, dt, method, params, signals if signals is None or isinstance(signals, list)
                     else [signals], every)


def analyse(model: Model, trajectory: Trajectory | None = None,
            signals: Mapping[str, Signal] | None = None) -> Report:
    """The energy-dissipation report; with a trajectory (and the signals that drove it), its energy books too."""
    try:
        result = structure(model)
    except UnsupportedKind as error:
        raise error.at_first_block(model.blocks) from None
    if trajectory is not None:
        result = with_trajectory(result, trajectory, dict(signals or {}))
    return result


def equilibrium(model: Model, inputs: Mapping[str, float] | None = None,
                fixed: Mapping[str, float] | None = None, guess: Mapping[str, float] | None = None) -> Equilibrium:
    """The states where `L x' = 0` and the kinematic rates vanish, at the given inputs (else their defaults),
    with the states in `fixed` held; Newton starts from the initial state, or from `guess` for the states it
    names.  The result says whether the point is stable (the eigenvalues of the linearisation there)."""
    return solve_equilibrium(model, inputs, fixed, guess=guess)


def linearize(model: Model, at: Mapping[str, float] | str = "initial", inputs: Mapping[str, float] | None = None,
              input_names: Sequence[str] | None = None, output_names: Sequence[str] | None = None,
              average: Mapping[str, float] | None = None) -> Linearization:
    """`dz' = A dz + B du, dy = C dz + D du` at "initial", "equilibrium" or a mapping of the states; `average`
    averages a kinematic state out over its period (see `pogc.linearize.linearize`)."""
    return linearize_at(model, at, inputs, input_names, output_names, average)


def scheme(model: Model, command: str | None = None) -> str:
    """The SVG text of the model's POG scheme; `command` is what regenerates it (its banner)."""
    return draw_scheme(model, command)


def study(model: Model, names: Sequence[str], t_end: float, dt: float, target: str = "c", method: str = "rk4",
          every: int = 1, signals: Mapping[str, Signal] | None = None, metrics=(),
          limits: Limits = DEFAULT_LIMITS, streamed: bool = False) -> Study:
    """The plain-data description of many runs of `model` that differ in the parameters `names` (what a sweep's
    or a fit's workers run); refused above the step and memory limits, or for a name that is no parameter.
    `streamed`: only the metrics are kept (a sweep on the C simulator), so the rows' memory limit does not
    apply."""
    unknown = [n for n in names if n not in model.params]
    if unknown:
        raise PogError([Diagnostic("P503", f"`{unknown[0]}` is not a parameter of `{model.name}`", None,
                                   hints=("its parameters are " + ", ".join(model.params),))])
    if model.origin is None:
        raise PogError([Diagnostic("P502", f"`{model.name}` does not say what it was compiled from", None,
                                   hints=("compile it with pogc.load or pogc.compile_source",))])
    run_bytes = refuse_above_limits(t_end, dt, every, len(columns_of(model)), limits, keeps_rows=not streamed)
    origin = model.origin
    return Study(origin.source, model.file, origin.overrides, origin.search_path, target, t_end, dt, method, every,
                 tuple((n, s.times, s.values) for n, s in (signals or {}).items()), tuple(names), tuple(metrics),
                 origin.root, run_bytes)


def sweep(model: Model, t_end: float, dt: float, grid: Mapping[str, Sequence[float] | np.ndarray] | None = None,
          samples: int | None = None, distributions: Mapping[str, tuple[str, float, float]] | None = None,
          seed: int = 0, metrics: Sequence[str] | None = None, target: str = "c", method: str = "rk4", every: int = 1,
          signals: Mapping[str, Signal] | None = None, workers: int | None = None,
          scheduler: str | Cluster | None = None,
          progress: Callable[[int, int], None] | None = None, limits: Limits = DEFAULT_LIMITS,
          chunk_size: int | None = None) -> Sweep:
    """Run the model at every point of a full `grid` ({name: values}), or at `samples` random draws of
    `distributions` ({name: ("uniform" | "normal" | "lognormal", a, b)}), and take `metrics` ("KIND:COLUMN":
    final, max, min, mean or ptp; default the final states, outputs and energy books) of each run.

    The runs go to a process per core (`workers`), or to the Dask cluster of `scheduler` (an address, or a
    `pogc.analyses.studies.Cluster` with TLS files and timeouts; pogc trusts it as Dask does: see docs/trust.md), in
    about four chunks per worker, or in chunks of `chunk_size` runs."""
    if chunk_size is not None and chunk_size < 1:
        raise PogError([Diagnostic("P502", f"a chunk of {chunk_size} runs is not a positive count", None,
                                   hints=("chunk_size=50, or None for about four chunks per worker",))])
    if (grid is None) == (samples is None):
        raise PogError([Diagnostic("P502", "a sweep is over a grid or over samples, one of the two", None,
                                   hints=("give grid={name: values}, or samples=N with distributions",))])
    grid_arrays = {name: np.asarray(values, dtype=float) for name, values in grid.items()} if grid is not None \
        else None
    runs = math.prod(len(v) for v in grid_arrays.values()) if grid_arrays is not None else int(samples or 0)
    if runs > limits.runs:
        raise PogError([Diagnostic("P611", f"the sweep is {runs:_} runs, more than the limit of {limits.runs:_}",
                                   None, hints=("fewer grid points or samples",
                                                f"raise the limit with `--limit runs={runs}` if you mean it"))])
    names, rows = grid_sets(grid_arrays) if grid_arrays is not None else sample_sets(
        int(samples or 0), dict(distributions or {}), seed)
    columns = columns_of(model)
    chosen = parse_metrics(metrics, columns) if metrics else default_metrics(columns)
    plan = study(model, names, t_end, dt, target, method, every, signals, chosen, limits, streamed=target == "c")
    units = {**dict(zip(columns, column_units(model))), **{name: model.unit(name) for name in names}}
    return Sweep(names, rows, chosen, run_study(plan, rows, workers, scheduler, progress, chunk_size), units)


def fit(model: Model, times: np.ndarray, measured: Mapping[str, np.ndarray], params: Sequence[str], dt: float,
        t_end: float | None = None, bounds: Mapping[str, tuple[float | None, float | None]] | None = None,
        target: str = "c", method: str = "rk4", every: int = 1, signals: Mapping[str, Signal] | None = None,
        limits: Limits = DEFAULT_LIMITS) -> FitResult:
    """Fit `params` so that the simulated columns match `measured` ({column: values at `times`}) by nonlinear
    least squares, from the parameters' defaults, within `bounds` ({name: (low, high)}, None for open).
    `t_end` defaults to the first step at or after the last measured time."""
    names = tuple(params)
    if not names:
        raise PogError([Diagnostic("P502", "no parameter to fit", None, hints=("--params R_t,R_i",))])
    if t_end is None:
        t_end = math.ceil(float(times[-1]) / dt - 1e-9) * dt
    plan = study(model, names, t_end, dt, target, method, every, signals, (), limits)
    records = {p.name: p for p in model.param_records}
    low = np.array([0.0 if records[n].sign in ("positive", "nonnegative") else -np.inf for n in names])
    high = np.full(len(names), np.inf)
    for name, (lo, hi) in (bounds or {}).items():
        if name not in names:
            raise PogError([Diagnostic("P502", f"bounds for `{name}`, which is not fitted", None,
                                       hints=("give bounds for a fitted parameter: " + ", ".join(names),))])
        k = names.index(name)
        low[k] = lo if lo is not None else low[k]
        high[k] = hi if hi is not None else high[k]
        if not low[k] < high[k]:
            raise PogError([Diagnostic("P502", f"the bounds of `{name}` are empty", None, hints=("give LO < HI",))])
    start = np.clip(np.array([float(records[n].default) for n in names]), low + 1e-300, high)
    return least_squares(plan, start, (low, high), times, measured)
