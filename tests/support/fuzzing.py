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
from functools import cache, lru_cache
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
    from pogc.source.syntax import _parser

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
        return rng.choice(("[ohm]", "[kg*m^2]", "[]", "[Pa]"))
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


def same_state_space(a, b) -> bool:
    """Two compiled models with the same L, A, B, C, D, initial state and right-hand side."""
    return all(getattr(a, m) == getattr(b, m) for m in ("L", "A", "B", "C", "D")) and \
        a.z_initial == b.z_initial and a.space.rows == b.space.rows


def formatting_problem(text: str, model=None) -> str:
    """What is wrong with `pogc fmt` on a text that parses ("" if nothing): it must not fail, must be
    idempotent, and the formatted model (when `model`, the text's, compiled) must derive the same state space."""
    import pogc
    from pogc.source.formatter import format_source

    try:
        formatted = format_source(text, FILE)
        if format_source(formatted, FILE) != formatted:
            return "pogc fmt is not idempotent on this text"
        if model is not None and not same_state_space(
                model, pogc.compile_source(formatted, FILE, search_path=(LIBRARY_ROOT,))):
            return "the formatted text derives another state space"
    except Exception:  # noqa: BLE001 - a PogError too: the text parsed, so fmt has no error to report
        return traceback.format_exc()
    return ""


def run_case(text: str, generate: bool = True, simulate: tuple[str, ...] = ()) -> Outcome:
    """Compile; if that works, generate every target and the report, and run the given simulators briefly."""
    import pogc

    start = time.monotonic()
    try:
        model = pogc.compile_source(text, FILE, search_path=(LIBRARY_ROOT,))  # the engine imports models/lib
        problem = formatting_problem(text, model)
        if problem:
            return Outcome("crash", time.monotonic() - start, problem)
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



# ---- command lines and the API's overrides -----------------------------------------------------------
#
# The other inputs a user hands pogc: a command line (any command's options, drawn from the commands'
# own parsers, with hostile values) and keyword overrides of `pogc.load`.  The question is the same:
# a clean answer (exit 0, 1 or 2 with pogc's own message; a result or a PogError) and nothing else —
# no traceback, no raw control character on the terminal, no process started from a value.

OPTION_MODELS = ("rlc.pog", "msd.pog", "dc_motor.pog", "tank_orifice.pog", "ladder.pog")
HOSTILE_VALUES = (
    "0", "1", "-1", "2", "1e-3", "1e-4", "0.5", "3", "1e308", "-1e308", "1e-320", "1e400", "nan", "inf", "-inf",
    "9" * 400, "0x10", "1_000", "١", "", " ", "=", "==", ",", ":", "x=", "=1", "R=", "R=1", "V=1", "c=0.5", "n=3",
    "N=2", "x.y=1", "R=nan", "R=1e999", "n=1e9", "N=-1", "c=0:1:1000000000", "c=0.1:1:5", "k=1,2,3",
    "k=normal(4,0.4)", "k=uniform(1,0)", "k=lognormal(1,1e308)", "max:v", "final:i", "ptp:nothing", "mean:",
    "V=step(0.001,0,1)", "V=pwl(0:1, 1e308:2)", "V=pwl(1:0, 0:1)", "V=ramp(1,0,0,1)", "V=noise(1,1,0,1)",
    "V=noise(1,1e308,1e-300,1)", "V=csv(/dev/zero)", "V=csv(/proc/self/environ, 2)", "V=csv(/etc/passwd)",
    "/dev/zero", "/dev/null", "/proc/self/environ", "/etc/passwd", "-", "a" * 5000, "\x1b]0;TITLE\x07",
    "\x1b[2J", "\u202e", "\x00", "dimension=1", "steps=1", "runs=0", "states=-1", "bogus=3", "theta=4*pi",
    "theta=pi", "theta=0", "equilibrium", "initial", "__import__('os').system('echo pwned')",
    "$(echo pwned)", "1; echo pwned", "`echo pwned`", "{'i': 1}", "[1, 2]",
)
# Not drawn: a cluster's address (a network), the process count (set to 1 below), help (its text is
# tested elsewhere), the import path and root (the trust tests' own subject, tests/test_trust.py).
SKIPPED_OPTIONS = frozenset({"--scheduler", "--workers", "--help", "-h", "--path", "--root"})
# `pogc lsp` serves its standard input until the client closes it (in this process: the test runner's);
# tests/test_lsp.py drives it over a pipe, hostile models included
SKIPPED_COMMANDS = frozenset({"lsp"})


