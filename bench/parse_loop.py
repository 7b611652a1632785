"""The parse of a large model with pogc's LALR loop (`source/driver.py`) against lark's own loop, in one run.

The flat LC ladder of bench/derive_ladder.py (n states, one `chain`), parsed
by `pogc.source.syntax.parse` in this process, the two loops in turns on the
same parser (lark's is the method the driver's replaces), with the
collector's thresholds the command line sets.  Each module is checked equal
to the first before it counts; the best of `rounds` of each is printed, which
is what this machine's noise (±30 % from run to run) leaves comparable.

    python bench/parse_loop.py              # 12 500 states, best of 4
    python bench/parse_loop.py 25000 3
"""

from __future__ import annotations

import gc
import sys
import time
from pathlib import Path

from pogc.front.launch import GC_THRESHOLD
from pogc.source import syntax

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from derive_ladder import limits_for  # noqa: E402
from support.networks import lc_ladder  # noqa: E402


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 12500
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 4
    gc.set_threshold(*GC_THRESHOLD)
    text, limits = lc_ladder(n), limits_for(n)
    syntax.parse("model warm\n", "warm.pog", limits)  # the tables and the driver, once
    parser, _ = syntax._parser()
    lalr = parser.parser.parser.parser
    ours = vars(lalr)["parse_from_state"]
    expected = syntax.parse(text, "ladder.pog", limits)
    best = {"pogc's loop": float("inf"), "lark's loop": float("inf")}
    for _ in range(rounds):
        for name in best:
            if name == "lark's loop":
                del lalr.parse_from_state  # the class's method: lark's own
            else:
                lalr.parse_from_state = ours
            gc.collect()
            start = time.perf_counter()
            module = syntax.parse(text, "ladder.pog", limits)
            best[name] = min(best[name], time.perf_counter() - start)
            assert module == expected
            del module
    lalr.parse_from_state = ours
    ratio = best["lark's loop"] / best["pogc's loop"]
    print(f"{n} states, {len(text):_} bytes, best of {rounds}: "
          + ", ".join(f"{name} {seconds:.2f} s" for name, seconds in best.items()) + f"; lark's / pogc's {ratio:.2f}")


if __name__ == "__main__":
    main()
