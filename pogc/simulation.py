"""Running a model: generate its simulator, build it (C) or import it (Python), run it.

Generated sources go to a cache directory keyed by their content, so a model
is compiled once and a changed model never runs a stale binary.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import secrets
import shutil
import sys
import tempfile
import time
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import toolchain
from .language.diagnostics import Diagnostic, PogError
from .model import Model
from .resources import resource_dir
from .signals import Signal
from .targets import TARGETS, Files, render
from .targets.codegen import output_names

METHODS = ("rk4", "midpoint", "gradient", "adaptive")
NO_COMPILER = "install gcc or clang, set CC, or use --target python"
C_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror")


@dataclass(frozen=True)
class Trajectory:
    columns: tuple[str, ...]
    data: np.ndarray  # one row per output time
    target: str = ""  # what made it: the simulator, its method, end time and step
    method: str = ""
    t_end: float = float("nan")
    dt: float = float("nan")

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def to_csv(self, banner: str = "") -> str:
        lines = ([banner] if banner else []) + [",".join(self.columns)]
        lines.extend(",".join(repr(float(v)) for v in row) for row in self.data)
        return "\n".join(lines) + "\n"


def cache_dir() -> Path:
    root = os.environ.get("POGC_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "pogc")
    return Path(root)


def _fail(message: str, hint: str) -> PogError:
    return PogError([Diagnostic("P507", message, None, hints=(hint,))])


def _cache_error(root: Path, why: str) -> PogError:
    return PogError([Diagnostic("P505", f"cannot use the simulator cache `{root}`: {why}", None,
                                hints=("set POGC_CACHE_DIR to a directory of your own",))])


def _private_cache() -> Path:
    """The cache root, created private to the user; refused when others could write into it.

    pogc runs what it finds there (a compiled simulator), so a directory
    another user can write is never trusted.
    """
    root = cache_dir()
    try:
        root.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = root.stat()
    except OSError as error:
        raise _cache_error(root, error.strerror or str(error)) from None
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        raise _cache_error(root, "it belongs to another user")
    if info.st_mode & 0o022:
        raise _cache_error(root, "other users can write into it (`chmod go-w` it, or pick another)")
    return root


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _payload(text: str | bytes) -> bytes:
    return text.encode("utf-8") if isinstance(text, str) else text


def _kept(model: Model, key, make):
    """What `make()` gives, computed once per `Model` and kept in its memo (its simulators, their step limit)."""
    memo = model.memo
    if key not in memo:
        memo[key] = make()
    return memo[key]


def _materialise(files: Files, extra: str = "") -> Path:
    """A cache directory holding exactly these files, keyed by their content.

    An existing directory is used only if every file in it still has the
    bytes asked for; anything else (a half-written or altered entry) is rebuilt.
    """
    payloads = {name: _payload(text) for name, text in files.items()}
    digest = hashlib.sha256()
    for name in sorted(payloads):
        digest.update(name.encode() + b"\0" + payloads[name] + b"\0")
    digest.update(extra.encode())
    root = _private_cache()
    directory = root / digest.hexdigest()[:24]
    try:
        if directory.is_dir() and not _holds(directory, payloads):
            shutil.rmtree(directory)
        if not directory.is_dir():
            staging = Path(tempfile.mkdtemp(prefix="staging-", dir=str(root)))
            for name, payload in payloads.items():
                (staging / name).write_bytes(payload)
            try:
                staging.rename(directory)
            except OSError:  # built concurrently by another run
                shutil.rmtree(staging, ignore_errors=True)
    except OSError as error:
        raise _cache_error(root, error.strerror or str(error)) from None
    if not _holds(directory, payloads):
        raise _cache_error(root, f"`{directory.name}` does not hold the files just written to it")
    return directory


def _holds(directory: Path, payloads: dict[str, bytes]) -> bool:
    try:
        return all((directory / name).read_bytes() == payload for name, payload in payloads.items())
    except OSError:
        return False


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """A digest of pogc's own code, templates and grammar: what, with a model, decides the generated text."""
    package = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for folder, pattern in ((package, "*.py"), (resource_dir("templates"), "*"), (resource_dir("grammars"), "*")):
        for path in sorted(p for p in folder.rglob(pattern) if p.is_file() and "__pycache__" not in p.parts):
            digest.update(str(path.relative_to(folder)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


_INDEX_HEADER = "pogc cache index 1"


def _index_key(model: Model, target: str, extra: str) -> str:
    """Where a model's rendered files are recorded: its content key, the target and its options, pogc's
    code.  Empty when the model has no key (then the files are rendered to be found)."""
    if not model.key:
        return ""
    files = TARGETS[target].files
    parts = (model.key, target, f"{files.__module__}.{files.__qualname__}", extra, code_digest())
    return _digest("\0".join(parts).encode("utf-8", "surrogatepass"))


def _lookup(key: str) -> Path | None:
    """The cache directory the index names for this key, if every file it lists still has its recorded
    digest (anything else, a missing or altered entry, is a miss: the files are rendered again)."""
    root = _private_cache()
    try:
        with open(root / "index" / key, encoding="utf-8") as stream:
            lines = stream.read(1 << 16).splitlines()
    except (OSError, UnicodeDecodeError):
        return None
    if len(lines) < 3 or lines[0] != _INDEX_HEADER or not lines[1].isalnum():
        return None  # a record names its directory and at least one file with its digest
    directory = root / lines[1]
    for line in lines[2:]:
        recorded, _, name = line.partition("  ")
        if not name or "/" in name or name.startswith(".") or not _has_digest(directory / name, recorded):
            return None
    return directory


def _record(key: str, directory: Path, files: Files) -> None:
    """Index the cache directory just materialised under the model's key (a whole file put in place)."""
    index = _private_cache() / "index"
    lines = [_INDEX_HEADER, directory.name]
    for name, text in sorted(files.items()):
        lines.append(f"{_digest(_payload(text))}  {name}")
    scratch = index / f".{os.getpid()}-{secrets.token_hex(4)}.tmp"
    try:
        index.mkdir(mode=0o700, exist_ok=True)
        scratch.write_text("\n".join(lines) + "\n", encoding="utf-8")
        os.replace(scratch, index / key)
    except OSError:
        scratch.unlink(missing_ok=True)  # an index that cannot be written costs a rendering next time, no more


def rendered(model: Model, target: str, extra: str = "") -> Path:
    """The cache directory holding the files of `target` for this model.

    Found by the model's key, without rendering, when this pogc rendered them before on this machine (the
    files' digests are checked on every look-up); rendered, materialised and indexed otherwise.  `extra`
    names what else the directory's use depends on (the compiler and its flags).
    """
    key = _index_key(model, target, extra)
    if key:
        found = _lookup(key)
        if found is not None:
            return found
    files = render(model, target)
    directory = _materialise(files, extra)
    if key:
        _record(key, directory, files)
    return directory


def columns_of(model: Model, outputs: tuple[str, ...]) -> tuple[str, ...]:
    return ("t",) + model.states + model.kinematic_states + outputs + ("E", "P_diss", "P_in", "W_in", "W_diss")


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


def step_warning(model: Model, method: str, dt: float, target: str = "c") -> str | None:
    """A warning when a fixed RK4 step is above the stability limit of the model's fastest mode at its
    defaults (`rk4_step_limit`, on the simulator that will run)."""
    if method != "rk4":
        return None  # the implicit midpoint rule is stable at any step; the adaptive one picks its own
    limit = rk4_step_limit(model, target)
    if limit is None or dt <= limit:
        return None
    return (f"--dt {dt:g} is above the RK4 stability limit of about {limit:.3g} s for the fastest mode of "
            f"`{model.name}` (at its defaults): the run will likely blow up; use --dt {limit / 2:.2g} or "
            "--method midpoint")


# RK4's stability region reaches about 2.8 along both axes; 2.5 leaves a margin (as the report's modes do)
RK4_REACH = 2.5


def rk4_step_limit(model: Model, target: str = "c") -> float | None:
    """The largest stable RK4 step for the fastest mode at the defaults (with a margin), or None.

    Numeric, from the generated simulator the run will use: the eigenvalues of the Jacobian of its
    right-hand side over the energy states at the initial state (t = 0, parameters and inputs at their
    defaults, kinematic states held), by central differences.  The report's modes are the same quantity,
    derived symbolically; this costs 2n calls of the right-hand side and is kept with the model.
    """
    return _kept(model, ("rk4_step", target), lambda: _step_limit(model, target))


def _step_limit(model: Model, target: str) -> float | None:
    n = len(model.states)
    if n == 0:
        return None
    if target == "c":
        library = c_library(model)
        z0, rates = library.initial_state(), library.rates
    else:
        module = load_simulator(model)
        p, u = module.params(), module.inputs()
        z0 = np.asarray(module.initial_state(p), dtype=float).reshape(-1)
        rates = lambda z: np.asarray(module.rhs(0.0, z, u, p), dtype=float)  # noqa: E731
    with np.errstate(all="ignore"):
        jacobian = _central_differences(rates, z0, n)
        if jacobian is None:
            return None
        try:
            eigenvalues = np.linalg.eigvals(jacobian)
        except np.linalg.LinAlgError:
            return None
    largest = float(np.max(np.abs(eigenvalues)))
    return RK4_REACH / largest if np.isfinite(largest) and largest > 0 else None


def _central_differences(rates, z0: np.ndarray, n: int) -> np.ndarray | None:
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


def not_finite(model: Model, message: str, method: str, dt: float, target: str = "c") -> PogError:
    """P510: the simulator stopped at a value that is not finite; the message says when and where."""
    warning = step_warning(model, method, dt, target)
    hints = [warning] if warning else []
    hints.append("check the inputs and parameter signals, or try a smaller --dt or --method midpoint")
    return PogError([Diagnostic("P510", f"the simulation of `{model.name}` stopped: {message}", None,
                                hints=tuple(hints))])


def load_simulator(model: Model):
    """The generated Python simulator as a module, kept with the model (one per `Model`).

    Its text comes from the simulator cache (`rendered`: by the model's key, checked against the digest
    recorded when pogc wrote it), so a model is rendered once on a machine.
    """
    return _kept(model, "python", lambda: _cached_module(model))


def _cached_module(model: Model):
    """Executed from the text of the cache directory `rendered` found or wrote."""
    directory = rendered(model, "python", "python")
    name = f"{model.name}_sim.py"
    try:
        source = (directory / name).read_bytes()
    except OSError as error:
        raise _cache_error(directory, error.strerror or str(error)) from None
    module_name = f"pogc_sim_{model.name}_{_digest(source)[:16]}"
    module = types.ModuleType(module_name)
    module.__file__ = f"<pogc: {name}>"
    sys.modules[module_name] = module  # dataclasses and pickling look their module up by name
    try:
        # pogc's own output, in which model text is only ever escaped data (see pogc.targets)
        exec(compile(source, module.__file__, "exec"), module.__dict__)
    finally:
        sys.modules.pop(module_name, None)
    return module


def simulate_python(model: Model, t_end: float, dt: float, method: str, signals: dict[str, Signal],
                    every: int = 1) -> Trajectory:
    module = load_simulator(model)
    converted = {key: module.Signal(s.times, s.values) for key, s in signals.items()}
    progress = Progress()
    try:
        result = _python_run(model, module, t_end, dt, method, converted, every, None, progress)
    finally:
        progress.close()
    return Trajectory(columns_of(model, module.OUTPUTS), _python_rows(result, None), "python", method, t_end, dt)


def compiler() -> str:
    return toolchain.compiler(NO_COMPILER)


def build_c(model: Model, flags: tuple[str, ...] = C_FLAGS) -> Path:
    """Compile the C simulator and its driver; returns the executable (cached by source)."""
    return _build(model, f"{model.name}_sim", ("-o",), (f"{model.name}_main.c",), flags)


def build_library(model: Model, flags: tuple[str, ...] = C_FLAGS) -> Path:
    """Compile the C simulator and its runs into a shared library for ctypes (cached by source)."""
    return _build(model, f"lib{model.name}.so", ("-shared", "-fPIC", "-o"), (), flags)


def _build(model: Model, product: str, output: tuple[str, ...], extra: tuple[str, ...],
           flags: tuple[str, ...]) -> Path:
    cc = compiler()
    directory = rendered(model, "c", " ".join((cc,) + flags))
    target = directory / product
    recorded = directory / f"{product}.sha256"
    if not _verified(target, recorded):
        # names of this process's own: two runs building the same entry at once (a sweep's workers, parallel
        # tests) must not write into one file, and each puts a whole file in place
        scratch = f".{os.getpid()}-{secrets.token_hex(4)}.tmp"
        built, digest = Path(str(target) + scratch), Path(str(recorded) + scratch)
        sources = [f"{model.name}.c", f"{model.name}_run.c", *extra]
        command = [cc, *flags, *output, str(built), *sources, "-lm"]
        try:
            toolchain.build(command, directory, f"the generated simulator of `{model.name}`", NO_COMPILER)
            digest.write_text(_digest(built.read_bytes()) + "\n", encoding="ascii")
            os.replace(built, target)
            os.replace(digest, recorded)
        except OSError as error:
            raise _cache_error(directory, error.strerror or str(error)) from None
        finally:
            for leftover in (built, digest):
                leftover.unlink(missing_ok=True)
    return target


def _has_digest(path: Path, digest: str) -> bool:
    try:
        return _digest(path.read_bytes()) == digest
    except OSError:
        return False


def _verified(executable: Path, recorded: Path) -> bool:
    """Whether the cached executable is the one pogc built (its hash was recorded at build time)."""
    try:
        return _has_digest(executable, recorded.read_text(encoding="ascii").strip())
    except (OSError, UnicodeDecodeError):
        return False


def c_library(model: Model) -> CLibrary:
    """The model's C simulator as a loaded library, kept with the model (one per `Model`)."""
    return _kept(model, "c", lambda: CLibrary(model))


def simulate_c(model: Model, t_end: float, dt: float, method: str, signals: dict[str, Signal],
               every: int = 1) -> Trajectory:
    """One run of the C simulator, called in this process through ctypes (no CSV in between)."""
    library = c_library(model)
    progress = Progress()  # called back from C about 200 times a run: only where a bar is drawn
    data = library.run_batch(t_end, dt, method, [library.defaults()], [signals], every,
                             progress=progress if progress.enabled else None)
    return Trajectory(library.columns, data[0], "c", method, t_end, dt)


@dataclass(frozen=True)
class Batch:
    """Many runs of one model on the same time grid: data[run, row, column]."""

    columns: tuple[str, ...]
    data: np.ndarray
    target: str = ""
    method: str = ""
    t_end: float = float("nan")
    dt: float = float("nan")

    def __len__(self) -> int:
        return self.data.shape[0]

    def run(self, k: int) -> Trajectory:
        return Trajectory(self.columns, self.data[k], self.target, self.method, self.t_end, self.dt)

    def column(self, name: str) -> np.ndarray:
        """One column of every run: (runs, rows)."""
        return self.data[:, :, self.columns.index(name)]


class _Signal(ctypes.Structure):
    _fields_ = [("is_input", ctypes.c_int), ("index", ctypes.c_int), ("count", ctypes.c_long),
                ("times", ctypes.POINTER(ctypes.c_double)), ("values", ctypes.POINTER(ctypes.c_double))]


_PROGRESS = ctypes.CFUNCTYPE(None, ctypes.c_long, ctypes.c_long)
_C_METHODS = {"rk4": 0, "midpoint": 1, "adaptive": 2, "gradient": 3}
_NO_BOOKS = 16  # NAME_NO_BOOKS
RTOL, ATOL = 1e-8, 1e-10  # the adaptive method's defaults, in both simulators


class CLibrary:
    """The generated C simulator of a model as a shared library, called with numpy arrays."""

    def __init__(self, model: Model):
        self.model = model
        self.path = build_library(model)
        self.lib = ctypes.CDLL(str(self.path))
        prefix = model.name
        self._rows = getattr(self.lib, f"{prefix}_rows")
        self._rows.restype = ctypes.c_long
        self._rows.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_long]
        self._batch = getattr(self.lib, f"{prefix}_run_batch")
        self._batch.restype = ctypes.c_int
        double_p = ctypes.POINTER(ctypes.c_double)
        self._batch.argtypes = [ctypes.c_long, double_p, double_p, ctypes.POINTER(_Signal), ctypes.c_int,
                                ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_long, ctypes.c_double,
                                ctypes.c_double, double_p, _PROGRESS, ctypes.POINTER(ctypes.c_long), ctypes.c_char_p,
                                ctypes.c_int]
        self.n_params = len(model.param_records)
        self.n_inputs = len(model.inputs)
        self.n_z = len(model.z)
        self.params = tuple(p.name for p in model.param_records)
        self.columns = columns_of(model, output_names(model))

    def defaults(self) -> np.ndarray:
        """The default parameter vector, in the order of the model's parameters."""
        return np.array(self._default_buffer("params", self.n_params)[:self.n_params], dtype=float)

    def _default_buffer(self, what: str, size: int) -> ctypes.Array:
        """The model's default parameters (`params`, as its struct of doubles) or inputs, as C fills them."""
        buffer = (ctypes.c_double * max(1, size))()
        getattr(self.lib, f"{self.model.name}_default_{what}")(buffer)
        return buffer

    def initial_state(self) -> np.ndarray:
        """z at t = 0 for the default parameters."""
        z = (ctypes.c_double * max(1, self.n_z))()
        getattr(self.lib, f"{self.model.name}_initial_state")(self._default_buffer("params", self.n_params), z)
        return np.array(z[:self.n_z], dtype=float)

    def rates(self, z: np.ndarray) -> np.ndarray:
        """z' at t = 0, for the default parameters and inputs."""
        params = self._default_buffer("params", self.n_params)
        u = self._default_buffer("inputs", self.n_inputs)
        state = (ctypes.c_double * max(1, self.n_z))(*np.asarray(z, dtype=float))
        dz = (ctypes.c_double * max(1, self.n_z))()
        getattr(self.lib, f"{self.model.name}_rhs")(ctypes.c_double(0.0), state, u, params, dz)
        return np.array(dz[:self.n_z], dtype=float)

    def default_inputs(self) -> np.ndarray:
        return np.array(self._default_buffer("inputs", self.n_inputs)[:self.n_inputs], dtype=float)

    def _signal_tables(self, runs: list[dict[str, Signal]]) -> tuple[ctypes.Array, int, list]:
        names = sorted(runs[0]) if runs else []
        if any(sorted(signals) != names for signals in runs):
            raise _fail("every run of a batch needs signals for the same names", "give each run the same keys")
        keep: list = []
        tables = (_Signal * max(1, len(runs) * len(names)))()
        inputs = {name: k for k, name in enumerate(self.model.inputs)}
        params = {name: k for k, name in enumerate(self.params)}
        for r, signals in enumerate(runs):
            for k, name in enumerate(names):
                if name not in inputs and name not in params:
                    raise _fail(f"`{name}` is neither an input nor a parameter of `{self.model.name}`",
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

    def run_batch(self, t_end: float, dt: float, method: str, params, signals: list[dict[str, Signal]] | None = None,
                  every: int = 1, inputs=None, progress=None, rtol: float = RTOL, atol: float = ATOL,
                  books: bool = True) -> np.ndarray:
        """(runs, rows, columns): one run per row of `params` (runs, N_PARAMS), the loop in C.

        `books=False` keeps no energy books (W_in, W_diss are NaN), sparing a power evaluation per step.
        """
        if method not in _C_METHODS:
            raise PogError([Diagnostic("P502", f"unknown method `{method}`", None,
                                       hints=("use rk4, midpoint or adaptive",))])
        p = np.ascontiguousarray(np.atleast_2d(np.asarray(params, dtype=float)))
        runs = p.shape[0]
        if p.shape[1] != self.n_params:
            raise _fail(f"each parameter set needs {self.n_params} values, not {p.shape[1]}",
                        "give the parameters in the order of the model's declarations")
        u = self.default_inputs() if inputs is None else np.asarray(inputs, dtype=float)
        u = np.ascontiguousarray(np.broadcast_to(u, (runs, self.n_inputs)))
        signal_runs = list(signals) if signals is not None else [{}]
        if len(signal_runs) == 1:
            signal_runs *= runs
        if len(signal_runs) != runs:
            raise _fail(f"{runs} parameter sets but {len(signal_runs)} sets of signals",
                        "give one set of signals for every run, or one for them all")
        tables, n_signals, keep = self._signal_tables(signal_runs)
        rows = self._rows(t_end, dt, every)
        if rows <= 0:
            raise _fail(f"t_end = {t_end} must be a positive whole number of steps dt = {dt}",
                        "choose --t-end as a multiple of --dt")
        out = np.empty((runs, rows, len(self.columns)))
        failed = ctypes.c_long(-1)
        message = ctypes.create_string_buffer(512)
        double_p = ctypes.POINTER(ctypes.c_double)
        callback = _PROGRESS(progress) if progress is not None else _PROGRESS()
        try:
            status = self._batch(runs, p.ctypes.data_as(double_p), u.ctypes.data_as(double_p), tables, n_signals,
                                 t_end, dt, _C_METHODS[scheme(self.model, method)] | (0 if books else _NO_BOOKS),
                                 every, rtol, atol,
                                 out.ctypes.data_as(double_p), callback, ctypes.byref(failed), message, len(message))
        finally:
            del keep
            if progress is not None:
                progress.close()
        text = message.value.decode("utf-8", "replace")
        if status == 3:
            raise not_finite(self.model, text, method, dt)
        if status != 0:
            raise _fail(f"the C simulator of `{self.model.name}` failed: {text}",
                        "try a smaller --dt or another --method")
        return out


def simulate_batch(model: Model, target: str, t_end: float, dt: float, method: str = "rk4",
                   params=None, signals: list[dict[str, Signal]] | None = None, every: int = 1) -> Batch:
    """Many runs: `params` a list of {name: value} (over the defaults) or an array (runs, N_PARAMS).

    `signals` is one mapping for all runs or one per run (with the same names).
    With `target="c"` the loop over the runs is in C; with `"python"` the
    runs without signals are one vectorised call.
    """
    names, defaults = _parameter_defaults(model)
    matrix = _parameter_sets(params, names, defaults)
    signal_runs = list(signals or [{}])
    if matrix.shape[0] == 1 and len(signal_runs) > 1:  # one parameter set under several signals
        matrix = np.repeat(matrix, len(signal_runs), axis=0)
    if len(signal_runs) not in (1, matrix.shape[0]):
        raise _fail(f"{matrix.shape[0]} parameter sets but {len(signal_runs)} sets of signals",
                    "give one set of signals for every run, or one for them all")
    if target == "c":
        library = c_library(model)
        data = library.run_batch(t_end, dt, method, matrix, signal_runs, every)
        return Batch(library.columns, data, "c", method, t_end, dt)
    if target != "python":
        raise _fail(f"there is no simulator for target `{target}`", "use python or c")
    module = load_simulator(model)
    columns = columns_of(model, module.OUTPUTS)
    if len(signal_runs) == 1:
        converted = {key: module.Signal(s.times, s.values) for key, s in signal_runs[0].items()}
        result = _python_run(model, module, t_end, dt, method, converted, every, matrix.T)
        data = np.stack([_python_rows(result, k) for k in range(matrix.shape[0])])
    else:
        data = np.stack([_python_rows(_python_run(model, module, t_end, dt, method,
                                                  {key: module.Signal(s.times, s.values) for key, s in run.items()},
                                                  every, row), None) for row, run in zip(matrix, signal_runs)])
    return Batch(columns, data, "python", method, t_end, dt)


def _parameter_defaults(model: Model) -> tuple[tuple[str, ...], np.ndarray]:
    """The parameters' names and defaults as doubles, kept with the model (a batch call asks each time)."""
    names, defaults = _kept(model, "parameter defaults", lambda: (
        tuple(p.name for p in model.param_records),
        np.array([float(p.default) for p in model.param_records], dtype=float)))
    return names, defaults.copy()


def _parameter_sets(params, names: tuple[str, ...], defaults: np.ndarray) -> np.ndarray:
    if params is None:
        return defaults[None, :]
    if isinstance(params, np.ndarray) or (params and not isinstance(params[0], dict)):
        return np.atleast_2d(np.asarray(params, dtype=float))
    rows = []
    for overrides in params:
        unknown = sorted(set(overrides) - set(names))
        if unknown:
            raise _fail(f"unknown parameter `{unknown[0]}`", "set a parameter the model declares")
        rows.append([float(overrides.get(name, value)) for name, value in zip(names, defaults)])
    return np.array(rows, dtype=float)


def scheme(model: Model, method: str) -> str:
    """The method the generated simulator runs: for quadratic energies (a linear model) the discrete
    gradient is the midpoint rule itself, which the linear simulators implement directly."""
    return "midpoint" if method == "gradient" and not model.is_nonlinear_model else method


def _python_run(model: Model, module, t_end: float, dt: float, method: str, signals: dict, every: int, p,
                progress=None):
    try:
        return module.simulate(t_end, dt, scheme(model, method), p=p, signals=signals, every=every,
                               progress=progress)
    except module.NotFinite as error:
        raise not_finite(model, str(error), method, dt, "python") from None
    except (ValueError, RuntimeError, ArithmeticError, np.linalg.LinAlgError) as error:
        raise _fail(f"the simulation of `{model.name}` failed: {error}",
                    "try a smaller --dt or another --method") from None


def _python_rows(result: dict, k: int | None) -> np.ndarray:
    """The columns of run k of a batched result (or of a single run), as rows."""
    def part(array):
        array = np.asarray(array)
        return array if k is None else array[..., k]
    rows = len(result["t"])
    pieces = [result["t"], part(result["z"]), part(result["outputs"]), part(result["E"]), part(result["P_diss"]),
              part(result["P_in"]), part(result["W_in"]), part(result["W_diss"])]
    return np.column_stack([np.reshape(piece, (rows, -1)) for piece in pieces])


def simulate(model: Model, target: str, t_end: float, dt: float, method: str = "rk4",
             signals: dict[str, Signal] | None = None, every: int = 1) -> Trajectory:
    run = {"python": simulate_python, "c": simulate_c}[target]
    return run(model, t_end, dt, method, dict(signals or {}), every)
