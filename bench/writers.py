"""What each output format of `pogc gen --target all` costs on a large model, after one compile, in one process.

The flat LC ladder of bench/derive_ladder.py at each size: compiled once
(`pogc.compile_source`, the baseline), then every target of `--target all`
rendered in memory (no file written), each timed on its own, with its size
and the process's peak memory after it; each writer's time is also given as
a multiple of the compile's, measured in the same run.  `pogc gen --target all`
is the compile plus the sum of the column (plus writing the files).

    python bench/writers.py 12500
    python bench/writers.py 6250 12500 25000
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import resource
import sys
import time
from pathlib import Path

import pogc
from pogc.front.launch import GC_THRESHOLD
from pogc.ground.limits import DEFAULT_LIMITS
from pogc.targets import all_target_names, render

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from support.networks import lc_ladder  # noqa: E402  (the ladder the scaling tests count)


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sizes", type=int, nargs="*", default=[12500])
    args = parser.parse_args()
    gc.set_threshold(*GC_THRESHOLD)  # as the command line sets it
    for n in args.sizes:
        limits = dataclasses.replace(DEFAULT_LIMITS, states=max(DEFAULT_LIMITS.states, n), statements=8 * n + 1000,
                                     dimension=max(DEFAULT_LIMITS.dimension, n), source_size=128 * n + 4_000_000)
        start = time.perf_counter()
        model = pogc.compile_source(lc_ladder(n), "ladder.pog", limits=limits)
        compiled = time.perf_counter() - start
        print(f"{n} states: compile {compiled:.2f} s, {peak_mib():.0f} MiB")
        print(f"  {'target':<12} {'[s]':>7} {'/compile':>9} {'MB':>7} {'peak MiB':>9}")
        total = 0.0
        for name in all_target_names():
            start = time.perf_counter()
            files = render(model, name)
            elapsed = time.perf_counter() - start
            total += elapsed
            size = sum(len(text) for text in files.values()) / 1e6
            print(f"  {name:<12} {elapsed:>7.2f} {elapsed / compiled:>9.2f} {size:>7.1f} {peak_mib():>9.0f}",
                  flush=True)
        print(f"  {'every one':<12} {total:>7.2f} {total / compiled:>9.2f}")


if __name__ == "__main__":
    main()