def _command_options() -> dict[str, list[tuple[str, bool, tuple[str, ...] | None]]]:
    """Each command's options as (flag, takes a value, its choices), read from the command's own parser."""
    from pogc.front import cli, commands

    found = {}
    for name, info in commands.COMMANDS.items():
        if name in SKIPPED_COMMANDS:
            continue
        parser = cli.build_parser(info, commands.load(info.module))
        sub = next(a for a in parser._actions if a.dest == "command").choices[name]
        found[name] = [(action.option_strings[-1], action.nargs != 0,
                        tuple(action.choices) if action.choices else None)
                       for action in sub._actions if action.option_strings
                       and not SKIPPED_OPTIONS & set(action.option_strings)]
    return found


@lru_cache(maxsize=1)
def command_options() -> dict[str, list[tuple[str, bool, tuple[str, ...] | None]]]:
    return _command_options()


def _value(rng: random.Random, choices: tuple[str, ...] | None, outputs: str) -> str:
    if choices and rng.random() < 0.6:
        return rng.choice(choices)
    if rng.random() < 0.1:
        return rng.choice((f"{outputs}/out.csv", f"{outputs}/out.png", f"{outputs}/report.html", f"{outputs}/x.svg",
                           f"{outputs}/fit.pog", f"{outputs}/table.parquet", outputs, "/dev/full",
                           f"{outputs}/missing/x.csv"))
    return rng.choice(HOSTILE_VALUES)


def option_case(rng: random.Random, outputs: str = "OUT") -> list[str]:
    """A command line: a command, a shipped model, a few of the command's options with hostile values (a
    simulation's grid small, so that most cases run).  `outputs` is the directory output options point into:
    a case never names a file outside it but devices."""
    command = rng.choice(sorted(command_options()))
    argv = [command, str(ROOT / "models" / rng.choice(OPTION_MODELS))]
    if command == "fmt":  # it rewrites its input: a shipped model is only ever checked
        argv.append("--check")
    if command in ("reduce", "invert"):  # they write beside their input by default: never into models/
        argv += ["-o", f"{outputs}/operated.pog"]
    if command in ("simulate", "sweep", "fit", "report"):
        if rng.random() < 0.8:
            argv += ["--t-end", rng.choice(("0.01", "0.1", "1")), "--dt", rng.choice(("1e-3", "1e-2", "1e-4"))]
        if command == "report" and rng.random() < 0.5:
            argv.append("--simulate")
    options = command_options()[command]
    for _ in range(rng.randrange(0, 5)):
        flag, takes_value, choices = rng.choice(options)
        argv.append(flag)
        if takes_value:
            argv.append(_value(rng, choices, outputs))
    if rng.random() < 0.1:
        argv.insert(rng.randrange(1, len(argv) + 1), rng.choice(HOSTILE_VALUES))  # a stray argument
    # the work of one case stays small whatever the options asked for: these come last, so they win (and a
    # sweep runs in this process: a pool of fresh interpreters per case would measure their start-up)
    bounds = ["--limit", "steps=20000", "--limit", "runs=50", "--limit", "run-memory=50000000"]
    return argv + bounds + (["--workers", "1"] if command == "sweep" else [])


_STARTED_EVENTS = ("os.system", "os.exec", "os.posix_spawn", "os.spawn", "subprocess.Popen", "pty.spawn")
_started: list[str] = []
_watching = False


def _watch_processes() -> None:
    """An audit hook (once per process) that records every process started; a case may start only pogc's own
    C compiler.  A hook cannot be removed, so it only records."""
    global _watching
    if _watching:
        return
    import sys

    def hook(event: str, args) -> None:
        if event.startswith(_STARTED_EVENTS):
            _started.append(f"{event} {args!r}"[:300])

    sys.addaudithook(hook)
    _watching = True


def _compiler_only(started: list[str]) -> str:
    """Empty when every process started was the C compiler pogc runs; else the first other one."""
    import shutil

    compilers = {name for name in ("cc", "gcc", "clang") if shutil.which(name)}
    compilers |= {shutil.which(name) for name in compilers}
    for entry in started:
        if not any(f"'{compiler}'" in entry or f"b'{compiler}'" in entry for compiler in compilers if compiler):
            return entry
    return ""


