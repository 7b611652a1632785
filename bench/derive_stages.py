"""Where compiling a large model goes, stage by stage, against another tree of pogc in the same run.

Each stage of `pogc.compile_source` timed on its own (parse, compose, read the
units, check, lower, derive), for the flat LC ladder of bench/derive_ladder.py
or the composed one (`models/ladder.pog --set N=n/2`), in a fresh process with
the collector's thresholds the command line sets (`pogc.front.launch`).  With
`--tree DIR` the same stages of the pogc in DIR (a `git worktree` of an older
commit) run in turns with this tree's; the best of `--rounds` rounds of each is
printed, which is what this machine's noise (±30 % from run to run) leaves
comparable.

    python bench/derive_stages.py 12500
    python bench/derive_stages.py --composed 12500
    git worktree add /tmp/base 95d0731 && python bench/derive_stages.py --tree /tmp/base 12500
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
STAGES = ("parse", "compose", "units", "check", "lower", "derive")

# Run in the measured tree's process: it imports that tree's pogc (PYTHONPATH) and prints one JSON line.
CHILD = """
import dataclasses, gc, json, sys, time
from pogc.front.launch import GC_THRESHOLD
gc.set_threshold(*GC_THRESHOLD)
sys.path.insert(0, sys.argv[3])
from support.networks import lc_ladder
from pogc.derivation.derive import derive
from pogc.derivation.lower import lower
from pogc.ground.limits import DEFAULT_LIMITS
from pogc.ground.reserved import reserved_names
from pogc.semantics.check import check
from pogc.semantics.compose import compose
from pogc.semantics.unit_table import read_units
from pogc.source.syntax import parse
n, composed = int(sys.argv[1]), sys.argv[2] == "composed"
limits = dataclasses.replace(DEFAULT_LIMITS, states=max(DEFAULT_LIMITS.states, n), statements=8 * n + 1000,
                             dimension=max(DEFAULT_LIMITS.dimension, n), source_size=128 * n + 4_000_000)
if composed:
    path = sys.argv[4]
    text, overrides = open(path).read(), {"N": n // 2}
else:
    path, text, overrides = "ladder.pog", lc_ladder(n), {}
parse("model warm\\n", "warm.pog", limits)  # the grammar's tables, once per process
times, clock = {}, time.perf_counter
start = clock(); module = parse(text, path, limits); times["parse"] = clock() - start
start = clock(); composed_module = compose(module, lambda s, name: parse(s, name, limits), (), overrides, limits).module
times["compose"] = clock() - start
start = clock(); table = read_units(composed_module); times["units"] = clock() - start
start = clock(); checked = check(composed_module, overrides, reserved_names(), limits, table)
times["check"] = clock() - start
start = clock(); graph = lower(checked); times["lower"] = clock() - start
start = clock(); derive(graph, limits); times["derive"] = clock() - start
print(json.dumps(times))
"""


def stages(tree: Path, n: int, composed: bool) -> dict[str, float]:
    environment = {**os.environ, "PYTHONPATH": str(tree)}
    result = subprocess.run([sys.executable, "-c", CHILD, str(n), "composed" if composed else "flat",
                             str(HERE.parent / "tests"), str(HERE.parent / "models" / "ladder.pog")],
                            env=environment, cwd=tree, capture_output=True, text=True, check=True)
    # cwd: `python -c` puts the working directory first on sys.path, before PYTHONPATH, so a process started in
    # one tree would import that tree's pogc whatever PYTHONPATH says
    return json.loads(result.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sizes", type=int, nargs="*", default=[12500])
    parser.add_argument("--composed", action="store_true", help="models/ladder.pog --set N=n/2 instead of the flat one")
    parser.add_argument("--tree", type=Path, help="another tree of pogc, timed in turns with this one")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    trees = [("this tree", HERE.parent)] + ([(str(args.tree), args.tree)] if args.tree else [])
    print(f"{'states':>7} {'tree':<24} " + " ".join(f"{stage + ' [s]':>12}" for stage in STAGES))
    for n in args.sizes:
        best: dict[str, dict[str, float]] = {name: {} for name, _ in trees}
        for _ in range(args.rounds):
            for name, tree in trees:  # in turns: a slow minute of the machine weighs on both
                for stage, seconds in stages(tree, n, args.composed).items():
                    best[name][stage] = min(seconds, best[name].get(stage, seconds))
        for name, _ in trees:
            print(f"{n:>7} {name[:24]:<24} " + " ".join(f"{best[name][stage]:>12.2f}" for stage in STAGES),
                  flush=True)


if __name__ == "__main__":
    main()
