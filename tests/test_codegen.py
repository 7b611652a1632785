"""The simulators' common subexpression elimination and printing (pogc/targets/codegen.py).

The generated code is checked the way it runs: the Python text of the
temporaries and results is executed in order, for random expressions, and
compared with sympy's own value of each expression.  A temporary read before
it is set is a NameError there (and a C compiler's error in the simulators'
tests, which build with -Werror, as is a temporary never read).
"""

from __future__ import annotations

import math

import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from pogc.targets import codegen

SYMBOLS = sp.symbols("a b c x y", positive=True)
VALUES = dict(zip(SYMBOLS, (0.7, 1.3, 2.1, 0.45, 1.9)))
MAPPING = {symbol: f"v[{k}]" for k, symbol in enumerate(SYMBOLS)}


def _leaf():
    return st.one_of(st.sampled_from(SYMBOLS), st.integers(-3, 3).map(sp.Integer),
                     st.sampled_from([sp.Rational(1, 2), sp.Rational(-3, 4), sp.pi]))


def _grow(children):
    pair = st.tuples(children, children)
    return st.one_of(
        pair.map(lambda p: p[0] + p[1]), pair.map(lambda p: p[0] * p[1]), pair.map(lambda p: p[0] - 2 * p[1]),
        pair.map(lambda p: p[0] / (1 + p[1] ** 2)), children.map(sp.sin), children.map(sp.cos),
        children.map(lambda e: sp.sqrt(1 + e ** 2)), children.map(lambda e: 1 / sp.sqrt(2 + sp.sin(e))),
        children.map(lambda e: e ** 3),
        pair.map(lambda p: sp.Piecewise((p[0], p[1] > 0), (-p[0], True))))


EXPRESSIONS = st.recursive(_leaf(), _grow, max_leaves=12)


def _run_python(expressions: list) -> list[float]:
    block = codegen._reduce(expressions, lambda e: e)
    code = codegen._print(block, "python", MAPPING)
    namespace: dict = {"math": math, "v": [VALUES[s] for s in SYMBOLS]}
    for name, value in code.temporaries:
        namespace[name] = eval(value, namespace)  # noqa: S307 (pogc's own output, in a test)
    return [eval(text, namespace) for text in code.results]  # noqa: S307


def _ill_conditioned(expression) -> bool:
    """A periodic function of an argument so large that its double rounds away the period's digits."""
    trig = expression.atoms(sp.sin, sp.cos, sp.tan)
    return any(abs(float(sp.sympify(f.args[0]).subs(VALUES).evalf(30))) > 1e6 for f in trig)


def _value(expression) -> float:
    return float(sp.sympify(expression).subs(VALUES).evalf(30))


@settings(max_examples=150, deadline=None)
@given(st.lists(EXPRESSIONS, min_size=1, max_size=6))
def test_the_printed_code_computes_each_expression(expressions):
    # reuse pieces across the list so that there is something to share
    expressions = expressions + [e * expressions[0] for e in expressions[1:]]
    for printed, expression in zip(_run_python(expressions), expressions):
        if _ill_conditioned(expression):
            continue  # cos(pi**27): a double holds the argument to 1e-3, so no printing of it agrees to 1e-9
        expected = _value(expression)
        assert math.isclose(printed, expected, rel_tol=1e-9, abs_tol=1e-9 * (1 + abs(expected))), expression


def test_products_that_share_factors_share_their_product():
    a, b, c, x, y = SYMBOLS
    block = codegen._reduce([a * b * c * x, a * b * c * y, 2 * a * b * c], lambda e: e)
    assert [value for _, value in block.temporaries] == [a * b * c]
    code = codegen._print(block, "python", MAPPING)
    assert code.temporaries == (("_c0", "v[0]*v[1]*v[2]"),)
    assert all("_c0" in text for text in code.results), code.results


def test_a_shared_sum_inside_a_scaled_product_is_still_found():
    """`2*(a + b)` printed from its parts would be spread into `2*a + 2*b`, where the shared `a + b` is lost."""
    a, b, c, x, y = SYMBOLS
    total = a + b
    block = codegen._reduce([sp.sin(total) * x, sp.Mul(2, total, c, x), sp.Mul(2, total, c, y)], lambda e: e)
    code = codegen._print(block, "python", MAPPING)
    shared = {value: name for name, value in code.temporaries}
    assert "v[0] + v[1]" in shared
    assert all("v[0] + v[1]" not in text for text in code.results)


def test_a_temporary_is_used_only_after_it_is_set():
    """x**-2 is printed over x**2: a rebuilt node that is also named, later, must not be read before it is set."""
    a, b, c, x, y = SYMBOLS
    expressions = [a / x ** 2, b / x ** 2, sp.sin(x ** 2) + x ** 2]
    for printed, expression in zip(_run_python(expressions), expressions):  # a NameError if read before set
        assert math.isclose(printed, _value(expression), rel_tol=1e-12)


def test_the_c_printer_writes_a_shared_inverse_square_root_as_a_quotient():
    a, b, c, x, y = SYMBOLS
    shared = 1 / sp.sqrt(a - b)
    block = codegen._reduce([x * shared, y * shared], lambda e: e)
    code = codegen._print(block, "c", MAPPING)
    assert code.temporaries == (("_c0", "(1.0/sqrt(v[0] - v[1]))"),)
    assert "pow" not in " ".join(code.results)
    inverse = codegen._print(codegen._reduce([x / (a - b), y / (a - b)], lambda e: e), "c", MAPPING)
    assert inverse.temporaries == (("_c0", "(1.0/(v[0] - v[1]))"),)  # not 1.0/v[0] - v[1]


def test_unread_temporaries_are_left_out():
    temporaries = [("_c0", "v[0] + 1"), ("_c1", "_c0*2"), ("_c2", "v[1]"), ("_l0", "p->_c2")]
    assert codegen._used(temporaries, ("_c1 + p->_c2",)) == (("_c0", "v[0] + 1"), ("_c1", "_c0*2"))


def test_an_and_inside_an_or_is_parenthesised_for_the_c_compilers_warnings():
    """`a && b || c` is right C, but gcc's -Wall warns (-Wparentheses), an error under -Werror: the full
    engine's fuel relay, `if(closed and (fast or (cut and above)), ...)`, did not build."""
    import pogc

    text = ("model relay\ninput u = 1\nblock x: dynamic(1, 1, state = across)\nchain { u -> (1) x (2) <- 0 }\n"
            "block s: kinematic(if(x > 0.1 and t > 0.5 or x < 0.5 and t < 0.2, 1, 0) - s, init = 0)\n")
    model = pogc.compile_source(text, "relay.pog")
    source = pogc.generate(model, ["c"])["relay.c"]
    assert "&& " in source and "||" in source
    run = pogc.simulate(model, "c", 1.0, 1e-3, "rk4")  # built with the project's flags: -Wall -Werror
    assert run.column("s")[-1] > 0
