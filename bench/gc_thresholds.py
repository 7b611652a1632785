"""What the collector costs a `pogc` command, and what its thresholds trade, one process per setting, in one run.

Each setting runs the same command line as `pogc` does (`pogc.front.launch.entry_point`), with the
collector's thresholds set to it instead of `launch.GC_THRESHOLD`, and prints the wall time, the time and
number of the collections of each generation (timed with `gc.callbacks`) and the peak resident memory.
The first setting is the one pogc ships, the baseline of the run.

    python bench/gc_thresholds.py 100000,1000,100 -- gen /tmp/l25k.pog --target all -o /tmp/all25 --limit ...
    python bench/gc_thresholds.py 100000,1000,100 -- derive /tmp/l100k.pog --limit states=100000 ...
"""

from __future__ import annotations

import subprocess
import sys
import time

from pogc.front.launch import GC_THRESHOLD

# run in the child: the command line of pogc, under the thresholds given first
CHILD = """import gc, resource, sys, time
import pogc.front.launch as launch
launch.GC_THRESHOLD = tuple(int(k) for k in sys.argv[1].split(","))
books = {0: [0, 0.0], 1: [0, 0.0], 2: [0, 0.0]}
started = [0.0]
def watch(phase, info):
    if phase == "start":
        started[0] = time.perf_counter()
    else:
        books[info["generation"]][0] += 1
        books[info["generation"]][1] += time.perf_counter() - started[0]
gc.callbacks.append(watch)
sys.argv = ["pogc", *sys.argv[2:]]
try:
    launch.entry_point()
except SystemExit as done:
    status = done.code
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
sys.stderr.write("BOOKS " + " ".join(f"{n}:{t:.2f}" for n, t in books.values()) + f" PEAK {peak:.0f}\\n")
"""


def main() -> None:
    if "--" not in sys.argv:
        sys.exit(__doc__)
    split = sys.argv.index("--")
    settings = [",".join(map(str, GC_THRESHOLD)), *sys.argv[1:split]]
    command = sys.argv[split + 1:]
    print(f"{'thresholds':<20} {'wall [s]':>9} {'young':>12} {'middle':>12} {'old':>12} {'peak MiB':>9}")
    for setting in settings:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", CHILD, setting, *command], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - start
        line = next((row for row in done.stderr.splitlines() if row.startswith("BOOKS ")), None)
        if line is None:
            sys.exit(f"the command failed under {setting}:\n{done.stderr}")
        books, peak = line[len("BOOKS "):].split(" PEAK ")
        cells = [f"{n} in {float(t):.2f} s" for n, t in (book.split(":") for book in books.split())]
        print(f"{setting:<20} {wall:>9.2f} {cells[0]:>12} {cells[1]:>12} {cells[2]:>12} {float(peak):>9.0f}")


if __name__ == "__main__":
    main()
