"""Start-up: how long `pogc check` takes as a user types it, against the imports it cannot avoid, same run.

Each command is a whole process, run in turns (one of each per round, so that
a busy spell of the machine falls on all of them alike); the median and the
best of the rounds are printed.  The floor is what any checker built on sympy
and lark pays before it reads a line: the two imports and sympy's first sum
(`Add` imports `sympy.tensor` and `sympy.combinatorics` the first time it
runs).  The ratio and the difference of `pogc check` to that floor are pogc's
own part.  pogc's bytecode is compiled first, as an install does (this machine
sets PYTHONDONTWRITEBYTECODE, so an edited checkout would otherwise be
compiled from source in every process).

    python bench/startup.py            # 21 rounds (and the unit check's share: --units check against off)
    python bench/startup.py --rounds 41
    python bench/startup.py --against /tmp/base   # also another checkout (git worktree add /tmp/base REV)

With `--against`, `python -m pogc check models/engine.pog` of this checkout and of the other one run in
the same turns, each in its own tree and with it first on PYTHONPATH, and their ratio is printed.  (Until
the session that added the frozen floor, both ran here, where `python -m` finds this checkout first: the
ratio compared this tree with itself.)

Then the parser: loaded from its stored LALR tables against built from the
grammar, in this process.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pogc
from pogc.source import parser_tables
from pogc.source.syntax import _BracketPostLexer

ROOT = Path(__file__).resolve().parent.parent
POGC = [found] if (found := shutil.which("pogc")) else [sys.executable, "-m", "pogc"]  # the console script a user types
FLOOR = "import sympy, lark; sympy.Symbol('x') + sympy.Symbol('y')"
FROZEN = "; import gc; gc.freeze()"  # as pogc's process ends (pogc/launch.py): no last collections over the heap

COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "import lark": [sys.executable, "-c", "import lark"],
    "import sympy": [sys.executable, "-c", "import sympy"],
    "floor: sympy, lark, one sum": [sys.executable, "-c", FLOOR],
    "floor, heap frozen at exit": [sys.executable, "-c", FLOOR + FROZEN],
    "import sympy, numpy, lark": [sys.executable, "-c", "import sympy, numpy, lark"],
    "pogc check models/rlc.pog": [*POGC, "check", str(ROOT / "models" / "rlc.pog")],
    "pogc check models/engine.pog": [*POGC, "check", str(ROOT / "models" / "engine.pog")],
    "pogc check --units off engine": [*POGC, "check", "--units", "off", str(ROOT / "models" / "engine.pog")],
}


ENVIRONMENTS: dict[str, dict[str, str]] = {}  # a command's environment, where it is not this process's
DIRECTORIES: dict[str, Path] = {}  # where a command runs, where not here: `python -m` puts it first on sys.path


def wall_time(label: str, command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, env=ENVIRONMENTS.get(label),
                   cwd=DIRECTORIES.get(label))
    return time.perf_counter() - start


def add_comparison(other: Path) -> tuple[str, str]:
    """`python -m pogc check` of this tree and of `other`, each importing its own pogc."""
    labels = []
    for tree in (ROOT, other.resolve()):
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(tree / "pogc")], check=True,
                       stdout=subprocess.DEVNULL)
        label = f"python -m pogc check engine ({'this tree' if tree == ROOT else tree})"
        COMMANDS[label] = [sys.executable, "-m", "pogc", "check", str(ROOT / "models" / "engine.pog")]
        ENVIRONMENTS[label] = {**os.environ, "PYTHONPATH": str(tree)}
        DIRECTORIES[label] = tree  # run from here, `-m pogc` would import this checkout's pogc whatever the path
        labels.append(label)
    return labels[0], labels[1]


def parser_time(make) -> float:
    times = []
    for _ in range(5):
        start = time.perf_counter()
        make(_BracketPostLexer())
        times.append(time.perf_counter() - start)
    return min(times)


FIRST_PARSE = """
import marshal, sys, time
from lark import Lark
from pogc.source import parser_tables
from pogc.source.syntax import _BracketPostLexer
blob = parser_tables.tables_path().read_bytes()
plugins = parser_tables._PLUGINS if sys.argv[1] == "pogc" else {}
parser = Lark.__new__(Lark)._load(marshal.loads(blob[len(parser_tables._head()):]), postlex=_BracketPostLexer(),
                                  _plugins=plugins)
