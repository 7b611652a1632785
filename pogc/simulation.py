"""Running a model: generate its simulator, build it (C) or import it (Python), run it.

Generated sources go to a cache directory keyed by their content, so a model
is compiled once and a changed model never runs a stale binary.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .language.diagnostics import Diagnostic, PogError
from .model import Model
from .signals import Signal
from .targets import Files, render

METHODS = ("rk4", "midpoint", "adaptive")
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


def _materialise(files: Files, extra: str = "") -> Path:
    """A cache directory holding exactly these files, keyed by their content.

    An existing directory is used only if every file in it still has the
    bytes asked for; anything else (a half-written or altered entry) is rebuilt.
    """
    payloads = {name: text.encode("utf-8") if isinstance(text, str) else text for name, text in files.items()}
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


def columns_of(model: Model, outputs: tuple[str, ...]) -> tuple[str, ...]:
    return ("t",) + model.states + model.kinematic_states + outputs + ("E", "P_diss", "P_in", "W_in", "W_diss")


class _Progress:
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


def step_warning(model: Model, method: str, dt: float) -> str | None:
    """A warning when a fixed RK4 step is above the stability limit the report computes."""
    if method != "rk4":
        return None  # the implicit midpoint rule is stable at any step; the adaptive one picks its own
    from .report.analysis import rk4_step_limit

    try:
        limit = rk4_step_limit(model)
    except (ArithmeticError, ValueError, TypeError, np.linalg.LinAlgError):
        return None  # no numeric modes at the defaults: nothing to warn about
    if limit is None or dt <= limit:
        return None
    return (f"--dt {dt:g} is above the RK4 stability limit of about {limit:.3g} s for the fastest mode of "
            f"`{model.name}` (at its defaults): the run will likely blow up; use --dt {limit / 2:.2g} or "
            "--method midpoint")


def not_finite(model: Model, message: str, method: str, dt: float) -> PogError:
    """P510: the simulator stopped at a value that is not finite; the message says when and where."""
    warning = step_warning(model, method, dt)
    hints = [warning] if warning else []
    hints.append("check the inputs and parameter signals, or try a smaller --dt or --method midpoint")
    return PogError([Diagnostic("P510", f"the simulation of `{model.name}` stopped: {message}", None,
                                hints=tuple(hints))])


def load_simulator(model: Model):
    """The generated Python simulator as a module, executed from the text pogc just generated.

    Nothing is read back from disk, so no file can stand in for the
    generated code, and simulating writes no file.
    """
    files = render(model, "python")
    ((name, text),) = files.items()
    source = text.encode("utf-8") if isinstance(text, str) else text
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
    progress = _Progress()
    try:
        result = module.simulate(t_end, dt, method, signals=converted, every=every, progress=progress)
    except module.NotFinite as error:
        raise not_finite(model, str(error), method, dt) from None
    except (ValueError, RuntimeError, np.linalg.LinAlgError) as error:
        raise _fail(f"the simulation of `{model.name}` failed: {error}",
                    "try a smaller --dt or another --method") from None
    finally:
        progress.close()
    data = np.column_stack([result["t"], result["z"], result["outputs"], result["E"], result["P_diss"],
                            result["P_in"], result["W_in"], result["W_diss"]])
    return Trajectory(columns_of(model, module.OUTPUTS), data, "python", method, t_end, dt)


def compiler() -> str:
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return candidate
    raise _fail("no C compiler found", "install gcc or clang, set CC, or use --target python")


def build_c(model: Model, flags: tuple[str, ...] = C_FLAGS) -> Path:
    """Compile the C simulator and its driver; returns the executable (cached by source)."""
    cc = compiler()
    files = render(model, "c")
    directory = _materialise(files, " ".join((cc,) + flags))
    executable = directory / f"{model.name}_sim"
    recorded = directory / f"{model.name}_sim.sha256"
    if not _verified(executable, recorded):
        command = [cc, *flags, "-o", str(executable) + ".tmp", f"{model.name}.c", f"{model.name}_main.c", "-lm"]
        try:
            built = subprocess.run(command, cwd=directory, capture_output=True, text=True)
        except OSError as error:
            raise _fail(f"cannot run the C compiler `{cc}`: {error.strerror or error}",
                        "install gcc or clang, set CC, or use --target python") from None
        if built.returncode != 0:
            raise _fail(f"the C compiler rejected the generated simulator of `{model.name}`:\n{built.stderr}",
                        "this is a bug in pogc: please report it with the model")
        try:
            binary = Path(str(executable) + ".tmp").read_bytes()
            os.replace(str(executable) + ".tmp", executable)
            recorded.write_text(_digest(binary) + "\n", encoding="ascii")
        except OSError as error:
            raise _cache_error(directory, error.strerror or str(error)) from None
    return executable


def _verified(executable: Path, recorded: Path) -> bool:
    """Whether the cached executable is the one pogc built (its hash was recorded at build time)."""
    try:
        return _digest(executable.read_bytes()) == recorded.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        return False


def simulate_c(model: Model, t_end: float, dt: float, method: str, signals: dict[str, Signal],
               every: int = 1) -> Trajectory:
    if method == "adaptive":
        raise PogError([Diagnostic("P502", "`--method adaptive` is available for `--target python` only", None,
                                   hints=("use --method rk4 or midpoint with the C target",))])
    executable = build_c(model)
    with tempfile.TemporaryDirectory(prefix="pogc-run-") as scratch:
        args = [str(executable), "--t-end", repr(t_end), "--dt", repr(dt), "--method", method,
                "--every", str(every), "--csv", os.path.join(scratch, "out.csv"), "--progress", "1"]
        for name, signal in signals.items():
            path = os.path.join(scratch, f"{name}.csv")
            with open(path, "w", encoding="utf-8") as stream:
                stream.writelines(f"{t!r},{v!r}\n" for t, v in zip(signal.times, signal.values))
            args += ["--signal", f"{name}={path}"]
        progress = _Progress()
        process = subprocess.Popen(args, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        messages = []
        for line in process.stderr:
            if line.startswith("progress "):
                done, total = (int(v) for v in line.split()[1:3])
                progress(done, total)
            else:
                messages.append(line)
        process.wait()
        progress.close()
        if process.returncode != 0:
            reasons = [m[len("not finite: "):].strip() for m in messages if m.startswith("not finite: ")]
            if reasons:
                raise not_finite(model, reasons[0], method, dt)
            raise _fail(f"the C simulator of `{model.name}` failed: {''.join(messages).strip()}",
                        "try a smaller --dt or another --method")
        with open(os.path.join(scratch, "out.csv"), encoding="utf-8") as stream:
            header = stream.readline().strip().split(",")
        data = np.loadtxt(os.path.join(scratch, "out.csv"), delimiter=",", skiprows=1, ndmin=2)
    return Trajectory(tuple(header), data, "c", method, t_end, dt)


def simulate(model: Model, target: str, t_end: float, dt: float, method: str = "rk4",
             signals: dict[str, Signal] | None = None, every: int = 1) -> Trajectory:
    run = {"python": simulate_python, "c": simulate_c}[target]
    return run(model, t_end, dt, method, dict(signals or {}), every)
