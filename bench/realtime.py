"""The README's full-engine run as a user types it: simulated seconds per second of the whole process.

    pogc simulate models/engine_full.pog --target c --t-end 2 --dt 2e-5 --every 50 \\
        --input 'alpha=pwl(0:7, 0.3:7, 0.35:30, 1.0:30, 1.05:7)' --csv engine_full.csv

The cache is warmed first (one untimed run: the simulator rendered and compiled, as after a user's first
run), then the whole process is run N times; the median wall time gives the simulated seconds per second
(above 1: faster than real time).  The baseline of the same run is the kernel alone: the same simulation
through `CLibrary.run_batch` in this process, warm, which is what the process would cost with nothing
around it.  Then the phases of one run, timed in a fresh process through the public API, as shares of it:
imports, load (parse, compose, check, derive), simulator (the cache look-up: render and build when cold),
the RK4 step check, the run, the CSV.

    python bench/realtime.py              # 5 rounds
    python bench/realtime.py --rounds 9
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
POGC = [found] if (found := shutil.which("pogc")) else [sys.executable, "-m", "pogc"]
T_END, DT, EVERY = 2.0, 2e-5, 50
ALPHA = "alpha=pwl(0:7, 0.3:7, 0.35:30, 1.0:30, 1.05:7)"

PHASES = r"""
import json, sys, time
marks = [("start", time.perf_counter())]
import numpy
import pogc
from pogc import simulation
from pogc.signals import parse_assignments
from pathlib import Path
marks.append(("imports", time.perf_counter()))
model = pogc.load(sys.argv[1])
marks.append(("load", time.perf_counter()))
simulation.c_library(model)
marks.append(("simulator", time.perf_counter()))
simulation.step_warning(model, "rk4", float(sys.argv[3]), "c")
marks.append(("step check", time.perf_counter()))
signals = parse_assignments([sys.argv[5]], model.inputs + tuple(model.params), Path.cwd())
trajectory = pogc.simulate(model, "c", float(sys.argv[2]), float(sys.argv[3]), "rk4", signals, int(sys.argv[4]))
marks.append(("run", time.perf_counter()))
Path(sys.argv[6]).write_text(trajectory.to_csv(), encoding="utf-8")
marks.append(("csv", time.perf_counter()))
print(json.dumps([(name, t - marks[k][1]) for k, (name, t) in enumerate(marks[1:])]))
"""


def command(csv: Path) -> list[str]:
    return [*POGC, "simulate", str(ROOT / "models" / "engine_full.pog"), "--target", "c", "--t-end", f"{T_END:g}",
            "--dt", f"{DT:g}", "--every", str(EVERY), "--input", ALPHA, "--csv", str(csv)]


def whole_process(csv: Path) -> tuple[float, float]:
    """Wall and cpu seconds of one `pogc simulate` process."""
    before = os.times()
    start = time.perf_counter()
    subprocess.run(command(csv), check=True, stdout=subprocess.DEVNULL, cwd=ROOT)
    wall = time.perf_counter() - start
    after = os.times()
    return wall, (after.children_user - before.children_user) + (after.children_system - before.children_system)


def kernel_alone() -> float:
    """The same simulation through the kept C library, in this process: the best of five runs."""
    import pogc
    from pogc import simulation
    from pogc.signals import parse_assignments

    model = pogc.load(ROOT / "models" / "engine_full.pog")
    library = simulation.c_library(model)
    signals = parse_assignments([ALPHA], model.inputs + tuple(model.params), ROOT)
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        library.run_batch(T_END, DT, "rk4", [library.defaults()], [signals], EVERY)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=5)
    options = parser.parse_args()
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "pogc")], check=True)
    with tempfile.TemporaryDirectory() as scratch:
        csv = Path(scratch) / "engine_full.csv"
        print("warming the cache (one untimed run) ...", flush=True)
        whole_process(csv)
        runs = [whole_process(csv) for _ in range(options.rounds)]
        walls, cpus = [w for w, _ in runs], [c for _, c in runs]
        kernel = kernel_alone()
        phases = json.loads(subprocess.run(
            [sys.executable, "-c", PHASES, str(ROOT / "models" / "engine_full.pog"), f"{T_END!r}", f"{DT!r}",
             str(EVERY), ALPHA, str(csv)], check=True, capture_output=True, text=True, cwd=ROOT).stdout)
    wall = statistics.median(walls)
    print(f"README run, whole process, warm cache ({options.rounds} rounds): median {wall:.3f} s wall "
          f"(best {min(walls):.3f} s), median {statistics.median(cpus):.3f} cpu-s")
    print(f"  simulated seconds per second: {T_END / wall:.2f} (median), {T_END / min(walls):.2f} (best)")
    print(f"  the kernel alone (CLibrary.run_batch, warm, best of 5): {kernel:.3f} s = {T_END / kernel:.2f} "
          f"simulated s per s; the whole process is {wall / kernel:.1f}x it")
    total = sum(seconds for _, seconds in phases)
    print(f"phases of one run through the public API ({total:.3f} s):")
    for name, seconds in phases:
        print(f"  {name:<12} {seconds:7.3f} s  {100 * seconds / total:5.1f} %")


if __name__ == "__main__":
    main()
