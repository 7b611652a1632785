"""Running a model: generate its simulator, build it (C) or import it (Python), run it.

Generated sources go to a cache directory keyed by their content, so a model
is compiled once and a changed model never runs a stale binary.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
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


def _materialise(files: Files, extra: str = "") -> Path:
    payloads = {name: text.encode("utf-8") if isinstance(text, str) else text for name, text in files.items()}
    digest = hashlib.sha256()
    for name in sorted(payloads):
        digest.update(name.encode() + b"\0" + payloads[name] + b"\0")
    digest.update(extra.encode())
    directory = cache_dir() / digest.hexdigest()[:24]
    if not directory.is_dir():
        staging = Path(tempfile.mkdtemp(prefix="staging-", dir=str(_ensure(cache_dir()))))
        for name, payload in payloads.items():
            (staging / name).write_bytes(payload)
        try:
            staging.rename(directory)
        except OSError:  # built concurrently by another run
            shutil.rmtree(staging, ignore_errors=True)
    return directory


def _ensure(path: Path) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    return path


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


def simulate_python(model: Model, t_end: float, dt: float, method: str, signals: dict[str, Signal],
                    every: int = 1) -> Trajectory:
    files = render(model, "python")
    directory = _materialise(files)
    (name,) = files
    spec = importlib.util.spec_from_file_location(f"pogc_sim_{directory.name}", directory / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    converted = {key: module.Signal(s.times, s.values) for key, s in signals.items()}
    progress = _Progress()
    try:
        result = module.simulate(t_end, dt, method, signals=converted, every=every, progress=progress)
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
    if not executable.exists():
        command = [cc, *flags, "-o", str(executable) + ".tmp", f"{model.name}.c", f"{model.name}_main.c", "-lm"]
        built = subprocess.run(command, cwd=directory, capture_output=True, text=True)
        if built.returncode != 0:
            raise _fail(f"the C compiler rejected the generated simulator of `{model.name}`:\n{built.stderr}",
                        "this is a bug in pogc: please report it with the model")
        os.replace(str(executable) + ".tmp", executable)
    return executable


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
