"""A structural guard against accidental quadratic loops: work is counted, not timed.

Compiling and printing a ladder of 2N states must make at most a little more
than twice the Python function calls of a ladder of N states.  A loop over all
entries of a sparse matrix, a list rebuilt on every access or a linear search
per element makes the ratio tend to 4; sympy's global term ordering of a sum
of N terms did too.  (Timings are in `bench/derive_ladder.py`, not here.)
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp
from support.networks import lc_ladder, rc_ladder

import pogc
from pogc.targets import codegen, state_space

POGC = str(Path(pogc.__file__).parent)
ROOT = Path(__file__).resolve().parent.parent
HERE = __file__


def _counted(work, counts) -> int:
    """How many profiler events `counts(frame, event)` accepts while `work()` runs, from a cleared sympy
    cache (the same cache state at every size)."""
    count = 0

    def profile(frame, event, arg):
        nonlocal count
        if counts(frame, event):
            count += 1

    sp.core.cache.clear_cache()
    sys.setprofile(profile)
    try:
        work()
    finally:
        sys.setprofile(None)
    return count


def _calls(work) -> int:
    """Calls of pogc's functions, and of builtins from them (a dict look-up in a loop counts).

    sympy's own calls are left out: their number depends on how much its cache
    holds, which changes with the size of the model but is not pogc's work.
    """
    return _counted(work, lambda frame, event: event in ("call", "c_call")
                    and frame.f_code.co_filename.startswith((POGC, HERE)))


def _share(c1: float, c2: float, c4: float, n: int) -> float:
    """Counts at n, 2n, 4n fitted as a*N + b*N**2: the share b*N/a the quadratic term would have at SCALE.

    c(4n) - 3 c(2n) + 2 c(n) = 6 b n**2 exactly for such a count (an N log N
    term adds only a multiple of n), so b is isolated from the linear work.
    """
    b = (c4 - 3 * c2 + 2 * c1) / (6 * n * n)
    a = max((c1 - b * n * n) / n, 1.0)
    return b * SCALE / a


def _compile_and_print(source: str) -> None:
    model = pogc.compile_source(source, "ladder.pog")
    state_space.to_text(model)
    state_space.to_json(model)
    state_space.to_latex(model)
    codegen.specs_for(model, "c", "numpy", "python")


SCALE = 10_000  # states: the size the performance goals are set for


def _quadratic_share(ladder, n: int, work=_compile_and_print) -> float:
    """The quadratic share (`_share`) of pogc's calls in `work` of ladders of n, 2n and 4n states."""
    c1, c2, c4 = (_calls(lambda: work(ladder(k * n))) for k in (1, 2, 4))
    return _share(c1, c2, c4, n)


def test_an_lc_ladder_costs_linear_work_in_its_states():
    _compile_and_print(lc_ladder(4))  # the parser's tables, built once per process, are not counted
    assert _quadratic_share(lc_ladder, 50) < 0.1


def test_an_rc_ladder_of_static_blocks_costs_linear_work():
    _compile_and_print(rc_ladder(4))
    assert _quadratic_share(rc_ladder, 25) < 0.1


SYMPY = str(Path(sp.__file__).parent)


def _equalities(work) -> int:
    """Calls of sympy's `__eq__`, from anywhere: what `symbol in a_list` costs, which no pogc call shows (#50)."""
    return _counted(work, lambda frame, event: event == "call" and frame.f_code.co_name == "__eq__"
                    and frame.f_code.co_filename.startswith(SYMPY))


def _from_cleared_caches() -> None:
    """sympy's cache and pogc's of sympy values emptied: a compile that found a negation an earlier one cached
    holds that compile's symbols, equal to its own but not the same objects, which sympy then compares
    deeper; the count of each size would depend on what ran before it."""
    from pogc.derivation import derive
    from pogc.semantics import expressions

    sp.core.cache.clear_cache()
    derive._negative.cache_clear()
    expressions._DEPTHS.clear()


def _quadratic_equalities(ladder, n: int, write) -> float:
    """The quadratic share (`_share`) of sympy's equality tests made by one writer, the model compiled
    outside the count, each size from cleared caches."""
    counts = []
    for k in (1, 2, 4):
        _from_cleared_caches()
        model = pogc.compile_source(ladder(k * n), "ladder.pog")
        counts.append(_equalities(lambda: write(model)))
    return _share(*counts, n)


def _every_target(model) -> None:
    from pogc.targets import generate
    generate(model, ["all"])


def _report(model) -> None:
    from pogc.report.view import render_report
    render_report(pogc.analyse(model), "html", "pogc report")


WRITERS = {"json": state_space.to_json, "text": state_space.to_text, "latex": state_space.to_latex,
           "every target": _every_target, "report": _report, "scheme": lambda model: pogc.scheme(model)}
# The report showed dense matrices (its HTML tables of N x N cells, the linearisation's Jacobians, L's inverse):
# a quadratic share of about 250 at 10 000 states, until it read a linear model's matrices by their nonzero
# entries and listed a large one's (#50).  None is dense now; a writer that is again goes here, marked strict.
DENSE: set[str] = set()