text = open(sys.argv[2]).read()
start = time.perf_counter()
parser.parse(text)
print(time.perf_counter() - start)
"""


def first_parse(lexer: str) -> float:
    """A new process's first parse of the engine (its scanners compiled then), with lark's lexer or pogc's."""
    found = subprocess.run([sys.executable, "-c", FIRST_PARSE, lexer, str(ROOT / "models" / "engine.pog")],
                           check=True, capture_output=True, text=True)
    return float(found.stdout)


def unit_stages(path: Path) -> tuple[float, float, float]:
    """In this process, best of 20: reading the units (stage 2a), checking them (3b), and the whole compile."""
    from pogc.derivation.unit_check import check_units
    from pogc.semantics.compose import compose
    from pogc.semantics.unit_table import read_units
    from pogc.source.syntax import parse

    text = path.read_text()
    model = pogc.compile_source(text, str(path))
    module = compose(parse(text, str(path)), lambda source, name: parse(source, name), ()).module
    table = read_units(module)

    def best(work, rounds: int = 20) -> float:
        found = []
        for _ in range(rounds):
            start = time.perf_counter()
            work()
            found.append(time.perf_counter() - start)
        return min(found)
    return (best(lambda: read_units(module)), best(lambda: check_units(module, model.graph, table)),
            best(lambda: pogc.compile_source(text, str(path)), 5))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=21)
    parser.add_argument("--against", type=Path, metavar="DIR", help="another checkout to compare with")
    args = parser.parse_args()
    compared = add_comparison(args.against) if args.against else None
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(Path(pogc.__file__).parent)], check=True,
                   stdout=subprocess.DEVNULL)
    times: dict[str, list[float]] = {label: [] for label in COMMANDS}
    for label, command in COMMANDS.items():  # one warm-up each: the file cache
        wall_time(label, command)
    for _ in range(args.rounds):
        for label, command in COMMANDS.items():
            times[label].append(wall_time(label, command))
    print(f"{'process':<30} {'median [s]':>10} {'best [s]':>9}   ({args.rounds} rounds, in turns)")
    for label, found in times.items():
        print(f"{label:<30} {statistics.median(found):>10.3f} {min(found):>9.3f}")
    floor = statistics.median(times["floor: sympy, lark, one sum"])
    frozen = statistics.median(times["floor, heap frozen at exit"])
    for label in ("pogc check models/rlc.pog", "pogc check models/engine.pog"):
        check = statistics.median(times[label])
        print(f"{label}: {check / floor:.2f} x the floor, {1e3 * (check - floor):.0f} ms above it; "
              f"{1e3 * (check - frozen):.0f} ms above the frozen floor (medians)")
    # `pogc check` checks units by default: what that costs, against pogc's own part above the floor
    with_units, without = (statistics.median(times[label]) for label in ("pogc check models/engine.pog",
                                                                          "pogc check --units off engine"))
    print(f"the unit check of models/engine.pog: {1e3 * (with_units - without):.1f} ms, "
          f"{100 * (with_units - without) / (with_units - floor):.1f} % of pogc check's part above the floor "
          "(medians)")
    read, checked, whole = unit_stages(ROOT / "models" / "engine.pog")
    print(f"in this process (best of 20): reading the engine's units {1e3 * read:.1f} ms, checking them "
          f"{1e3 * checked:.1f} ms; the whole compile (units off) {1e3 * whole:.1f} ms")
    if compared:
        mine, theirs = (statistics.median(times[label]) for label in compared)
        print(f"this tree / {args.against}: {mine / theirs:.3f} (medians), {1e3 * (mine - theirs):+.0f} ms")
    print(f"parser: loading the stored tables takes {1e3 * parser_time(parser_tables.load):.1f} ms, building "
          f"them from the grammar {1e3 * parser_time(parser_tables.build):.1f} ms (best of 5)")
    lark_s, ours = (statistics.median(first_parse(lexer) for _ in range(5)) for lexer in ("lark", "pogc"))
    print(f"lexer: a new process's first parse of models/engine.pog takes {1e3 * lark_s:.1f} ms with lark's "
          f"contextual lexer, {1e3 * ours:.1f} ms with pogc's (pogc/source/lexer.py; median of 5)")


if __name__ == "__main__":
    main()
