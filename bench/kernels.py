"""The generated C kernels through `pogc.simulate`, this tree against another, alternating; and the energy books.

For each model the best of 7 calls of `pogc.simulate(model, "c", ...)` (RK4, the library kept, so a call is
the run), in a process per tree and round, the trees in turns.  Then, in this tree, the same run through
`Library.run_batch` with and without the energy books (the power evaluation per step they cost).

    python bench/kernels.py --tree /tmp/base      # git worktree add /tmp/base REV
    python bench/kernels.py                       # this tree only
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = {"engine_full": (0.2, 2e-5), "engine": (1.0, 1e-5)}

ONE_RUN = r"""
import sys, time
import pogc
model = pogc.load(sys.argv[1])
t_end, dt = float(sys.argv[2]), float(sys.argv[3])
pogc.simulate(model, "c", t_end, dt, "rk4", every=1000)  # built or found in the cache
best = float("inf")
for _ in range(7):
    start = time.perf_counter()
    pogc.simulate(model, "c", t_end, dt, "rk4", every=1000)
    best = min(best, time.perf_counter() - start)
print(best)
"""


def best_run(tree: Path, stem: str, cache: Path) -> float:
    t_end, dt = CASES[stem]
    found = subprocess.run([sys.executable, "-c", ONE_RUN, str(ROOT / "models" / f"{stem}.pog"), str(t_end), str(dt)],
                           check=True, capture_output=True, text=True, cwd=tree,
                           env={**os.environ, "PYTHONPATH": str(tree), "POGC_CACHE_DIR": str(cache)})
    return float(found.stdout.split()[-1])


def books() -> None:
    import numpy as np

    import pogc
    from pogc.running.simulation import c_library

    model = pogc.load(ROOT / "models" / "engine_full.pog")
    library = c_library(model)
    params = np.array([[float(p.default) for p in model.param_records]])
    t_end, dt = CASES["engine_full"]
    for kept in (True, False):
        times = []
        for _ in range(7):
            import time
            start = time.perf_counter()
            library.run_batch(t_end, dt, "rk4", params, every=1000, books=kept)
            times.append(time.perf_counter() - start)
        print(f"engine_full run_batch, books {'on ' if kept else 'off'}: {1e3 * min(times):.1f} ms (best of 7)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tree", type=Path, help="another checkout to compare with")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    trees = {"this tree": ROOT, **({str(args.tree): args.tree} if args.tree else {})}
    with tempfile.TemporaryDirectory() as scratch:
        for stem in CASES:
            found: dict[str, list[float]] = {label: [] for label in trees}
            for _ in range(args.rounds):
                for label, tree in trees.items():
                    found[label].append(best_run(tree, stem, Path(scratch) / label.replace("/", "_")))
            line = ", ".join(f"{label} {1e3 * min(v):.1f} ms" for label, v in found.items())
            print(f"{stem} RK4 {CASES[stem][0]} s at {CASES[stem][1]:g} through pogc.simulate: {line} (best of "
                  f"{args.rounds} rounds)")
    books()


if __name__ == "__main__":
    main()
