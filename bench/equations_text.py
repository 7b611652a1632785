"""What the state-space text of a large model costs, pogc's product printing against sympy's printer, in one run.

The flat LC ladder of bench/derive_ladder.py, compiled once; then
`state_space.to_text` of that model, in turns: as pogc writes it (a product of
a number and symbols' powers by `printers.product_parts`) and with that
shortcut turned off, so that every coefficient goes through sympy's printer and
`fraction` as before.  The two texts are checked equal; best of three each.

    python bench/equations_text.py            # 25 000 states
    python bench/equations_text.py 12500 50000
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from derive_ladder import limits_for  # bench/, beside this file: the limits a ladder of n states needs

import pogc
from pogc.targets import printers, state_space

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from support.networks import lc_ladder  # noqa: E402  (the ladder the scaling tests count)


def _best(write, rounds: int = 3) -> tuple[float, str]:
    best, text = float("inf"), ""
    for _ in range(rounds):
        start = time.perf_counter()
        text = write()
        best = min(best, time.perf_counter() - start)
    return best, text


def _without_shortcut(model) -> str:
    """`to_text` with `product_parts` answering None for everything: sympy's printer for every coefficient."""
    kept = state_space.product_parts, printers.product_parts
    state_space.product_parts = printers.product_parts = lambda expr: None
    try:
        return state_space.to_text(model)
    finally:
        state_space.product_parts, printers.product_parts = kept


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sizes", type=int, nargs="*", default=[25000])
    for n in parser.parse_args().sizes:
        model = pogc.compile_source(lc_ladder(n), f"ladder{n}.pog", limits=limits_for(n))
        ours, text = _best(lambda: state_space.to_text(model))
        theirs, expected = _best(lambda: _without_shortcut(model))
        assert text == expected, "the shortcut changed the text"
        print(f"{n:>7} states  to_text: pogc {ours:6.2f} s   sympy's printer {theirs:6.2f} s   "
              f"ratio {theirs / ours:4.1f}   ({len(text):_} characters, the same)")


if __name__ == "__main__":
    main()
