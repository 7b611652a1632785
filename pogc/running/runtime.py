"""A built simulator at run time: the generated C library called through ctypes, and what runs give back.

Light on purpose (ctypes and NumPy, nothing of the compiler): a warm `pogc
simulate` (`pogc.front.launch`) runs a library from the cache with no model in the
process, only its `Kernel`, the facts its run card kept.
"""

from __future__ import annotations

import ctypes
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.display import shown
from pogc.ground.methods import DENSE_MOST, METHODS, STACK_MOST, scheme_for
from pogc.ground.writer import CSV_BOOKS as BOOKS  # noqa: F401 - the energy books, every trajectory's last columns
from pogc.ground.writer import header_with_units

if TYPE_CHECKING:
    from pogc.running.signals import Signal


def fail(message: str, hint: str) -> PogError:
    return PogError([Diagnostic("P507", message, None, hints=(hint,))])


@dataclass(frozen=True)
class Trajectory:
    columns: tuple[str, ...]
    data: np.ndarray  # one row per output time
    target: str = ""  # what made it: the simulator, its method, end time and step
    method: str = ""
    t_end: float = float("nan")
    dt: float = float("nan")
    units: tuple[str, ...] = ()  # each column's unit ("" where none), as `codegen.column_units` gives them

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def unit(self, name: str) -> str:
        return self.units[self.columns.index(name)] if self.units else ""

    def to_csv(self, banner: str = "") -> str:
        """The rows under one header row that names each column's unit: `t [s],P_i [kg],...`."""
        lines = ([banner] if banner else []) + [header_with_units(self.columns, self.units)]
        lines.extend(",".join(repr(float(v)) for v in row) for row in self.data)
        return "\n".join(lines) + "\n"

    def _repr_html_(self) -> str | None:  # a notebook's display protocol (pogc.ground.display)
        return shown("trajectory_html", self)


