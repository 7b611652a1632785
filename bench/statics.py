"""Static networks: what their exact elimination costs, and how large its result is, by size.

    python bench/statics.py                 # chains of 2, 4, ..., 12 static blocks
    python bench/statics.py --sizes 4 8 12 14 --rounds 1

A chain of n static blocks between a source and a capacity alternates across and through, so each
block's gain is applied to what the next one returns: the capacity's entry of A is a continued fraction
of the n resistances, whose numerator and denominator are continuants: Fibonacci(n + 2) terms together
once expanded.  pogc keeps every entry in expanded canonical form (numerator and denominator coprime), so the
result itself grows exponentially with n whatever the algorithm: the `static-network` limit (12) bounds
it.  Printed per size: the seconds of `compile_source` (derive included), the terms of the largest entry
of A (numerator and denominator), their ratio to the size before (the growth per two blocks: the golden
ratio squared), Fibonacci(n + 2) for comparison, and the exponent of the time in the result's size.
One process per size, in turns over `--rounds` rounds (the median is printed).
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

PROBE = """
import sys, time
sys.path.insert(0, {root!r})
import sympy as sp
import pogc
from pogc.ground.limits import DEFAULT_LIMITS
text = sys.stdin.read()
start = time.perf_counter()
model = pogc.compile_source(text, "s.pog", limits=DEFAULT_LIMITS.raised({{"static_network": 64}}))
seconds = time.perf_counter() - start
terms = max(len(sp.Add.make_args(sp.numer(sp.together(entry)))) + len(sp.Add.make_args(sp.denom(sp.together(entry))))
            for entry in model.A if entry != 0)
print(seconds, terms)
"""


def chain(count: int) -> str:
    lines = ["model c", "input V: through = 1"]
    for k in range(count):
        lines += [f"param R{k}: positive = {k + 1}", f"block r{k}: static(R{k})"]
    lines += ["block c: dynamic(1, state = across)",
              "chain { V -> (1) " + " ".join(f"r{k} ({k + 2})" for k in range(count)) + f" c ({count + 2}) <- 0 }}"]
    return "\n".join(lines) + "\n"


def fibonacci(n: int) -> int:
    a, b = 0, 1
    for _ in range(n):
        a, b = b, a + b
    return a


def measure(count: int) -> tuple[float, int]:
    result = subprocess.run([sys.executable, "-c", PROBE.format(root=str(ROOT))], input=chain(count), text=True,
                            capture_output=True, check=True, timeout=3600)
    seconds, terms = result.stdout.split()
    return float(seconds), int(terms)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2, 4, 6, 8, 10, 12])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    times: dict[int, list[float]] = {n: [] for n in args.sizes}
    terms: dict[int, int] = {}
    for _ in range(args.rounds):
        for n in args.sizes:
            seconds, found = measure(n)
            times[n].append(seconds)
            terms[n] = found
    print(f"{'statics':>7} {'compile [s]':>12} {'x per step':>10} {'terms of A':>11} {'x per step':>10} "
          f"{'Fib(n+2)':>9} {'time ~ terms^':>13}   ({args.rounds} rounds, medians)")
    previous = None
    for n in args.sizes:
        median = statistics.median(times[n])
        growth = term_growth = exponent = ""
        if previous:
            ratio, size_ratio = median / statistics.median(times[previous]), terms[n] / terms[previous]
            growth, term_growth = f"{ratio:.2f}", f"{size_ratio:.2f}"
            exponent = f"{math.log(ratio) / math.log(size_ratio):.2f}"
        print(f"{n:>7} {median:>12.3f} {growth:>10} {terms[n]:>11} {term_growth:>10} {fibonacci(n + 2):>9} "
              f"{exponent:>13}")
        previous = n


if __name__ == "__main__":
    main()
