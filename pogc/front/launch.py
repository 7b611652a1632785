"""The `pogc` process: a warm `pogc simulate` runs from its run card; everything else is the CLI.

The first run of a `pogc simulate` command line compiles the model and keeps a run card
(`pogc.running.runcard`); the next one, with every file the model was read from unchanged, loads the card's
C library and runs it without importing the compiler (no sympy, no lark): the process costs its run.
Anything the warm start does not cover (`--target python`, `--plot`, `--help`, a command line it cannot
parse, a card that does not hold) goes to `pogc.front.cli` from the start, which says what the CLI says.
"""

from __future__ import annotations

import gc
import sys

from pogc.front.commands import load

# The process's young collections come every 100 000 allocations, not every 700: a large model is a large
# live heap of syntax trees and sympy values, which every collection walks again, so the default made parsing a
# network of 20 000 elements 2.1x slower than without the collector (4.8 s against 2.2 s, ad hoc, and growing faster
# than the model; docs/performance.md, "Networks").  Cycles are still collected, less often (mypy does the same).
# The middle generation is collected too: leaving it alone (a threshold of 1000) saved 5 s of a 100 000-state
# `derive`, but the cycles it frees stayed, and `gen --target all` peaked 15 % higher (docs/performance.md, "A tuple
# grown in a loop").
GC_THRESHOLD = (100_000, 50, 100)


def entry_point() -> None:
    gc.set_threshold(*GC_THRESHOLD)
    try:
        status = main(sys.argv[1:])
    except KeyboardInterrupt:  # Ctrl-C: no traceback; every file is written whole or not at all (writer.py)
        sys.stderr.write("pogc: interrupted\n")
        status = 130
    # The heap dies with the process: without this the interpreter's last collections walk every object of
    # sympy's (the floor process of bench/startup.py pays 87 ms for them).  Exit handlers still run and every
    # file is already closed.
    gc.freeze()
    raise SystemExit(status)


def main(argv: list[str]) -> int:
    if argv[:1] == ["simulate"]:
        status = load("pogc.front.warm").warm(argv)  # the warm start's modules (NumPy, ctypes) only for a run
        if status is not None:
            return status
    return int(load("pogc.front.cli").main(argv))  # the compiler, only when the run is not warm
