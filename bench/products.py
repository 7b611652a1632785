"""What one product, one 1x1 coefficient matrix and one printed term cost, pogc's way against sympy's, in one run.

An energy term `L_k*x_k**2/2` of a ladder, n of them with fresh symbols each
round (sympy caches what it built: a product met again costs nothing), built
by sympy's `Mul` and by `derivation.products.product`; a scalar block's
coefficient as `ImmutableMatrix([[R_k]])` and as the derivation makes it; and
the energy term's text, by sympy's str printer and by `printers.readable`; and
a row of A x of an inductor between two capacitors, `(-R_k*x_k - x_j + x_l)/L_k`
as its three coefficients times the states, summed by sympy (`Add` of `*`)
and as `StateSpace.rows` sums them (`products.total` of `times`).
Each result is checked equal to sympy's, args in order, before it is timed.

    python bench/products.py            # 5 000 of each, best of 5 rounds
    python bench/products.py 20000 3
"""

from __future__ import annotations

import sys
import time

import sympy as sp

from pogc.derivation.derive import _one_by_one
from pogc.derivation.products import product, times, total
from pogc.targets.printers import OWN_SETTINGS, _ReadablePrinter, readable

HALF = sp.Rational(1, 2)


def _symbols(round_: int, n: int, stem: str, **assumptions) -> list[sp.Symbol]:
    return [sp.Symbol(f"{stem}{round_}_{k}", **assumptions) for k in range(n)]


def _best(build, make_inputs, rounds: int, n: int, offset: int) -> float:
    """The fastest of `rounds` runs of `build` over n inputs made fresh for each run, in µs an input (making
    the inputs is not timed)."""
    best = float("inf")
    for round_ in range(rounds):
        inputs = make_inputs(offset + round_, n)  # never another run's symbols: nothing in sympy's cache
        start = time.perf_counter()
        for item in inputs:
            build(item)
        best = min(best, time.perf_counter() - start)
    return best / n * 1e6


def _energy_inputs(round_: int, n: int) -> list[tuple[sp.Symbol, sp.Expr]]:
    pairs = zip(_symbols(round_, n, "L", positive=True), _symbols(round_, n, "x", real=True))
    return [(coefficient, state ** 2) for coefficient, state in pairs]


def _energy_terms(round_: int, n: int) -> list[sp.Expr]:
    return [sp.Mul(HALF * coefficient, square) for coefficient, square in _energy_inputs(round_, n)]


def _resistance_inputs(round_: int, n: int) -> list[sp.Symbol]:
    return _symbols(round_, n, "R", positive=True)


def _row_inputs(round_: int, n: int) -> list[list[tuple[sp.Expr, sp.Symbol]]]:
    """The three (coefficient, state) pairs of an inductor's row between two capacitors."""
    L, R = _symbols(round_, n, "L", positive=True), _symbols(round_, n, "R", positive=True)
    x = _symbols(round_, 3 * n, "x", real=True)
    return [[(-R[k] / L[k], x[3 * k]), (-1 / L[k], x[3 * k + 1]), (1 / L[k], x[3 * k + 2])] for k in range(n)]


def _row_by_sympy(pairs) -> sp.Expr:
    return sp.Add(*[v * x for v, x in pairs])


def _row_by_pogc(pairs) -> sp.Expr:
    return total([times(v, x) for v, x in pairs])


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 5000
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    for coefficient, square in _energy_inputs(-1, 50):
        built, expected = product((HALF, coefficient, square)), sp.Mul(HALF * coefficient, square)
        assert built == expected and built.args == expected.args
        assert _one_by_one(coefficient) == sp.ImmutableMatrix([[coefficient]])
        assert readable(expected) == _ReadablePrinter(dict(OWN_SETTINGS)).doprint(expected)
    for pairs in _row_inputs(-1, 50):
        assert _row_by_pogc(pairs).args == _row_by_sympy(pairs).args
    cases = (("energy term", _energy_inputs, lambda item: sp.Mul(HALF * item[0], item[1]),
              lambda item: product((HALF, *item))),
             ("1x1 matrix", _resistance_inputs, lambda value: sp.ImmutableMatrix([[value]]), _one_by_one),
             ("term text", _energy_terms, lambda term: _ReadablePrinter(dict(OWN_SETTINGS)).doprint(term), readable),
             ("row of A x", _row_inputs, _row_by_sympy, _row_by_pogc))
    for number, (name, inputs, theirs, ours) in enumerate(cases):
        by_sympy = _best(theirs, inputs, rounds, n, 1000 * (2 * number + 1))
        by_pogc = _best(ours, inputs, rounds, n, 1000 * (2 * number + 2))
        print(f"{name:<12} sympy {by_sympy:6.1f} µs   pogc {by_pogc:6.1f} µs   ratio {by_sympy / by_pogc:4.1f}")


if __name__ == "__main__":
    main()
