"""Hostile `.pog` files, and the one question asked of each: does pogc answer it cleanly?

Two sources of cases, both driven by a `random.Random` so that a case is
reproduced from its seed (the long run) or shrunk by hypothesis (the suite):

- `grammar_case` derives a random text from the rules of `grammars/pog.lark`
  (read from lark's compiled grammar, not restated here), with names drawn from
  a small pool so that some references resolve and some models check;
- `mutated_case` takes a model of `models/` or `tests/invalid/` and damages it:
  spans deleted or repeated, lines swapped, numbers replaced by extreme ones,
  tokens and odd characters inserted.

`run_case` compiles the text and, when it compiles, generates every target and
the report; it returns what went wrong (an exception other than `PogError`, an
error without a position), or None.
"""

from __future__ import annotations

import random
import re
import time
import traceback
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FILE = "fuzz.pog"
LIBRARY_ROOT = str(ROOT / "models")  # where the models' imports (`lib/...`) are found

NAMES = ("R", "C", "L", "x", "i", "v", "n", "k", "V", "P_a", "theta", "phi", "K_n", "w", "tau", "a", "b")
KINDS = ("dynamic", "static", "connection", "gyrator", "kinematic")
WORDS = ("state", "across", "through", "positive", "nonnegative", "real", "init", "G", "R", "pi", "t",
         "sin", "sqrt", "ones", "zeros", "eye", "diag", "min", "max", "exp", "log", "abs")
EXTREME_NUMBERS = ("0", "1", "-1", "1e308", "1e-308", "1e400", "1e100000000", "9" * 120, "4300" * 1100,
                   "0.0", "1000", "1001", "100000", "10^9", "10^10^10", "2^1024", "1/0", "0^-1", "1e5")
TOKENS = ("(", ")", "[", "]", "{", "}", ",", ";", ":", "=", "+", "-", "*", "/", "^", "'", "->", "<-", "\n",
          '"', '"""', "#", "\\\n", "for", "in", "range", "chain", "block", "let", "fn", "section", "model",
          "dim", "param", "input", "output", "[Ohm */ x /* ]", '"\\"\\"\\"\\nraise SystemExit(3)\\n"',
          "\x00", "\u202e", "\r", "\t", "é", "𝔵", "\ufeff")


# ---- grammar-based ------------------------------------------------------------

@dataclass(frozen=True)
class _Grammar:
    rules: dict[str, tuple[tuple[str, ...], ...]]  # nonterminal -> its expansions
    literals: dict[str, str]  # terminal -> its fixed text
    cost: dict[str, int]  # nonterminal -> fewest expansions to reach terminals only


@lru_cache(maxsize=1)
def grammar() -> _Grammar:
    from pogc.language.syntax import _parser

    parser, _ = _parser()
    rules: dict[str, list[tuple[str, ...]]] = {}
    for rule in parser.rules:
        rules.setdefault(rule.origin.name, []).append(tuple(s.name for s in rule.expansion))
    literals = {t.name: t.pattern.value for t in parser.terminals if type(t.pattern).__name__ == "PatternStr"}
    cost = {name: 10**6 for name in rules}
    changed = True
    while changed:  # fixed point: the cheapest expansion of each rule
        changed = False
        for name, expansions in rules.items():
            best = min(1 + sum(cost.get(s, 0) for s in expansion) for expansion in expansions)
            if best < cost[name]:
                cost[name], changed = best, True
    return _Grammar({k: tuple(v) for k, v in rules.items()}, literals, cost)


def _terminal(name: str, rng: random.Random, g: _Grammar, previous: str) -> str:
    if name in g.literals:
        return g.literals[name]
    if name == "NAME":
        if previous == ":" and rng.random() < 0.7:
            return rng.choice(KINDS)
        pool = NAMES if rng.random() < 0.8 else WORDS
        return rng.choice(pool)
    if name == "NUMBER":
        return rng.choice(("1", "2", "0.5", "3", "4", "1e-3", "0", "100", "2.5e2", rng.choice(EXTREME_NUMBERS)))
    if name == "STRING":
        return rng.choice(('"doc"', '""', '"""two\nlines"""', '"a \\"quote\\""', '"\\\\n"'))
    if name == "UNIT":
        return rng.choice(("[Ohm]", "[kg*m^2]", "[]", "[Pa]"))
    if name == "_NL":
        return "\n"
    return " "


def grammar_case(rng: random.Random, budget: int = 400) -> str:
    """A random derivation of `start`, cut short (cheapest expansions) once `budget` symbols are spent."""
    g = grammar()
    out: list[str] = []
    stack = ["start"]
    spent = 0
    while stack:
        symbol = stack.pop()
        if symbol in g.rules:
            expansions = g.rules[symbol]
            spent += 1
            if spent > budget:
                expansion = min(expansions, key=lambda e: sum(g.cost.get(s, 0) for s in e))
            else:
                # repetition helpers (`x*`, `x+`) recurse on themselves: lean towards longer lists
                longer = [e for e in expansions if symbol in e] if symbol.startswith("__") else []
                expansion = rng.choice(longer if longer and rng.random() < 0.7 else expansions)
            stack.extend(reversed(expansion))
        else:
            out.append(_terminal(symbol, rng, g, out[-1] if out else ""))
    return " ".join(out).replace(" \n ", "\n").replace("\n ", "\n")


