"""The README's full-engine run as a user types it: simulated seconds per second of the whole process.

    pogc simulate models/engine_full.pog --target c --t-end 2 --dt 2e-5 --every 50 \\
        --input 'alpha=pwl(0:7, 0.3:7, 0.35:30, 1.0:30, 1.05:7)' --csv engine_full.csv

In a cache of its own, warmed first (one untimed run: the simulator rendered and compiled and the run card
kept, as after a user's first run), the whole process is run N times; the median wall time gives the
simulated seconds per second (above 1: faster than real time).  These runs start warm (pogc.front.launch: the run
card's library, no compiler imported).  The same N rounds with the run cards removed first are the process
as it was before the warm start: the model compiled in the process, the simulator found in the cache.  The
baseline of the same run is the kernel alone: the same simulation through `Library.run_batch` in this
process, which is what the process would cost with nothing around it.  Then the phases of one warm start,
timed in a fresh process, as shares of it: imports, the run card (its files' digests checked), the library
loaded, the signals, the RK4 step check, the run, the CSV.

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
from pathlib import Path
from pogc.running import runcard
from pogc.front.commands.options import simulate_parser
from pogc.running.runtime import Library
from pogc.running.signals import parse_assignments
marks.append(("imports", time.perf_counter()))
args = simulate_parser().parse_args(sys.argv[1:])
kernel, names = runcard.find(args)
marks.append(("run card", time.perf_counter()))
library = Library(kernel)
marks.append(("library", time.perf_counter()))
signals = parse_assignments(args.input, names, Path.cwd())
marks.append(("signals", time.perf_counter()))
library.step_warning(args.method, args.dt)
marks.append(("step check", time.perf_counter()))
trajectory = library.run(args.t_end, args.dt, args.method, signals, args.every)
marks.append(("run", time.perf_counter()))
Path(args.csv).write_text(trajectory.to_csv(), encoding="utf-8")
marks.append(("csv", time.perf_counter()))
print(json.dumps([(name, t - marks[k][1]) for k, (name, t) in enumerate(marks[1:])]))
"""


def arguments(csv: Path) -> list[str]:
    return ["simulate", str(ROOT / "models" / "engine_full.pog"), "--target", "c", "--t-end", f"{T_END:g}",
            "--dt", f"{DT:g}", "--every", str(EVERY), "--input", ALPHA, "--csv", str(csv)]


def whole_process(csv: Path, cache: Path, cold: bool = False) -> tuple[float, float]:
    """Wall and cpu seconds of one `pogc simulate` process (`cold`: its run card removed first)."""
    if cold:
        shutil.rmtree(cache / "cards", ignore_errors=True)
    before = os.times()
    start = time.perf_counter()
    subprocess.run([*POGC, *arguments(csv)], check=True, stdout=subprocess.DEVNULL, cwd=ROOT,
                   env={**os.environ, "POGC_CACHE_DIR": str(cache)})
    wall = time.perf_counter() - start
    after = os.times()
    return wall, (after.children_user - before.children_user) + (after.children_system - before.children_system)


def kernel_alone() -> float:
    """The same simulation through the kept C library, in this process (the bench's cache): the best of five
    runs."""
    import pogc
    from pogc.running import simulation
    from pogc.running.signals import parse_assignments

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
        csv, cache = Path(scratch) / "engine_full.csv", Path(scratch) / "cache"
        print("warming the cache (one untimed run: render, build, run card) ...", flush=True)
        whole_process(csv, cache)
        runs, colds = [], []
        for _ in range(options.rounds):  # interleaved: a load on the machine falls on both alike
            runs.append(whole_process(csv, cache))
            colds.append(whole_process(csv, cache, cold=True))
        os.environ["POGC_CACHE_DIR"] = str(cache)
        kernel = kernel_alone()
        phases = json.loads(subprocess.run(
            [sys.executable, "-c", PHASES, *arguments(csv)], check=True, capture_output=True, text=True,
            cwd=ROOT).stdout)
    wall, cold = statistics.median(w for w, _ in runs), statistics.median(w for w, _ in colds)
    print(f"README run, whole process, warm start ({options.rounds} rounds): median {wall:.3f} s wall "
          f"(best {min(w for w, _ in runs):.3f} s), median {statistics.median(c for _, c in runs):.3f} cpu-s")
    print(f"  simulated seconds per second: {T_END / wall:.2f} (median), {T_END / min(w for w, _ in runs):.2f} "
          "(best)")
    print(f"  compiled in the process (run card removed, simulator cached): median {cold:.3f} s wall = "
          f"{T_END / cold:.2f} simulated s per s; the warm start is {cold / wall:.2f}x faster")
    print(f"  the kernel alone (Library.run_batch, best of 5): {kernel:.3f} s = {T_END / kernel:.2f} "
          f"simulated s per s; the warm process is {wall / kernel:.2f}x it")
    total = sum(seconds for _, seconds in phases)
    print(f"phases of one warm start ({total:.3f} s):")
    for name, seconds in phases:
        print(f"  {name:<12} {seconds:7.3f} s  {100 * seconds / total:5.1f} %")


if __name__ == "__main__":
    main()