def run_option_case(argv: list[str], outputs: str) -> Outcome:
    """Run `pogc ARGV` in this process, in the directory `outputs`; what it printed must be pogc's answer."""
    import contextlib
    import io
    import os

    import pogc.front.cli

    _watch_processes()
    argv = [arg.replace("OUT", outputs) for arg in argv]
    out, err = io.StringIO(), io.StringIO()
    start = time.monotonic()
    here = os.getcwd()
    del _started[:]
    try:
        os.chdir(outputs)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = pogc.front.cli.main(argv)
            except SystemExit as stop:  # argparse: --help (0) or a usage error (2)
                status = stop.code if isinstance(stop.code, int) else 2
    except Exception:  # noqa: BLE001 - anything but an exit status is what is looked for
        return Outcome("crash", time.monotonic() - start, traceback.format_exc())
    finally:
        os.chdir(here)
    seconds = time.monotonic() - start
    text = err.getvalue()
    if status not in (0, 1, 2):
        return Outcome("crash", seconds, f"exit status {status}: {text[-2000:]}")
    if "Traceback" in text or any(c in text for c in "\x1b\x07\x00\u202e"):
        return Outcome("crash", seconds, f"not pogc's own answer on stderr: {text[-2000:]!r}")
    if status == 2 and not ("error[" in text or "error:" in text or '"code": "P' in text):
        return Outcome("crash", seconds, f"exit 2 without an error message: {text[-2000:]!r}")
    started = _compiler_only(_started)
    if started:
        return Outcome("crash", seconds, f"a process other than the C compiler was started: {started}")
    return Outcome("error" if status == 2 else "ok", seconds)


OVERRIDE_VALUES: tuple = (
    0, 1, -1, 3, 10**9, 10**400, 2**1024, 0.5, 1e308, -1e308, 5e-324, float("nan"), float("inf"), float("-inf"),
    True, False, None, "", "1", "2.5", "nan", "1e999", "__import__('os').system('echo pwned') or 3",
    "exec('raise SystemExit(9)')", "lambda: 1", "x", "R", "1/0", "10^10^10", "9" * 500, b"1", [1, 2], (3,), {"a": 1},
    object(), complex(1, 1), 1j, range(3), slice(1), Ellipsis, type, print, "\x1b[2J",
)


def override_case(rng: random.Random) -> tuple[str, dict]:
    """A shipped model and keyword overrides of `pogc.load`: names of the model's (or not), hostile values."""
    from fractions import Fraction

    model = rng.choice(OPTION_MODELS)
    names = ("R", "L", "C", "V", "c", "k", "m", "n", "N", "A", "theta", "x", "i.L", "cell.R", "__class__", "",
             "1", "a-b", "R" * 300)
    overrides = {}
    for _ in range(rng.randrange(1, 4)):
        value = rng.choice(OVERRIDE_VALUES + (Fraction(rng.randrange(-10, 10), rng.randrange(1, 9)),))
        own = _declared_names(model)
        overrides[rng.choice(own) if own and rng.random() < 0.7 else rng.choice(names)] = value
    return model, overrides


@cache
def _declared_names(model: str) -> tuple[str, ...]:
    """The dims, params and inputs a shipped model declares (what an override may name)."""
    names = re.findall(r"^\s*(?:dim|param|input)\s+([A-Za-z_][A-Za-z0-9_]*)", (ROOT / "models" / model).read_text(),
                       flags=re.M)
    return tuple(names)


def run_override_case(model: str, overrides: dict) -> Outcome:
    """`pogc.load(model, **overrides)`, then the state space as JSON: a result or a PogError, nothing run."""
    import pogc
    from pogc.targets.state_space import to_json

    _watch_processes()
    del _started[:]
    start = time.monotonic()
    try:
        to_json(pogc.load(ROOT / "models" / model, **overrides))
    except pogc.PogError:
        verdict = "error"
    except Exception:  # noqa: BLE001
        return Outcome("crash", time.monotonic() - start, traceback.format_exc())
    else:
        verdict = "ok"
    if _started:
        return Outcome("crash", time.monotonic() - start, f"a process was started: {_started[0]}")
    return Outcome(verdict, time.monotonic() - start)


# ---- netlists and POG Modeler schemes ----------------------------------------------------------------
#
# `pogc import`'s input is untrusted as a model is: a mutated corpus netlist or scheme must give an import,
# or one PogError positioned in the file (or, for a circuit that is not a POG, in the `.pog` it became),
# within its time and memory — never a traceback.