class Progress:
    """A progress bar on stderr, shown only for runs longer than a second, on a terminal."""

    def __init__(self) -> None:
        self.start = time.monotonic()
        self.shown = False
        self.enabled = sys.stderr.isatty()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or time.monotonic() - self.start < 1.0:
            return
        width = 30
        filled = int(width * done / total)
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {100 * done // total:3d}%")
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


class _Signal(ctypes.Structure):
    _fields_ = [("is_input", ctypes.c_int), ("index", ctypes.c_int), ("count", ctypes.c_long),
                ("times", ctypes.POINTER(ctypes.c_double)), ("values", ctypes.POINTER(ctypes.c_double))]


_PROGRESS = ctypes.CFUNCTYPE(None, ctypes.c_long, ctypes.c_long)
_NO_BOOKS = 16  # NAME_NO_BOOKS
RTOL, ATOL = 1e-8, 1e-10  # the adaptive method's defaults, in both simulators
SMALLEST_RTOL = 100 * float(np.finfo(float).eps)  # below this no step meets the tolerance in double precision


# RK4's stability region reaches about 2.8 along both axes; 2.5 leaves a margin (as the report's modes do)
RK4_REACH = 2.5


def central_differences(rates, z0: np.ndarray, n: int) -> np.ndarray | None:
    """d(rates)/dz over the first n entries of z, n x n; None where a value is not finite (no modes to give)."""
    x0 = np.abs(z0[:n])
    fallback = float(np.max(x0)) if np.any(x0 > 0) else 1.0
    jacobian = np.empty((n, n))
    for j in range(n):
        h = 1e-6 * (x0[j] if x0[j] > 0 else fallback)
        up, down = z0.copy(), z0.copy()
        up[j] += h
        down[j] -= h
        try:
            column = (rates(up)[:n] - rates(down)[:n]) / (up[j] - down[j])
        except (ArithmeticError, ValueError):
            return None
        jacobian[:, j] = column
    return jacobian if np.isfinite(jacobian).all() else None


# Past DENSE_MOST states (the targets' bound on dense matrices) the fastest mode comes from ARPACK on
# Jacobian-vector products (each two calls of `rates`, linear in the model), not from the dense Jacobian's
# eigenvalues (n^2 memory, n^3 time: 1.25 GB at 12 500 states, 80 GB at 100 000).
def largest_by_products(rates, z0: np.ndarray, n: int) -> float | None:
    """|lambda|max of d(rates)/dz over the first n entries of z at z0, by Arnoldi iteration (scipy's ARPACK) on
    central-difference products J v; None when it does not converge or a value is not finite."""
    from scipy.sparse.linalg import ArpackError, ArpackNoConvergence, LinearOperator, eigs

    scale = float(np.linalg.norm(z0[:n])) / np.sqrt(n) or 1.0

    def product(v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=float).ravel()
        size = float(np.linalg.norm(v))
        if size == 0:
            return np.zeros(n)
        h = 1e-6 * scale / size
        up, down = z0.copy(), z0.copy()
        up[:n] += h * v
        down[:n] -= h * v
        return (np.asarray(rates(up), dtype=float)[:n] - np.asarray(rates(down), dtype=float)[:n]) / (2 * h)

    operator = LinearOperator((n, n), matvec=product, dtype=float)
    try:
        values = eigs(operator, k=1, which="LM", tol=1e-4, maxiter=200, return_eigenvectors=False)
    except ArpackNoConvergence as partial:
        values = partial.eigenvalues
    except (ArpackError, ArithmeticError, ValueError):
        return None
    found = np.abs(np.asarray(values))
    return float(found.max()) if found.size and np.isfinite(found).all() else None


def jacobian_step_limit(rates, z0: np.ndarray, n: int) -> float | None:
    """The largest stable RK4 step (with a margin) for the fastest eigenvalue of d(rates)/dz over the first n
    entries of z at z0, by central differences (2n calls of `rates`; past `DENSE_MOST` states, Arnoldi
    iteration on products instead); None when there is no finite mode."""
    if n == 0:
        return None
    with np.errstate(all="ignore"):
        if n > DENSE_MOST:
            largest = largest_by_products(rates, z0, n)
            return RK4_REACH / largest if largest is not None and largest > 0 else None
        jacobian = central_differences(rates, z0, n)
        if jacobian is None:
            return None
        try:
            eigenvalues = np.linalg.eigvals(jacobian)
        except np.linalg.LinAlgError:
            return None
    largest = float(np.max(np.abs(eigenvalues)))
    return RK4_REACH / largest if np.isfinite(largest) and largest > 0 else None


def stack_bytes(n_z: int) -> int:
    """The stack a C run of `n_z` states is given past `STACK_MOST`: 64 doubles a state (the deepest path holds
    some 25 arrays of them, and a long function's temporaries) and 16 MB, in whole pages."""
    wanted = 16 * 2 ** 20 + 64 * 8 * n_z
    return -(-wanted // 65536) * 65536


def on_a_stack_for(n_z: int, call):
    """`call()`, on a thread of its own with a stack sized to the model past `STACK_MOST` states (the 8 MB of
    the main thread overflow: a 100 000-state run died of a segmentation fault); its result, or its error."""
    if n_z <= STACK_MOST:
        return call()
    outcome: list = []

    def run() -> None:
        try:
            outcome.append((True, call()))
        except BaseException as error:  # handed to the caller's thread, as a direct call would raise it
            outcome.append((False, error))

    previous = threading.stack_size(stack_bytes(n_z))
    try:
        thread = threading.Thread(target=run, name="pogc-run", daemon=True)  # Ctrl-C need not wait for it
        thread.start()
    finally:
        threading.stack_size(previous)
    thread.join()
    succeeded, value = outcome[0]
    if not succeeded:
        raise value
    return value


def too_large_for_dense(what: str, n_z: int, hint: str) -> PogError:
    """A method refused for a model past `DENSE_MOST` states: `what` it would solve, what to use instead."""
    return PogError([Diagnostic("P502", f"{what} of the {n_z:_} states, which it does only to {DENSE_MOST:_} "
                                f"states ({8 * n_z ** 2 / 1e9:.3g} GB a matrix here)", None, hints=(hint,))])


def rk4_warning(name: str, method: str, dt: float, limit: float | None, nonlinear: bool = False) -> str | None:
    """A warning when a fixed RK4 step is above the stability limit of the model's fastest mode.  For a
    nonlinear model the limit is the one at the initial state, which the run leaves (an orifice starting at
    zero pressure difference is at its steepest there, #48): said as such, not as a likely blow-up."""
    if method != "rk4" or limit is None or dt <= limit:
        return None  # the implicit midpoint rule is stable at any step; the adaptive one picks its own
    if nonlinear:
        return (f"--dt {dt:g} is above the RK4 stability limit of about {limit:.3g} s of `{name}` at its initial "
                "state (a nonlinear model: the limit moves as the run leaves it); if the run blows up, use "
                f"--dt {limit / 2:.2g} or --method midpoint")
    return (f"--dt {dt:g} is above the RK4 stability limit of about {limit:.3g} s for the fastest mode of "
            f"`{name}` (at its defaults): the run will likely blow up; use --dt {limit / 2:.2g} or "
            "--method midpoint")


def stopped(name: str, message: str, warning: str | None) -> PogError:
    """P510: the simulator stopped at a value that is not finite; the message says when and where."""
    hints = [warning] if warning else []
    hints.append("check the inputs and parameter signals, or try a smaller --dt or --method midpoint")
    return PogError([Diagnostic("P510", f"the simulation of `{name}` stopped: {message}", None,
                                hints=tuple(hints))])



@dataclass(frozen=True)
class Kernel:
    """What running a model's C library needs to know of the model: its names and sizes."""

    name: str
    path: Path  # the built shared library
    params: tuple[str, ...]  # in the order of the parameter vector
    inputs: tuple[str, ...]
    n_energy: int  # energy states: the first entries of z
    n_z: int  # energy and kinematic states
    columns: tuple[str, ...]
    nonlinear: bool
    units: tuple[str, ...] = ()  # each column's unit


def library_facts(path: Path, name: str) -> tuple[tuple[int, ...], tuple[tuple[str, ...], ...]] | None:
    """What a model's built library says of itself: (N_STATES, N_Z, N_INPUTS, N_PARAMS, N_OUTPUTS) and the names
    of its states, inputs, parameters and outputs; None when it is not such a library.  A run card's facts
    are checked against these before the library is run with buffers of the card's sizes."""
    try:
        lib = ctypes.CDLL(str(path))
        shape = tuple(int(n) for n in (ctypes.c_long * 5).in_dll(lib, f"{name}_shape"))
        if any(n < 0 or n > 10_000_000 for n in shape):
            return None
        names = []
        for what, count in (("z", shape[1]), ("input", shape[2]), ("param", shape[3]), ("output", shape[4])):
            table = (ctypes.c_char_p * max(1, count)).in_dll(lib, f"{name}_{what}_names")
            names.append(tuple((table[k] or b"").decode("utf-8", "replace") for k in range(count)))
    except (OSError, ValueError, AttributeError):
        return None
    return shape, tuple(names)


@dataclass(frozen=True)
class Batch:
    """Many runs of one model on the same time grid: data[run, row, column]."""

    columns: tuple[str, ...]
    data: np.ndarray
    target: str = ""
    method: str = ""
    t_end: float = float("nan")
    dt: float = float("nan")
    units: tuple[str, ...] = ()

    def __len__(self) -> int:
        return self.data.shape[0]

    def run(self, k: int) -> Trajectory:
        return Trajectory(self.columns, self.data[k], self.target, self.method, self.t_end, self.dt, self.units)

    def column(self, name: str) -> np.ndarray:
        """One column of every run: (runs, rows)."""
        return self.data[:, :, self.columns.index(name)]


class Library:
    """The generated C simulator of a model as a shared library, called with numpy arrays."""

    def __init__(self, kernel: Kernel):
        self.kernel = kernel
        self.name = kernel.name
        self.path = kernel.path
        self.lib = ctypes.CDLL(str(self.path))
        prefix = kernel.name
        self._rows = getattr(self.lib, f"{prefix}_rows")
        self._rows.restype = ctypes.c_long
        self._rows.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_long]
        self._batch = getattr(self.lib, f"{prefix}_run_batch")
        self._batch.restype = ctypes.c_int
        double_p = ctypes.POINTER(ctypes.c_double)
        self._batch.argtypes = [ctypes.c_long, double_p, double_p, double_p, ctypes.POINTER(_Signal), ctypes.c_int,
                                ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_long, ctypes.c_double,
                                ctypes.c_double, double_p, _PROGRESS, ctypes.POINTER(ctypes.c_long), ctypes.c_char_p,
                                ctypes.c_int]
        self._metrics = getattr(self.lib, f"{prefix}_run_metrics")
        self._metrics.restype = ctypes.c_int
        int_p = ctypes.POINTER(ctypes.c_int)
        self._metrics.argtypes = [ctypes.c_long, double_p, double_p, double_p, ctypes.POINTER(_Signal), ctypes.c_int,
                                  ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_long, ctypes.c_double,
                                  ctypes.c_double, ctypes.c_int, int_p, int_p, double_p, _PROGRESS,
                                  ctypes.POINTER(ctypes.c_long), ctypes.c_char_p, ctypes.c_int]
        self.n_params = len(kernel.params)
        self.n_inputs = len(kernel.inputs)
        self.n_z = kernel.n_z
        self.params = kernel.params
        self.columns = kernel.columns
        self.units = kernel.units
        self._step_limit: list[float | None] = []

    def defaults(self) -> np.ndarray:
        """The default parameter vector, in the order of the model's parameters."""
        return np.array(self._default_buffer("params", self.n_params)[:self.n_params], dtype=float)

    def _default_buffer(self, what: str, size: int) -> ctypes.Array:
        """The model's default parameters (`params`, as its struct of doubles) or inputs, as C fills them."""
        buffer = (ctypes.c_double * max(1, size))()
        getattr(self.lib, f"{self.name}_default_{what}")(buffer)
        return buffer

    def initial_state(self) -> np.ndarray:
        """z at t = 0 for the default parameters."""
        z = (ctypes.c_double * max(1, self.n_z))()
        getattr(self.lib, f"{self.name}_initial_state")(self._default_buffer("params", self.n_params), z)
        return np.array(z[:self.n_z], dtype=float)

    def rates(self, z: np.ndarray) -> np.ndarray:
        """z' at t = 0, for the default parameters and inputs."""
        params = self._default_buffer("params", self.n_params)
        u = self._default_buffer("inputs", self.n_inputs)
        state = (ctypes.c_double * max(1, self.n_z))(*np.asarray(z, dtype=float))
        dz = (ctypes.c_double * max(1, self.n_z))()
        getattr(self.lib, f"{self.name}_rhs")(ctypes.c_double(0.0), state, u, params, dz)
        return np.array(dz[:self.n_z], dtype=float)

    def step_limit(self) -> float | None:
        """The largest stable RK4 step at the defaults (`jacobian_step_limit` at the initial state), kept."""
        if not self._step_limit:
            self._step_limit.append(jacobian_step_limit(self.rates, self.initial_state(), self.kernel.n_energy))
        return self._step_limit[0]

    def step_warning(self, method: str, dt: float) -> str | None:
        return rk4_warning(self.name, method, dt, self.step_limit() if method == "rk4" else None,
                           self.kernel.nonlinear)

    def default_inputs(self) -> np.ndarray:
        return np.array(self._default_buffer("inputs", self.n_inputs)[:self.n_inputs], dtype=float)

    def _signal_tables(self, runs: list[dict[str, Signal]]) -> tuple[ctypes.Array, int, list]:
        names = sorted(runs[0]) if runs else []
        if any(sorted(signals) != names for signals in runs):
            raise fail("every run of a batch needs signals for the same names", "give each run the same keys")
        keep: list = []
        tables = (_Signal * max(1, len(runs) * len(names)))()
        inputs = {name: k for k, name in enumerate(self.kernel.inputs)}
        params = {name: k for k, name in enumerate(self.params)}
        for r, signals in enumerate(runs):
            for k, name in enumerate(names):
                if name not in inputs and name not in params:
                    raise fail(f"`{name}` is neither an input nor a parameter of `{self.name}`",
                                "drive an input or a parameter by its name")
                times = np.ascontiguousarray(signals[name].times, dtype=float)
                values = np.ascontiguousarray(signals[name].values, dtype=float)
                keep += [times, values]
                entry = tables[r * len(names) + k]
                entry.is_input = int(name in inputs)
                entry.index = inputs[name] if name in inputs else params[name]
                entry.count = len(times)
                entry.times = times.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
                entry.values = values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        return tables, len(names), keep

    def run(self, t_end: float, dt: float, method: str, signals: dict[str, Signal], every: int = 1,
            rtol: float = RTOL, atol: float = ATOL, initial: np.ndarray | None = None) -> Trajectory:
        """One run at the default parameters, from `initial` (z at t = 0) or the model's initial state; a
        progress bar on a terminal (called back about 200 times)."""
        progress = Progress()
        data = self.run_batch(t_end, dt, method, [self.defaults()], [signals], every,
                              progress=progress if progress.enabled else None, rtol=rtol, atol=atol,
                              initial=None if initial is None else [initial])
        return Trajectory(self.columns, data[0], "c", method, t_end, dt, self.units)

    def _method_flags(self, method: str, books: bool) -> int:
        return METHODS[scheme_for(self.kernel.nonlinear, method)].c_code | (0 if books else _NO_BOOKS)

    def run_batch(self, t_end: float, dt: float, method: str, params, signals: list[dict[str, Signal]] | None = None,
                  every: int = 1, inputs=None, progress=None, rtol: float = RTOL, atol: float = ATOL,
                  books: bool = True, initial=None) -> np.ndarray:
        """(runs, rows, columns): one run per row of `params` (runs, N_PARAMS), the loop in C; each from the row
        of `initial` (runs, N_Z), or one for them all, where given.

        `books=False` keeps no energy books (W_in, W_diss are NaN), sparing a power evaluation per step.
        """
        runs, rows, arguments = self._arguments(t_end, dt, method, params, signals, every, inputs, rtol, atol, books,
                                                initial)
        out = np.empty((runs, rows, len(self.columns)))
        double_p = ctypes.POINTER(ctypes.c_double)
        self._call(self._batch, arguments, (out.ctypes.data_as(double_p),), method, dt, progress)
        return out

    def run_metrics(self, t_end: float, dt: float, method: str, params, kinds: list[int], columns: list[int],
                    signals: list[dict[str, Signal]] | None = None, every: int = 1, inputs=None, progress=None,
                    rtol: float = RTOL, atol: float = ATOL) -> np.ndarray:
        """(runs, metrics): each run's metric m, of kind `kinds[m]` (a `METRIC_KINDS` index: final, max, min,
        mean, ptp) over the column `columns[m]` of the rows `run_batch` would return, taken in C while the
        run streams: a long run keeps no rows (memory by the metrics, not by the steps)."""
        runs, _, arguments = self._arguments(t_end, dt, method, params, signals, every, inputs, rtol, atol, True)
        if len(kinds) != len(columns):
            raise fail(f"{len(kinds)} metric kinds but {len(columns)} columns", "give a column for each kind")
        kind_array = np.ascontiguousarray(kinds, dtype=np.intc)
        column_array = np.ascontiguousarray(columns, dtype=np.intc)
        out = np.empty((runs, len(kinds)))
        int_p, double_p = ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_double)
        self._call(self._metrics, arguments, (len(kinds), kind_array.ctypes.data_as(int_p),
                                              column_array.ctypes.data_as(int_p), out.ctypes.data_as(double_p)),
                   method, dt, progress)
        return out

    def _arguments(self, t_end, dt, method, params, signals, every, inputs, rtol, atol, books,
                   initial=None) -> tuple:
        """The runs, their rows, and the C arguments both entry points share (checked), with the arrays they
        point into kept alive."""
        if method not in METHODS:
            raise PogError([Diagnostic("P502", f"unknown method `{method}`", None,
                                       hints=("use " + ", ".join(METHODS),))])
        if method == "adaptive" and not (SMALLEST_RTOL <= rtol < np.inf and 0 < atol < np.inf):
            raise PogError([Diagnostic("P502", f"the adaptive method needs rtol of at least {SMALLEST_RTOL:.2g} and a "
                                       f"positive atol, not rtol={rtol:g}, atol={atol:g}", None,
                                       hints=("a relative tolerance below 100 times the machine epsilon cannot be "
                                              "met in double precision",))])
        if method in ("midpoint", "gradient") and self.n_z > DENSE_MOST:
            raise too_large_for_dense(f"the {method} method of the C simulator solves a dense system", self.n_z,
                                      "use --method rk4 or adaptive, or --target python, whose midpoint method "
                                      "solves a linear model's system sparsely")
        p = np.ascontiguousarray(np.atleast_2d(np.asarray(params, dtype=float)))
        runs = p.shape[0]
        if p.shape[1] != self.n_params:
            raise fail(f"each parameter set needs {self.n_params} values, not {p.shape[1]}",
                        "give the parameters in the order of the model's declarations")
        u = self.default_inputs() if inputs is None else np.asarray(inputs, dtype=float)
        u = np.ascontiguousarray(np.broadcast_to(u, (runs, self.n_inputs)))
        signal_runs = list(signals) if signals is not None else [{}]
        if len(signal_runs) == 1:
            signal_runs *= runs
        if len(signal_runs) != runs:
            raise fail(f"{runs} parameter sets but {len(signal_runs)} sets of signals",
                        "give one set of signals for every run, or one for them all")
        tables, n_signals, keep = self._signal_tables(signal_runs)
        rows = self._rows(t_end, dt, every)
        if rows <= 0:
            raise fail(f"t_end = {t_end} must be a positive whole number of steps dt = {dt}",
                        "choose --t-end as a multiple of --dt")
        double_p = ctypes.POINTER(ctypes.c_double)
        z0 = None if initial is None else self._initial_states(initial, runs)
        arguments = (runs, p.ctypes.data_as(double_p), u.ctypes.data_as(double_p),
                     None if z0 is None else z0.ctypes.data_as(double_p), tables, n_signals, t_end, dt,
                     self._method_flags(method, books), every, rtol, atol)
        return runs, rows, (arguments, (p, u, z0, keep))

    def _initial_states(self, initial, runs: int) -> np.ndarray:
        z0 = np.asarray(initial, dtype=float)
        if z0.shape[-1:] != (self.n_z,) or not np.isfinite(z0).all():
            raise fail(f"an initial state of `{self.name}` is {self.n_z} finite values, one per state (z)",
                        "give the values in the order of the model's states")
        return np.ascontiguousarray(np.broadcast_to(z0, (runs, self.n_z)))

    def _call(self, function, arguments: tuple, outputs: tuple, method: str, dt: float, progress) -> None:
        values, kept = arguments
        failed = ctypes.c_long(-1)
        message = ctypes.create_string_buffer(512)
        callback = _PROGRESS(progress) if progress is not None else _PROGRESS()
        try:
            status = on_a_stack_for(self.n_z, lambda: function(*values, *outputs, callback, ctypes.byref(failed),
                                                                message, len(message)))
        finally:
            del kept
            if progress is not None:
                progress.close()
        text = message.value.decode("utf-8", "replace")
        if status == 3:
            raise stopped(self.name, text, self.step_warning(method, dt))
        if status != 0:
            raise fail(f"the C simulator of `{self.name}` failed: {text}",
                        "try a smaller --dt or another --method")
