"""How pogc's compile time and memory grow with the size of a model, against baselines measured in the same run.

The model is an LC ladder of N energy stores (inductors with series resistance
alternating with capacitors, one time-modulated connection), written as a
`.pog` text.  Two measurements per size:

* in this process, `pogc.compile_source` (parse, check, lower, derive) against
  the path without pogc: the same L, A, B typed in as sympy matrices by hand
  (dense up to 400 states, as a user would; sparse dictionaries beyond), with
  A_s, A_w, the energy and the dissipation computed from them;
* in this process, the unit check alone (`read_units` and `check_units`, best of
  three; the composed ladder declares a unit on every quantity, the flat one none);
* as a user runs it, whole processes: `pogc derive` (which prints the text),
  `pogc gen --target c`, and `pogc gen --target all` (every output format),
  with their wall time and peak memory.

Then time(2N)/time(N) at each doubling and the exponent of a power law fitted
to the times (1 is linear).  Beside the seconds, each size prints `gen c` over
`derive` and both in floors: the floor is bench/startup.py's (a process that
imports sympy and lark and adds two symbols), timed three times just before
each size (the median), so that a figure from a busy machine still says what
it would be on a quiet one (the floor takes 0.36-0.48 s there).

    python bench/derive_ladder.py                    # N = 625 ... 10 000
    python bench/derive_ladder.py 100 200 400        # chosen sizes
    python bench/derive_ladder.py --no-all 1000      # skip `gen --target all`
    python bench/derive_ladder.py --composed --no-all   # models/ladder.pog --set N=n/2 (subsystems, imports,
                                                        # `cell * N`): the composed path, n states
    python bench/derive_ladder.py --processes-only 6250 12500 25000 50000 100000   # the whole processes only

pogc's bytecode is compiled first, as an install does.  Start-up (`pogc check`
against the imports it cannot avoid) is `bench/startup.py`.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import sympy as sp

import pogc
from pogc.ground.limits import DEFAULT_LIMITS, Limits

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from support.networks import lc_ladder as ladder_source  # noqa: E402  (the ladder the scaling test counts)

POGC = [sys.executable, "-m", "pogc"]
FLOOR = [sys.executable, "-c", "import sympy, lark; sympy.Symbol('x') + sympy.Symbol('y')"]  # bench/startup.py's


def limits_for(n: int) -> Limits:
    """The default limits, raised where a ladder of n states passes them."""
    return dataclasses.replace(DEFAULT_LIMITS, states=max(DEFAULT_LIMITS.states, n),
                               statements=max(DEFAULT_LIMITS.statements, 8 * n),  # a composed cell is ~11
                               dimension=max(DEFAULT_LIMITS.dimension, n),
                               source_size=max(DEFAULT_LIMITS.source_size, 128 * n))  # the flat text: 106 B a state


def limit_options(n: int) -> list[str]:
    limits = limits_for(n)
    return ["--limit", f"states={limits.states}", "--limit", f"statements={limits.statements}",
            "--limit", f"dimension={limits.dimension}", "--limit", f"source-size={limits.source_size}"]


def baseline(n: int) -> float:
    """The matrices typed in by hand, and the energy decomposition from them."""
    start = time.perf_counter()
    x = sp.symbols(f"x0:{n}", real=True)
    t = sp.Symbol("t", real=True)
    L, A, B = {}, {}, {(0, 0): sp.Integer(1)}
    for k in range(n):
        L[k, k] = sp.Symbol(f"L{k}" if k % 2 == 0 else f"C{k}", positive=True)
        if k % 2 == 0:
            A[k, k] = -sp.Symbol(f"R{k}", positive=True)
        if k + 1 < n:
            gain = 1 + sp.cos(t) / 2 if k == n // 2 else 1
            A[k, k + 1], A[k + 1, k] = -gain, gain
    if n <= 400:  # dense, as the matrices are written on paper
        Lm, Am, X = sp.Matrix(sp.SparseMatrix(n, n, L)), sp.Matrix(sp.SparseMatrix(n, n, A)), sp.Matrix(x)
        A_s, A_w = (Am + Am.T) / 2, (Am - Am.T) / 2
        energy = sp.expand((X.T * Lm * X)[0] / 2)
        dissipation = sp.expand((X.T * A_s * X)[0])
        assert A_w.T == -A_w and sp.SparseMatrix(n, 1, B).shape == (n, 1)
    else:  # sparse dictionaries, entry by entry
        A_s = {(i, j): (v + A.get((j, i), 0)) / 2 for (i, j), v in A.items()}
        A_w = {(i, j): (v - A.get((j, i), 0)) / 2 for (i, j), v in A.items()}
        energy = sp.Add(*[v * x[i] * x[j] / 2 for (i, j), v in L.items()])
        dissipation = sp.Add(*[v * x[i] * x[j] for (i, j), v in A_s.items()])
        assert all(A_w[i, j] == -A_w[j, i] for (i, j) in A_w)
    assert energy != 0 and dissipation != 0
    return time.perf_counter() - start


COMPOSED = Path(__file__).resolve().parent.parent / "models" / "ladder.pog"


def compile_time(n: int, composed: bool = False) -> tuple[float, int, int]:
    start = time.perf_counter()
    if composed:  # two states per section
        model = pogc.load(COMPOSED, limits_for(n), N=n // 2)
    else:
        model = pogc.compile_source(ladder_source(n), "ladder.pog", limits=limits_for(n))
    elapsed = time.perf_counter() - start
    nonzeros = sum(model.sparse(name).nnz() for name in ("L", "A", "B"))
    return elapsed, len(model.states), nonzeros


def unit_check_time(n: int, composed: bool = False) -> float:
    """Stage 2a and 3b alone (read the units, check them through the scheme), best of three, in this process."""
    from pogc.derivation.unit_check import check_units
    from pogc.semantics.compose import compose
    from pogc.semantics.unit_table import read_units
    from pogc.source.syntax import parse

    limits = limits_for(n)
    if composed:
        text, file, overrides = COMPOSED.read_text(), str(COMPOSED), {"N": n // 2}
    else:
        text, file, overrides = ladder_source(n), "ladder.pog", {}
    model = pogc.compile_source(text, file, overrides, limits)
    module = compose(parse(text, file, limits), lambda source, name: parse(source, name, limits), (), overrides,
                     limits).module
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        check_units(module, model.graph, read_units(module), "check")
        best = min(best, time.perf_counter() - start)
    return best


def run(command: list[str]) -> tuple[float, float]:
    """Wall time [s] and peak resident memory [MiB] of one process."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    elapsed = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed: {process.stderr.read().decode() if process.stderr else ''}")
    return elapsed, usage.ru_maxrss / 1024


