"""How long `pogc` takes to derive a large model, against a baseline measured in the same run.

The model is an LC ladder of N energy stores (inductors with series resistance
alternating with capacitors, one modulated coupling in the middle), written as
a `.pog` text.  The baseline is what a user does without pogc: the same L, A,
B typed in directly as dense sympy matrices, with A_s, A_w, the energy and the
dissipation computed from them.  pogc does more (parses, checks, propagates
section signals), so the ratio says what that costs.

    python bench/derive_ladder.py            # N = 50, 100, 200, 400
    python bench/derive_ladder.py 300        # one size
"""

from __future__ import annotations

import sys
import time

import sympy as sp

import pogc


def ladder_source(n: int) -> str:
    lines = ["model ladder", "input V: across = 1", "param theta0 = 0"]
    chain = ["V -> (0)"]
    for k in range(n):
        if k % 2 == 0:
            lines += [f"param L{k}: positive = 1", f"param R{k}: positive = 0.1",
                      f"block x{k}: dynamic(L{k}, R{k}, state = through)"]
        else:
            lines += [f"param C{k}: positive = 1", f"block x{k}: dynamic(C{k}, state = across)"]
        chain.append(f"x{k} ({k + 1})")
        if k == n // 2:
            lines.append(f"block k{k}: connection(1 + cos(t)/2)")
            chain.append(f"k{k} (m{k})")
    lines.append("chain { " + " ".join(chain) + " <- 0 }")
    return "\n".join(lines) + "\n"


def baseline(n: int) -> float:
    """Dense sympy matrices typed in by hand, and the energy decomposition from them."""
    start = time.perf_counter()
    x = sp.symbols(f"x0:{n}", real=True)
    L = sp.zeros(n, n)
    A = sp.zeros(n, n)
    B = sp.zeros(n, 1)
    t = sp.Symbol("t", real=True)
    for k in range(n):
        L[k, k] = sp.Symbol(f"L{k}" if k % 2 == 0 else f"C{k}", positive=True)
        if k % 2 == 0:
            A[k, k] = -sp.Symbol(f"R{k}", positive=True)
        if k + 1 < n:
            gain = 1 + sp.cos(t) / 2 if k == n // 2 else 1
            A[k, k + 1], A[k + 1, k] = -gain, gain
    B[0, 0] = 1
    A_s, A_w = (A + A.T) / 2, (A - A.T) / 2
    X = sp.Matrix(x)
    energy = sp.expand((X.T * L * X)[0] / 2)
    dissipation = sp.expand((X.T * A_s * X)[0])
    assert energy != 0 and dissipation != 0 and A_w.T == -A_w
    return time.perf_counter() - start


def pogc_time(n: int) -> tuple[float, int]:
    source = ladder_source(n)
    start = time.perf_counter()
    model = pogc.compile_source(source, "ladder.pog")
    elapsed = time.perf_counter() - start
    return elapsed, len(model.states)


def main(sizes: list[int]) -> None:
    pogc_time(10)  # warm the parser's cache: the grammar is built once per process
    print(f"{'states':>7} {'pogc derive [s]':>16} {'dense sympy baseline [s]':>25} {'ratio':>7}")
    for n in sizes:
        elapsed, states = pogc_time(n)
        base = baseline(n)
        print(f"{states:>7} {elapsed:>16.3f} {base:>25.3f} {elapsed / base:>7.2f}")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [50, 100, 200, 400])
