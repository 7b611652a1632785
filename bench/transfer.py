"""How `pogc.transfer` grows with a model: the ladder (models/ladder.pog, N cells, 2N states) from the source
to the last capacitor, with its four parameters as symbols, and the same with `numeric=True` (the defaults
put in first).  Baseline in the same run: python-control's numeric `ss2tf` of the same linearisation (no
symbols), the usual way to a transfer function today.

    python bench/transfer.py                 # N = 2, 5, 10, 20 (4 to 40 states)
    python bench/transfer.py --cells 5 10
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cells", type=int, nargs="+", default=[2, 5, 10, 20])
    args = parser.parse_args()
    import control
    import numpy as np

    import pogc

    print(f"{'states':>6} {'symbolic s':>11} {'terms':>6} {'numeric s':>10} {'ss2tf s':>8} {'max |ΔH|/|H|':>13}")
    for cells in args.cells:
        model = pogc.load(ROOT / "models" / "ladder.pog", N=cells)
        last = model.states[-1]
        start = time.perf_counter()
        symbolic = pogc.transfer(model, ["V"], [last]).entries[0]
        symbolic_time = time.perf_counter() - start
        start = time.perf_counter()
        numeric = pogc.transfer(model, ["V"], [last], numeric=True).entries[0]
        numeric_time = time.perf_counter() - start
        linear = pogc.linearize(model)
        start = time.perf_counter()
        k = list(linear.states).index(last)
        C = np.zeros((1, len(linear.states)))
        C[0, k] = 1
        reference = control.ss2tf(control.ss(linear.A, linear.B, C, np.zeros((1, 1))))
        baseline = time.perf_counter() - start
        omega = np.logspace(1, 4, 30)
        ours = symbolic.response(omega)
        theirs = np.array([complex(np.asarray(reference(1j * w)).ravel()[0]) for w in omega])
        error = float(np.max(np.abs(ours - theirs) / np.abs(theirs)))
        terms = len(symbolic.denominator.as_ordered_terms())
        apart = float(np.max(np.abs(numeric.response(omega) - ours)) / np.max(np.abs(ours)))
        print(f"{2 * cells:>6} {symbolic_time:>11.2f} {terms:>6} {numeric_time:>10.3f} {baseline:>8.3f} {error:>13.1e}"
              f"   (numeric vs symbolic {apart:.1e})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