def fitted_exponent(sizes: list[int], times: list[float]) -> float:
    """The slope of log(time) against log(size), by least squares."""
    xs, ys = [math.log(s) for s in sizes], [math.log(t) for t in times]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((a - mx) * (b - my) for a, b in zip(xs, ys)) / sum((a - mx) ** 2 for a in xs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sizes", type=int, nargs="*", default=[625, 1250, 2500, 5000, 10000])
    parser.add_argument("--no-all", action="store_true", help="skip `pogc gen --target all`")
    parser.add_argument("--processes-only", action="store_true",
                        help="only the whole processes (derive, gen c, gen all): no in-process compile, unit "
                             "check or baseline, which take three more compilations a size")
    parser.add_argument("--composed", action="store_true",
                        help="models/ladder.pog with --set N=n/2 (the composed path) instead of a flat ladder")
    args = parser.parse_args()
    # bytecode for pogc's modules, as an installed package has (this machine sets PYTHONDONTWRITEBYTECODE,
    # so an edited checkout would otherwise compile its sources in every process)
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(Path(pogc.__file__).parent)], check=True,
                   stdout=subprocess.DEVNULL)
    compile_time(10)  # the grammar is built once per process
    print(f"{'states':>7} {'nonzeros':>9} {'compile [s]':>12} {'by hand [s]':>12} {'ratio':>6} "
          f"{'derive [s]':>11} {'MiB':>6} {'gen c [s]':>10} {'MiB':>6} {'gen/derive':>10} "
          f"{'floor [s]':>9} {'derive [floors]':>15} {'gen c [floors]':>14} {'units [s]':>9}"
          + ("" if args.no_all else f" {'gen all [s]':>12} {'MiB':>6} {'µs/nz':>6}"))
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for n in args.sizes:
            path = Path(scratch) / f"ladder{n}.pog"
            path.write_text(ladder_source(n))
            options = limit_options(n)
            if args.composed:
                path, options = COMPOSED, options + ["--set", f"N={n // 2}"]
            if args.processes_only:
                elapsed = units = by_hand = math.nan
                states, nonzeros = n, 0  # counted in process only
            else:
                elapsed, states, nonzeros = compile_time(n, args.composed)
                units = unit_check_time(n, args.composed)
                by_hand = baseline(n)
            floor = statistics.median(run(FLOOR)[0] for _ in range(3))
            derive = run([*POGC, "derive", str(path), *options])
            gen_c = run([*POGC, "gen", str(path), "--target", "c", "-o", f"{scratch}/c{n}", *options])
            line = (f"{states:>7} {nonzeros or '-':>9} {elapsed:>12.2f} {by_hand:>12.2f} {elapsed / by_hand:>6.2f} "
                    f"{derive[0]:>11.2f} {derive[1]:>6.0f} {gen_c[0]:>10.2f} {gen_c[1]:>6.0f} "
                    f"{gen_c[0] / derive[0]:>10.2f} {floor:>9.3f} {derive[0] / floor:>15.1f} {gen_c[0] / floor:>14.1f} "
                    f"{units:>9.3f}")
            every = None
            if not args.no_all:
                every = run([*POGC, "gen", str(path), "--target", "all", "-o", f"{scratch}/all{n}", *options])
                per_nonzero = 1e6 * every[0] / nonzeros if nonzeros else math.nan
                line += f" {every[0]:>12.2f} {every[1]:>6.0f} {per_nonzero:>6.0f}"
            print(line, flush=True)
            rows.append((n, derive[0], gen_c[0], every[0] if every else None, units))
    if len(rows) < 2:
        return
    for column, label in ((1, "pogc derive"), (2, "pogc gen --target c"), (3, "pogc gen --target all"),
                          (4, "the unit check (read_units + check_units)")):
        if rows[0][column] is None or math.isnan(rows[0][column]):
            continue
        ratios = [f"{b[column] / a[column]:.2f}" for a, b in zip(rows, rows[1:])]
        exponent = fitted_exponent([r[0] for r in rows], [r[column] for r in rows])
        print(f"{label}: time(next)/time(previous) {' '.join(ratios)}; fitted exponent {exponent:.2f}")


if __name__ == "__main__":
    main()