@pytest.mark.parametrize("writer", [pytest.param(name, marks=pytest.mark.xfail(
    strict=True, reason="the report prints dense matrices (#50)")) if name in DENSE else name
    for name in sorted(WRITERS)])
def test_every_writer_makes_linear_equality_tests(writer):
    """Each output format, counted by sympy's equality tests at N, 2N, 4N states: the JSON symbol table's
    `symbol in symbols` on a list was 32 million of them at 3 200 states (#50), a quadratic share of 2 800 at
    10 000 states here; the linear writers measure -0.03 to 0 at 50, 100 and 200 states.  The counts move with
    the names' lengths too (sympy compares names as it sorts): at 40, 80 and 160 states the report measures
    1.09, at 25, 50 and 100 states 3.0, from a few hundred comparisons.  The bound is 1: a quadratic term at
    most the linear work at 10 000 states."""
    assert _quadratic_equalities(lc_ladder, 50, WRITERS[writer]) < 1


def test_the_equality_guard_catches_a_linear_search_per_symbol():
    def quadratic(model) -> None:
        symbols = list(model.z)
        for symbol in symbols:
            assert symbol in symbols

    assert _quadratic_equalities(lc_ladder, 50, quadratic) > 1


def test_the_guard_catches_a_quadratic_loop():
    """One dictionary look-up for every column of every row, as `equations()` walked them, is caught."""
    def quadratic(source: str) -> None:
        model = pogc.compile_source(source, "ladder.pog")
        n = len(model.states)
        rows = model.sparse("A").entries
        for i in range(n):
            for j in range(n):
                rows.get((i, j), 0)

    assert _quadratic_share(lc_ladder, 50, quadratic) > 1


HEAVY_LIBRARIES = {"numpy", "scipy", "matplotlib", "jinja2", "pandas"}


@pytest.mark.parametrize("command", [["check", "models/engine.pog"], ["derive", "models/engine.pog"]])
def test_checking_and_deriving_import_no_numerical_or_template_library(command, tmp_path):
    """Start-up guard (#11): what `pogc check` and `pogc derive` import is sympy's and lark's floor and pogc;
    NumPy, SciPy, matplotlib and jinja2 only where a simulation, a plot or a template needs them.

    In a cache of its own, warmed by one run, with another install's unit stores planted beside this one's (a
    second virtual environment on the machine, #48): they are not this install's, so they change nothing."""
    import json

    env = {**os.environ, "POGC_CACHE_DIR": str(tmp_path / "cache")}
    probe = ("import contextlib, io, sys\nimport pogc.front.cli\n"
             "with contextlib.redirect_stdout(io.StringIO()):\n"
             f"    status = pogc.front.cli.main({command!r})\n"
             "print(status, sorted({name.split('.')[0] for name in sys.modules}))")
    subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, check=True, env=env)
    foreign = {"version": 1, "pint": "/elsewhere/venv/site-packages/pint|__init__.py:1:2", "units": {}}
    for name in ("units.json", "units-0123456789abcdef01234567.json"):
        (tmp_path / "cache" / name).write_text(json.dumps(foreign))
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, check=True,
                          env=env)
    status, loaded = done.stdout.split(" ", 1)
    assert status == "0"
    assert "sympy" in loaded and "lark" in loaded  # the probe sees the imports
    assert not HEAVY_LIBRARIES & set(ast.literal_eval(loaded))


def test_compiling_and_generating_c_clears_no_sympy_cache(monkeypatch):
    """`sympy.evaluate(False)` clears every sympy cache on entry and exit: once per state, it made the composed
    ladder grow faster than the flat one (#29).  The count of clears is the same at every size: none."""
    import sympy.core.parameters as parameters

    from pogc.targets import render

    clears = []
    original = parameters.clear_cache
    monkeypatch.setattr(parameters, "clear_cache", lambda: (clears.append(1), original()))
    counts = []
    for n in (4, 16):
        clears.clear()
        render(pogc.load(ROOT / "models/ladder.pog", N=n), "c")
        counts.append(len(clears))
    assert counts == [0, 0], counts


def test_a_substitution_costs_its_expression_not_the_table(monkeypatch):
    """`substitute` is called once per state with the model's whole starting point: a copy (or a sympify) of
    the table per call made the composed ladder quadratic (bench/derive_ladder.py --composed, #29)."""
    from pogc.semantics import expressions

    x = sp.Symbol("x")
    calls = []
    real = sp.sympify
    monkeypatch.setattr(expressions.sp, "sympify", lambda value, *a, **k: (calls.append(1), real(value, *a, **k))[1])
    counts = []
    for size in (10, 10_000):
        table = {x: sp.Integer(2), **{sp.Symbol(f"y{k}"): sp.Integer(k) for k in range(size)}}
        calls.clear()
        assert expressions.substitute(x ** 2 + 1, table) == 5
        counts.append(len(calls))
    assert counts[0] == counts[1], counts