# ---- mutations ----------------------------------------------------------------

# Models whose every target takes longer to generate than a case's budget (the full engine: about 10 s of
# sympy's cse over its laws); its own tests cover it, and mutations of the others reach the same code.
HEAVY = frozenset({"engine_full.pog"})


@lru_cache(maxsize=2)
def seeds(valid: bool | None = None) -> tuple[str, ...]:
    """The models to mutate: those of models/ (valid, less the heavy ones), of tests/invalid/, or both (None)."""
    paths = []
    if valid in (True, None):
        paths += [p for p in sorted((ROOT / "models").glob("*.pog")) if p.name not in HEAVY]
    if valid in (False, None):
        paths += sorted((ROOT / "tests" / "invalid").glob("*.pog"))
    return tuple(p.read_text(encoding="utf-8") for p in paths)


_NUMBER = re.compile(r"(?<![A-Za-z_0-9.])[0-9]+(\.[0-9]*)?([eE][+-]?[0-9]+)?")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _mutate(text: str, rng: random.Random) -> str:
    if not text:
        return rng.choice(TOKENS)
    at = rng.randrange(len(text) + 1)
    choice = rng.randrange(9)
    if choice == 0:  # delete a span
        return text[:at] + text[at + rng.randint(1, 40):]
    if choice == 1:  # repeat a span
        piece = text[at:at + rng.randint(1, 80)]
        return text[:at] + piece * rng.randint(2, 4) + text[at:]
    if choice == 2:  # insert a token
        return text[:at] + rng.choice(TOKENS) + text[at:]
    if choice == 3:  # an extreme number in place of a number
        numbers = list(_NUMBER.finditer(text))
        if numbers:
            m = rng.choice(numbers)
            return text[:m.start()] + rng.choice(EXTREME_NUMBERS) + text[m.end():]
    if choice == 4:  # swap two lines
        lines = text.split("\n")
        a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
        lines[a], lines[b] = lines[b], lines[a]
        return "\n".join(lines)
    if choice == 5:  # one name in place of another
        names = list(_NAME.finditer(text))
        if names:
            m = rng.choice(names)
            return text[:m.start()] + rng.choice(NAMES + KINDS + WORDS) + text[m.end():]
    if choice == 6:  # a line of another model
        other = rng.choice(seeds()).split("\n")
        lines = text.split("\n")
        lines.insert(rng.randrange(len(lines) + 1), rng.choice(other))
        return "\n".join(lines)
    if choice == 7:  # truncate
        return text[:at]
    return text[:at] + chr(rng.randrange(1, 0x3000)) + text[at:]  # any character


def mutated_case(rng: random.Random) -> str:
    text = rng.choice(seeds(valid=rng.random() < 0.7))  # mostly valid models: the damage then reaches deeper
    for _ in range(rng.choice((1, 1, 1, 2, 2, 3, 4))):
        text = _mutate(text, rng)
    return text


def case(rng: random.Random) -> str:
    return grammar_case(rng) if rng.random() < 0.35 else mutated_case(rng)


# ---- the question -------------------------------------------------------------

@dataclass(frozen=True)
class Outcome:
    verdict: str  # "ok", "error" (a clean PogError) or "crash"
    seconds: float
    detail: str = ""  # for a crash: the traceback or the unpositioned diagnostic


def _positioned(error, text: str) -> str:
    """Empty if every diagnostic points into the file; else which one does not."""
    lines = text.count("\n") + 2
    for d in error.diagnostics:
        if d.span is not None and d.span.file.startswith("models/lib/") and d.span.line >= 1:
            continue  # in a library file the model imports (the engine's elements): positioned there
        if d.span is None or d.span.file != FILE or not 1 <= d.span.line <= lines or d.span.column < 1:
            return f"unpositioned diagnostic: {d.code} {d.message} at {d.span}"
    return ""


def run_case(text: str, generate: bool = True, simulate: tuple[str, ...] = ()) -> Outcome:
    """Compile; if that works, generate every target and the report, and run the given simulators briefly."""
    import pogc

    start = time.monotonic()
    try:
        model = pogc.compile_source(text, FILE, search_path=(LIBRARY_ROOT,))  # the engine imports models/lib
        if generate:
            pogc.generate(model, ["all"])
            pogc.analyse(model)
    except pogc.PogError as error:
        problem = _positioned(error, text)
        return Outcome("crash" if problem else "error", time.monotonic() - start, problem)
    except Exception:  # noqa: BLE001 - any other exception is exactly what is being looked for
        return Outcome("crash", time.monotonic() - start, traceback.format_exc())
    for target in simulate:
        try:
            pogc.simulate(model, target, 1e-3, 1e-4, "midpoint")
        except pogc.PogError as error:
            # a run may fail (P510: it blew up; P507: a singular step), but pogc's own C must compile
            rejected = any("compiler rejected" in d.message for d in error.diagnostics)
            return Outcome("crash" if rejected else "error", time.monotonic() - start,
                           error.render_short() if rejected else "")
        except Exception:  # noqa: BLE001
            return Outcome("crash", time.monotonic() - start, traceback.format_exc())
    return Outcome("ok", time.monotonic() - start)

