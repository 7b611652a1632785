"""Running a model: generate its simulator, build it (C) or import it (Python), run it.

Generated sources go to a cache directory keyed by their content, so a model
is compiled once and a changed model never runs a stale binary.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
import sys
import tempfile
import types
from pathlib import Path

import numpy as np

from pogc.compiler.model import Model
from pogc.ground import cache, toolchain
from pogc.ground.diagnostics import PogError
from pogc.ground.methods import scheme_for
from pogc.running import runtime
from pogc.running.runtime import (  # what a run gives back, re-exported: pogc.running.simulation is where users look
    ATOL,
    BOOKS,
    RTOL,
    Batch,
    Kernel,
    Library,
    Progress,
    Trajectory,
    fail,
    jacobian_step_limit,
    rk4_warning,
    stopped,
)
from pogc.running.signals import Signal
from pogc.targets import TARGETS, Files, render
from pogc.targets.chunks import unit_sources
from pogc.targets.codegen import column_units, output_names

NO_COMPILER = "install gcc or clang, set CC, or use --target python"
C_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror")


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
    payloads = {name: cache.payload(text) for name, text in files.items()}
    digest = hashlib.sha256()
    for name in sorted(payloads):
        digest.update(name.encode() + b"\0" + payloads[name] + b"\0")
    digest.update(extra.encode())
    root = cache.private_cache()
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
        raise cache.cache_error(root, error.strerror or str(error)) from None
    if not _holds(directory, payloads):
        raise cache.cache_error(root, f"`{directory.name}` does not hold the files just written to it")
    return directory


def _holds(directory: Path, payloads: dict[str, bytes]) -> bool:
    try:
        return all((directory / name).read_bytes() == payload for name, payload in payloads.items())
    except OSError:
        return False


_INDEX_HEADER = "pogc cache index 1"


def _index_key(model: Model, target: str, extra: str) -> str:
    """Where a model's rendered files are recorded: its content key, the target and its options, pogc's
    code.  Empty when the model has no key (then the files are rendered to be found)."""
    if not model.key:
        return ""
    files = TARGETS[target].files
    parts = (model.key, target, f"{files.__module__}.{files.__qualname__}", extra, cache.code_digest())
    return cache.digest("\0".join(parts).encode("utf-8", "surrogatepass"))


def _lookup(key: str) -> Path | None:
    """The cache directory the index names for this key, if every file it lists still has its recorded
    digest (anything else, a missing or altered entry, is a miss: the files are rendered again)."""
    root = cache.private_cache()
    text = cache.read_small(root / "index" / key, 1 << 16)
    if text is None:
        return None
    lines = text.splitlines()
    if len(lines) < 3 or lines[0] != _INDEX_HEADER or not lines[1].isalnum():
        return None  # a record names its directory and at least one file with its digest
    directory = root / lines[1]
    for line in lines[2:]:
        recorded, _, name = line.partition("  ")
        if not name or "/" in name or name.startswith(".") or not cache.has_digest(directory / name, recorded):
            return None
    return directory


def _record(key: str, directory: Path, files: Files) -> None:
    """Index the cache directory just materialised under the model's key (a whole file put in place)."""
    index = cache.private_cache() / "index"
    lines = [_INDEX_HEADER, directory.name]
    for name, text in sorted(files.items()):
        lines.append(f"{cache.digest(cache.payload(text))}  {name}")
    cache.put(index, key, "\n".join(lines) + "\n")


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


def columns_of(model: Model, outputs: tuple[str, ...] | None = None) -> tuple[str, ...]:
    """The columns of the model's trajectories: t, the states, the outputs (`output_names` unless given), the
    energy books."""
    outputs = output_names(model) if outputs is None else outputs
    return ("t",) + model.states + model.kinematic_states + outputs + BOOKS


def step_warning(model: Model, method: str, dt: float, target: str = "c") -> str | None:
    """A warning when a fixed RK4 step is above the stability limit of the model's fastest mode at its
    defaults (`rk4_step_limit`, on the simulator that will run)."""
    if method != "rk4":
        return None
    return rk4_warning(model.name, method, dt, rk4_step_limit(model, target), model.space.nonlinear is not None)


