"""The adaptive method at its default tolerances, against a converged run of the same simulator (#49 item 3).

For the full engine over 0.2 s (its cylinders' gas masses are about 1e-5 kg) and for a lossless oscillator
whose states are of size 1e-7 and 1: the worst error of a state, as a share of its range (the oscillator's:
of its size, against the exact cosine), at rtol 1e-8 and atol 1e-10, the reference at rtol 1e-12.  The
atol is now relative to each state's nominal size; with `--tree DIR` the same is measured with the pogc of
another checkout (`git worktree add DIR REV`), in a process of its own, side by side.

    python bench/adaptive_tolerance.py
    python bench/adaptive_tolerance.py --tree /tmp/base
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

OSCILLATOR = """model tiny "a lossless oscillator"
param m: positive = 1
param k: positive = 40
block v: dynamic(m, state = across, init = SIZE)
block x: dynamic(1 / k, state = through, init = 0)
chain { 0 -> (1) v (2) x (3) <- 0 }
"""


def measure() -> dict[str, float]:
    import numpy as np

    import pogc

    found = {}
    engine = pogc.load(ROOT / "models" / "engine_full.pog")
    reference = pogc.simulate(engine, "c", 0.2, 1e-3, "adaptive", rtol=1e-12, atol=1e-20)
    run = pogc.simulate(engine, "c", 0.2, 1e-3, "adaptive")
    worst = 0.0
    for name in engine.states + engine.kinematic_states:
        wanted = reference.column(name)
        if np.ptp(wanted) > 0:
            worst = max(worst, float(np.max(np.abs(run.column(name) - wanted)) / np.ptp(wanted)))
    found["engine_full, worst state / range"] = worst
    for size in (1.0, 1e-7):
        model = pogc.compile_source(OSCILLATOR.replace("SIZE", repr(size)), "tiny.pog")
        run = pogc.simulate(model, "c", 5.0, 0.5, "adaptive")  # output every 0.5 s: the steps are the method's
        exact = size * np.cos(np.sqrt(40.0) * run.column("t"))
        found[f"oscillator of size {size:g}, error / size"] = float(np.max(np.abs(run.column("v") - exact)) / size)
    return found


def _table(label: str, found: dict[str, float]) -> None:
    print(f"{label}:")
    for what, value in found.items():
        print(f"  {what:40s} {value:.2g}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tree", help="another checkout of pogc, measured in a process of its own")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # the other tree's answer
    args = parser.parse_args()
    if args.json:
        print(json.dumps(measure()))
        return
    if args.tree:
        environment = {**os.environ, "PYTHONPATH": str(Path(args.tree).resolve())}
        found = subprocess.run([sys.executable, __file__, "--json"], env=environment, capture_output=True,
                               text=True, check=True, cwd=args.tree)
        _table(f"the tree at {args.tree}", json.loads(found.stdout))
    sys.path.insert(0, str(ROOT))
    _table("this tree", measure())


if __name__ == "__main__":
    main()