NETLIST_CORPUS = ROOT / "tests" / "netlists"
NETLIST_TOKENS = (".subckt s a b", ".ends", "X1 a b s", "X1 a b s L=1", ".param R=1k", "{", "}", "{R*2}", "'",
                  "K1 L1 L2 0.5", "PULSE(0 1 0 1n 1n 1 2)", "PULSE(0 1 0 0 0 1e-300 1e-300)", "SIN(0 1 1e12)",
                  "PWL(0 0 1 1 1 2)", "+", "*", ";", "$ ", "(", ")", "=", "1e999meg", "1e-999", "9" * 80, "µ",
                  ".include \"../../etc/passwd\"", ".include \"parts.lib\"", ".tran 1u 1m uic", ".tran 1e-300 1",
                  ".end", ".control", ".model d D", "E1 a 0 b 0 1", "D1 a 0 d", "IC=", "gnd", "0", "\x00",
                  "\x1b[31m", "--, a, b", "CB, [1; 2], [0; 0], Kn, F2=K*F1", "eC, 1, 0, Kn, C=1, En, v=0", "**",
                  "Kn, -R=1", "En, [a; b]", "mM, 1, 0, Kn, m=1e400", "%")


@cache
def netlist_seeds() -> tuple[tuple[str, str], ...]:
    paths = sorted([*NETLIST_CORPUS.glob("*.cir"), *NETLIST_CORPUS.glob("*.txt")])
    return tuple((p.suffix, p.read_bytes().decode("latin-1")) for p in paths)


def netlist_case(rng: random.Random) -> tuple[str, str]:
    suffix, text = rng.choice(netlist_seeds())
    for _ in range(rng.choice((1, 1, 2, 3, 5))):
        at = rng.randrange(len(text) + 1)
        choice = rng.randrange(6)
        if choice == 0:
            text = text[:at] + rng.choice(NETLIST_TOKENS) + text[at:]
        elif choice == 1:
            text = text[:at] + "\n" + rng.choice(NETLIST_TOKENS) + " " + rng.choice(NETLIST_TOKENS) + text[at:]
        elif choice == 2:
            text = text[:at] + text[at + rng.randint(1, 30):]
        elif choice == 3:
            piece = text[at:at + rng.randint(1, 60)]
            text = text[:at] + piece * rng.randint(2, 5) + text[at:]
        elif choice == 4:
            lines = text.split("\n")
            a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[a], lines[b] = lines[b], lines[a]
            text = "\n".join(lines)
        else:
            text = text[:at] + chr(rng.randrange(1, 0x3000)) + text[at:]
    return suffix, text


def run_netlist_case(suffix: str, text: str) -> Outcome:
    """Import the text (from a scratch folder that holds the corpus's library) and compile what it became."""
    import shutil
    import tempfile

    import pogc
    from pogc.importing.load import import_file

    start = time.monotonic()
    folder = Path(tempfile.mkdtemp(prefix="pogc-netlist-"))
    try:
        for library in NETLIST_CORPUS.glob("*.lib"):
            shutil.copy(library, folder / library.name)
        path = folder / f"case{suffix}"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        try:
            imported = import_file(path, "pog-modeler" if suffix == ".txt" else "spice")
            pogc.compile_source(imported.text, "case.pog")
        except pogc.PogError as error:
            for d in error.diagnostics:
                inside = d.span is not None and d.span.line >= 1 and d.span.column >= 1 and (
                    d.span.file.endswith(("case" + suffix, "parts.lib")) or d.span.file == "case.pog")
                if not inside and d.code not in ("P501", "P601", "P211"):  # a file's own problems have no line
                    return Outcome("crash", time.monotonic() - start, f"unpositioned: {d.code} {d.message} {d.span}")
            return Outcome("error", time.monotonic() - start)
        except Exception:  # noqa: BLE001 - any other exception is exactly what is being looked for
            return Outcome("crash", time.monotonic() - start, traceback.format_exc())
        return Outcome("ok", time.monotonic() - start)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


KINDS_OF_TEN = ("overrides", "netlist", "frames", "units", "cards")  # the tenth of the seeds, shared five ways


def kind_of(seed: int) -> str:
    """What case `seed` is: a model text (7 in 10), a command line (2 in 10), or one of the other surfaces (1 in 50
    each): overrides, a netlist or scheme, language-server frames, a unit string, a damaged run card."""
    tens = seed % 10
    if tens < 7:
        return "model"
    if tens < 9:
        return "options"
    return KINDS_OF_TEN[(seed // 10) % len(KINDS_OF_TEN)]


def any_case(seed: int) -> tuple[str, object]:
    """Case `seed` of the long run, of the kind `kind_of(seed)` says."""
    from support import fuzzing_surfaces as surfaces

    rng = random.Random(seed)
    kind = kind_of(seed)
    drawn = {"model": case, "options": option_case, "overrides": override_case, "netlist": netlist_case,
             "frames": surfaces.frames_case, "units": surfaces.units_case, "cards": surfaces.cards_case}[kind]
    return kind, drawn(rng)