def rk4_step_limit(model: Model, target: str = "c") -> float | None:
    """The largest stable RK4 step for the fastest mode at the defaults (with a margin), or None.

    Numeric, from the generated simulator the run will use: the eigenvalues of the Jacobian of its
    right-hand side over the energy states at the initial state (t = 0, parameters and inputs at their
    defaults, kinematic states held), by central differences.  The report's modes are the same quantity,
    derived symbolically; this costs 2n calls of the right-hand side and is kept with the model.
    """
    return _kept(model, ("rk4_step", target), lambda: _step_limit(model, target))


def _step_limit(model: Model, target: str) -> float | None:
    if target == "c":
        return c_library(model).step_limit()
    module = load_simulator(model)
    p, u = module.params(), module.inputs()
    z0 = np.asarray(module.initial_state(p), dtype=float).reshape(-1)
    return jacobian_step_limit(lambda z: np.asarray(module.rhs(0.0, z, u, p), dtype=float), z0, len(model.states))


def not_finite(model: Model, message: str, method: str, dt: float, target: str = "c") -> PogError:
    """P510: the simulator stopped at a value that is not finite; the message says when and where."""
    return stopped(model.name, message, step_warning(model, method, dt, target))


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
        raise cache.cache_error(directory, error.strerror or str(error)) from None
    module_name = f"pogc_sim_{model.name}_{cache.digest(source)[:16]}"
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
                    every: int = 1, rtol: float = RTOL, atol: float = ATOL,
                    initial: np.ndarray | None = None) -> Trajectory:
    module = load_simulator(model)
    converted = {key: module.Signal(s.times, s.values) for key, s in signals.items()}
    progress = Progress()
    try:
        result = _python_run(model, module, t_end, dt, method, converted, every, None, progress, rtol, atol,
                             initial)
    finally:
        progress.close()
    return Trajectory(columns_of(model, module.OUTPUTS), _python_rows(result, None), "python", method, t_end, dt,
                      column_units(model))


def compiler() -> str:
    return toolchain.compiler(NO_COMPILER)


def build_c(model: Model, flags: tuple[str, ...] = C_FLAGS) -> Path:
    """Compile the C simulator and its driver; returns the executable (cached by source)."""
    return _build(model, f"{model.name}_sim", False, (f"{model.name}_main.c",), flags)


def build_library(model: Model, flags: tuple[str, ...] = C_FLAGS) -> Path:
    """Compile the C simulator and its runs into a shared library for ctypes (cached by source)."""
    return _build(model, f"lib{model.name}.so", True, (), flags)


def _build(model: Model, product: str, shared: bool, extra: tuple[str, ...], flags: tuple[str, ...]) -> Path:
    cc = compiler()
    directory = rendered(model, "c", " ".join((cc,) + flags))
    target = directory / product
    recorded = directory / f"{product}.sha256"
    if not cache.verified(target, recorded):
        # names of this process's own: two runs building the same entry at once (a sweep's workers, parallel
        # tests) must not write into one file, and each puts a whole file in place
        scratch = f".{os.getpid()}-{secrets.token_hex(4)}.tmp"
        built, digest = Path(str(target) + scratch), Path(str(recorded) + scratch)
        names = [path.name for path in directory.iterdir()]
        sources = [s for file in (f"{model.name}.c", f"{model.name}_run.c", *extra) for s in unit_sources(file, names)]
        try:
            toolchain.build_program(cc, flags, sources, built, shared, directory,
                                    f"the generated simulator of `{model.name}`", NO_COMPILER)
            digest.write_text(cache.digest(built.read_bytes()) + "\n", encoding="ascii")
            os.replace(built, target)
            os.replace(digest, recorded)
        except OSError as error:
            raise cache.cache_error(directory, error.strerror or str(error)) from None
        finally:
            for leftover in (built, digest):
                leftover.unlink(missing_ok=True)
    return target


class CLibrary(Library):
    """The model's C simulator as a loaded library (built, or found in the cache, first)."""

    def __init__(self, model: Model):
        self.model = model
        super().__init__(kernel_of(model))


