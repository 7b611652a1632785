"""How the network front end grows with the size of a network: a ladder and a resistor-capacitor grid.

Two families of networks written with `network` (tests/support/networks.py):

* a ladder: a voltage source, series inductors (with their resistance) and shunt capacitors alternating,
  a load resistor; series-parallel, one chain;
* a grid: side x side nodes, each with a capacitor to the reference, resistors between neighbours, a
  source at a corner through a resistor; a mesh, not series-parallel (2 side² elements).

For each size, as a user runs it (whole processes, pogc's bytecode compiled first): `pogc derive` and
`pogc gen --target c`, their wall time and peak memory, and in this process the network stage alone
(`lower_networks`: the normal tree, the loops, the chains).  Then time(2N)/time(N) at each doubling of
the elements; the goal is at most 2.2.

    python bench/derive_network.py                          # ladders of 1250 ... 10 000 elements, grids to 100 x 100
    python bench/derive_network.py --ladder 1000 2000 --grid 20 28
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pogc
from pogc.ground.limits import DEFAULT_LIMITS
from pogc.network.lower import lower_networks
from pogc.source.syntax import parse

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from support.networks import network_ladder, rc_grid  # noqa: E402  (the networks the tests build too)

POGC = [sys.executable, "-m", "pogc"]


def limits_options(elements: int) -> list[str]:
    size = 4 * elements + 100
    return ["--limit", f"states={size}", "--limit", f"statements={size}", "--limit", f"dimension={size}",
            "--limit", f"source-size={max(DEFAULT_LIMITS.source_size, 200 * elements)}"]


# the command run from a small process of its own, which prints the command's peak memory: a process forked from
# this one starts with this one's memory (1.2 GB after the 100 000-element ladder), which wait4 would count
LAUNCH = """import resource, subprocess, sys
done = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
sys.stderr.write(done.stderr)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
sys.exit(done.returncode)
"""


def run(command: list[str]) -> tuple[float, float]:
    """Wall time [s] and peak resident memory [MiB] of one process."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", LAUNCH, *command], capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed: {done.stderr}")
    return elapsed, int(done.stdout.split()[-1]) / 1024


def network_stage(text: str, elements: int) -> float:
    """`lower_networks` alone, best of three, in this process."""
    limits = dataclasses.replace(DEFAULT_LIMITS, statements=4 * elements + 100,
                                 source_size=max(DEFAULT_LIMITS.source_size, 200 * elements))
    module = parse(text, "network.pog", limits)
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        lower_networks(module)
        best = min(best, time.perf_counter() - start)
    return best


def measure(family: str, sizes: list[int], source, scratch: str) -> None:
    print(f"\n{family}")
    print(f"{'elements':>9} {'states':>7} {'network [s]':>12} {'derive [s]':>11} {'MiB':>6} {'gen c [s]':>10} "
          f"{'MiB':>6}")
    rows = []
    for size in sizes:
        text = source(size)
        elements = sum(1 for line in text.splitlines() if line.startswith("    ")) - 1
        path = Path(scratch) / f"{family}{size}.pog"
        path.write_text(text)
        options = limits_options(elements)
        stage = network_stage(text, elements)
        derive = run([*POGC, "derive", str(path), *options])
        gen_c = run([*POGC, "gen", str(path), "--target", "c", "-o", f"{scratch}/c_{family}{size}", *options])
        model = pogc.compile_source(text, str(path), limits=dataclasses.replace(
            DEFAULT_LIMITS, states=4 * elements + 100, statements=4 * elements + 100, dimension=4 * elements + 100,
            source_size=max(DEFAULT_LIMITS.source_size, 200 * elements)))
        print(f"{elements:>9} {len(model.states):>7} {stage:>12.3f} {derive[0]:>11.2f} {derive[1]:>6.0f} "
              f"{gen_c[0]:>10.2f} {gen_c[1]:>6.0f}", flush=True)
        rows.append((elements, stage, derive[0], gen_c[0]))
    for (n0, s0, d0, g0), (n1, s1, d1, g1) in zip(rows, rows[1:]):
        growth = n1 / n0
        print(f"  {n0} -> {n1} elements (x{growth:.2f}): network x{s1 / s0:.2f}, derive x{d1 / d0:.2f}, "
              f"gen c x{g1 / g0:.2f}; per doubling: derive {(d1 / d0) ** (math.log(2) / math.log(growth)):.2f}, "
              f"gen c {(g1 / g0) ** (math.log(2) / math.log(growth)):.2f} (goal <= 2.2)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ladder", type=int, nargs="*", default=[1250, 2500, 5000, 10000])
    parser.add_argument("--grid", type=int, nargs="*", default=[25, 35, 50, 71, 100], help="sides of the grids")
    args = parser.parse_args()
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(Path(pogc.__file__).parent)], check=True,
                   stdout=subprocess.DEVNULL)
    with tempfile.TemporaryDirectory() as scratch:
        if args.ladder:
            measure("ladder", args.ladder, network_ladder, scratch)
        if args.grid:
            measure("grid", args.grid, rc_grid, scratch)


if __name__ == "__main__":
    main()