def kernel_of(model: Model) -> Kernel:
    """The model's library and the facts of the model that running it needs (a run card keeps them)."""
    return Kernel(model.name, build_library(model), tuple(p.name for p in model.param_records), model.inputs,
                  len(model.states), len(model.z), columns_of(model), model.is_nonlinear_model, column_units(model))


def c_library(model: Model) -> CLibrary:
    """The model's C simulator as a loaded library, kept with the model (one per `Model`)."""
    return _kept(model, "c", lambda: CLibrary(model))


def simulate_c(model: Model, t_end: float, dt: float, method: str, signals: dict[str, Signal],
               every: int = 1, rtol: float = RTOL, atol: float = ATOL,
               initial: np.ndarray | None = None) -> Trajectory:
    """One run of the C simulator, called in this process through ctypes (no CSV in between)."""
    return c_library(model).run(t_end, dt, method, signals, every, rtol, atol, initial)


class PythonRunner:
    """The model's generated Python simulator, run as `runs.simulate_and_write` runs a simulator."""

    def __init__(self, model: Model) -> None:
        self.model = model
        self.name = model.name
        self.columns = columns_of(model, load_simulator(model).OUTPUTS)

    def step_warning(self, method: str, dt: float) -> str | None:
        return step_warning(self.model, method, dt, "python")

    def run(self, t_end: float, dt: float, method: str, signals: dict[str, Signal], every: int = 1,
            rtol: float = RTOL, atol: float = ATOL, initial: np.ndarray | None = None) -> Trajectory:
        return simulate_python(self.model, t_end, dt, method, signals, every, rtol, atol, initial)


def runner(model: Model, target: str) -> CLibrary | PythonRunner:
    """The model's simulator for `target` (`c` or `python`), ready to run."""
    return c_library(model) if target == "c" else PythonRunner(model)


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
        raise fail(f"{matrix.shape[0]} parameter sets but {len(signal_runs)} sets of signals",
                    "give one set of signals for every run, or one for them all")
    if target == "c":
        library = c_library(model)
        data = library.run_batch(t_end, dt, method, matrix, signal_runs, every)
        return Batch(library.columns, data, "c", method, t_end, dt, library.units)
    if target != "python":
        raise fail(f"there is no simulator for target `{target}`", "use python or c")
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
    return Batch(columns, data, "python", method, t_end, dt, column_units(model))


def parameter_matrix(model: Model, params) -> np.ndarray:
    """(runs, N_PARAMS): `params` as `simulate_batch` takes them (a list of {name: value} over the defaults,
    or an array), in the order of the model's parameters."""
    names, defaults = _parameter_defaults(model)
    return _parameter_sets(params, names, defaults)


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
            raise fail(f"unknown parameter `{unknown[0]}`", "set a parameter the model declares")
        rows.append([float(overrides.get(name, value)) for name, value in zip(names, defaults)])
    return np.array(rows, dtype=float)


def scheme(model: Model, method: str) -> str:
    return scheme_for(model.is_nonlinear_model, method)


def _python_run(model: Model, module, t_end: float, dt: float, method: str, signals: dict, every: int, p,
                progress=None, rtol: float = RTOL, atol: float = ATOL, initial: np.ndarray | None = None):
    n_z = len(model.z)
    if model.is_nonlinear_model and method in ("midpoint", "gradient") and n_z > runtime.DENSE_MOST:
        raise runtime.too_large_for_dense(f"the {method} method of a nonlinear model solves Newton's dense "
                                          "Jacobian", n_z, "use --method rk4 or adaptive")
    try:
        return module.simulate(t_end, dt, scheme(model, method), p=p, signals=signals, every=every,
                               progress=progress, rtol=rtol, atol=atol, z0=initial)
    except module.NotFinite as error:
        raise not_finite(model, str(error), method, dt, "python") from None
    except (ValueError, RuntimeError, ArithmeticError, np.linalg.LinAlgError) as error:
        raise fail(f"the simulation of `{model.name}` failed: {error}",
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
             signals: dict[str, Signal] | None = None, every: int = 1, rtol: float = RTOL,
             atol: float = ATOL, initial: np.ndarray | None = None) -> Trajectory:
    run = {"python": simulate_python, "c": simulate_c}[target]
    return run(model, t_end, dt, method, dict(signals or {}), every, rtol, atol, initial)
