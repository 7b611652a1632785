"""Property tests: the parser never crashes, and passive schemes give passive state spaces."""

import numpy as np
import sympy as sp
from conftest import MODELS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pogc

SOURCES = [path.read_text() for path in sorted(MODELS.glob("*.pog"))]
SNIPPETS = ["(", ")", "[", "]", "{", "}", "->", "<-", "'", ":", "=", ",", "#", '"', "0", "1e", "n", "block",
            "chain", "dynamic(", "static(", "\n", " ", "*", "^", "-", "x[", "for", "range(", "$", "\\"]


def compile_or_positioned_error(text: str) -> None:
    try:
        pogc.compile_source(text, "fuzz.pog", search_path=(str(MODELS),))  # the engine imports models/lib
    except pogc.PogError as error:
        assert error.diagnostics
        for diagnostic in error.diagnostics:
            if diagnostic.span is not None:
                assert diagnostic.span.file == "fuzz.pog"
                assert diagnostic.span.line >= 1 and diagnostic.span.column >= 1
        error.render()  # rendering never fails either


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(list("abn01()[]{}:=,+-*/^'#\"\n ->.<") + ["block ", "chain ", "dynamic",
                                                                          "param ", "input ", "model "]),
                max_size=40))
def test_random_text_gives_a_model_or_a_positioned_error(pieces):
    compile_or_positioned_error("".join(pieces))


@st.composite
def mutated_source(draw):
    text = draw(st.sampled_from(SOURCES))
    for _ in range(draw(st.integers(1, 4))):
        position = draw(st.integers(0, len(text)))
        action = draw(st.sampled_from(["delete", "insert", "duplicate"]))
        if action == "delete":
            length = draw(st.integers(1, 8))
            text = text[:position] + text[position + length:]
        elif action == "insert":
            text = text[:position] + draw(st.sampled_from(SNIPPETS)) + text[position:]
        else:
            length = draw(st.integers(1, 20))
            text = text[:position] + text[position:position + length] * 2 + text[position + length:]
    return text


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_source())
def test_mutated_models_give_a_model_or_a_positioned_error(text):
    compile_or_positioned_error(text)


# ---- random passive chains ---------------------------------------------------------

@st.composite
def passive_scheme(draw):
    """A random chain of dynamic, static and connection blocks, with parallel branches,
    all coefficients positive: a passive POG scheme."""
    lines = ["model random"]
    blocks = []
    count = draw(st.integers(1, 7))
    params = 0

    def param(low=0.1, high=10.0):
        nonlocal params
        params += 1
        value = draw(st.floats(low, high, allow_nan=False))
        lines.append(f"param p{params}: positive = {value!r}")
        return f"p{params}"

    def block(kind_choice):
        index = len(blocks)
        name = f"b{index}"
        if kind_choice == "dynamic":
            args = [param()]
            if draw(st.booleans()):
                args.append(param())
            lines.append(f"block {name}: dynamic({', '.join(args)})")
        elif kind_choice == "static":
            lines.append(f"block {name}: static({param()})")
        else:
            sign = draw(st.sampled_from(["", "-"]))
            lines.append(f"block {name}: connection({sign}{param()})")
        blocks.append(name)
        return name

    lines.append("input u1 = 1")
    lines.append("input u2 = 0")
    kinds = [draw(st.sampled_from(["dynamic", "dynamic", "static", "connection"])) for _ in range(count)]
    if "dynamic" not in kinds:
        kinds[0] = "dynamic"
    sections = list(range(1, count + 2))
    chain = ["(1)"]
    for kind, section in zip(kinds, sections[1:]):
        chain.append(block(kind))
        chain.append(f"({section})")
    right = draw(st.sampled_from(["<- u2", "<- 0", "<- -u2"]))
    lines.append("chain { u1 -> " + " ".join(chain) + f" {right} }}")
    # parallel branches: an extra dynamic or static block between two existing sections
    for _ in range(draw(st.integers(0, 2))):
        a = draw(st.integers(1, count))
        b = draw(st.integers(a + 1, count + 1))
        kind = draw(st.sampled_from(["dynamic", "static"]))
        name = block(kind)
        lines.append(f"chain {{ ({a}) {name} ({b}) }}")
    return "\n".join(lines) + "\n"


def _numeric(matrix, defaults) -> np.ndarray:
    return np.array(sp.Matrix(matrix).subs(defaults).evalf(), dtype=float)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(passive_scheme())
def test_random_passive_schemes_are_passive(text):
    try:
        model = pogc.compile_source(text, "random.pog")
    except pogc.PogError as error:
        # the only refusals a passive scheme may get are structural ones we generate on purpose
        codes = {d.code for d in error.diagnostics}
        assert codes <= {"P401"}, (codes, text)
        return
    A, A_s, A_w = sp.Matrix(model.A), sp.Matrix(model.A_s), sp.Matrix(model.A_w)
    zero = sp.zeros(*A.shape)
    assert (A_s + A_w - A).applyfunc(sp.cancel) == zero
    assert A_s.T == A_s
    assert A_w.T == -A_w
    L = _numeric(model.L, model.defaults)
    assert np.all(np.linalg.eigvalsh(L) > 0)
    symmetric = _numeric(A_s, model.defaults)
    scale = max(1.0, float(np.max(np.abs(symmetric))))
    assert np.max(np.linalg.eigvalsh(symmetric)) <= 1e-9 * scale, text
    # the redistribution part does no work, identically
    x = model.x
    assert sp.cancel((x.T * A_w * x)[0]) == 0


# ---- nonlinear schemes ----------------------------------------------------------------------------

MONOTONE_LAWS = ["{k} * delta", "{k} * tanh(delta / {a})", "{k} * sign(delta) * sqrt(abs(delta))",
                 "{k} * delta^3 + {a} * delta", "sat(delta, -{a}, {a}) + {k} * delta"]
ENERGIES = ["{k} * q^2 / 2", "{k} * q^2 / 2 + {a} * q^4 / 4", "{k} * (cosh(q) - 1)"]


@st.composite
def nonlinear_scheme(draw):
    """A random passive scheme as `passive_scheme`, where static blocks may have a monotone law through
    the origin and dynamic blocks a convex stored energy: a passive nonlinear POG scheme."""
    text = draw(passive_scheme())
    lines = []
    for line in text.splitlines():
        if line.startswith("block ") and (": static(" in line or ": dynamic(" in line) and draw(st.booleans()):
            name, _, rest = line[len("block "):].partition(": ")
            k, a = (repr(draw(st.floats(0.1, 10.0))) for _ in range(2))
            if rest.startswith("static("):
                line = f"block {name}: static(law = {draw(st.sampled_from(MONOTONE_LAWS)).format(k=k, a=a)})"
            else:
                energy = draw(st.sampled_from(ENERGIES)).format(k=k, a=a)
                line = f"block {name}: dynamic(energy = {energy}, init = {round(draw(st.floats(-1.0, 1.0)), 3)!r})"
        lines.append(line)
    return "\n".join(lines) + "\n"


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nonlinear_scheme())
def test_random_nonlinear_schemes_keep_the_power_balance_and_are_passive(text):
    """x' (L x') = supplied - dissipated identically (the books are the scheme's own power), A_w stays
    skew, and the report proves passivity: every law is monotone through 0, every energy convex."""
    from pogc.report import PROVEN, analyse

    try:
        model = pogc.compile_source(text, "random.pog")
    except pogc.PogError as error:
        codes = {d.code for d in error.diagnostics}
        assert codes <= {"P401", "P407"}, (codes, text)  # loops we generate on purpose
        return
    A_w = sp.Matrix(model.A_w)
    assert A_w.T == -A_w
    space = model.space
    x, rows = list(space.power_variables), space.rows
    # the power into the stores, x' (A x + B u + N), against the books, at random points
    # (and each store's own power: the balance cancels them, so its rounding is relative to their size)
    powers = [space.closed(xi * row) for xi, row in zip(x, rows)]
    parts = [space.closed(sp.Add(*[xi * row for xi, row in zip(x, rows)])), space.closed(space.supplied),
             space.closed(space.dissipated), *powers]
    rng = np.random.default_rng(3)
    symbols = sorted(set().union(*(p.free_symbols for p in parts)) - set(model.defaults), key=lambda s: s.name)
    function = sp.lambdify(symbols, [model.inline(p).xreplace(model.defaults) for p in parts], "numpy")
    for _ in range(5):
        stored, supplied, dissipated, *each = (float(v) for v in function(*rng.uniform(-2, 2, len(symbols))))
        scale = abs(stored) + abs(supplied) + abs(dissipated) + sum(map(abs, each)) + 1e-300
        assert abs(stored - (supplied - dissipated)) < 1e-12 * scale, text
    assert analyse(model).passivity.verdict == PROVEN, text


_SYMBOLS = [sp.Symbol("L0", positive=True), sp.Symbol("R2", positive=True), sp.Symbol("x0", real=True),
            sp.Symbol("x1", real=True), sp.Symbol("k"), sp.Symbol("C_{a}", positive=True), sp.Symbol("t", real=True)]
_FACTORS = st.one_of(
    st.sampled_from(_SYMBOLS),
    st.builds(sp.Rational, st.integers(-5, 5), st.integers(1, 4)),
    st.builds(lambda s, e: s ** e, st.sampled_from(_SYMBOLS), st.integers(-3, 3)),
    st.builds(lambda s: s + 1, st.sampled_from(_SYMBOLS)),  # a sum: sympy's rules, not the shortcut
    st.builds(lambda s: sp.cos(s), st.sampled_from(_SYMBOLS)),
    st.just(sp.Float(0.5)))


@settings(max_examples=400, deadline=None)
@given(st.lists(st.lists(_FACTORS, min_size=1, max_size=3).map(lambda fs: sp.Mul(*fs)), min_size=1, max_size=4))
def test_the_product_shortcut_is_sympys_product_args_in_order(factors):
    from pogc.derivation.products import product

    built = product(factors)
    if built is not None:
        expected = sp.Mul(*factors)
        assert built == expected and built.args == expected.args and sp.srepr(built) == sp.srepr(expected)


@settings(max_examples=400, deadline=None)
@given(st.lists(st.lists(_FACTORS, min_size=1, max_size=3).map(lambda fs: sp.Mul(*fs)), min_size=0, max_size=5))
def test_the_sum_shortcut_is_sympys_sum_args_in_order(terms):
    """`total` against `Add` on random terms (products, numbers, sums, functions, floats, terms that differ
    only in their number): the same sum, args in the same order."""
    from pogc.derivation.products import total

    built, expected = total(terms), sp.Add(*terms)
    assert built == expected and built.args == expected.args and sp.srepr(built) == sp.srepr(expected)


def test_the_sum_shortcut_takes_a_row_and_leaves_what_collects_to_sympy():
    from pogc.derivation import products

    L0, R2, x0, x1 = _SYMBOLS[:4]
    row = [-R2 * x0 / L0, x1 / L0, -x0]
    expected = sp.Add(*row)
    calls = []
    flatten = vars(sp.Add)["flatten"]
    try:
        sp.Add.flatten = classmethod(lambda cls, seq: calls.append(seq) or flatten.__func__(cls, seq))
        assert products.total(row).args == expected.args
        assert not calls  # the row was built without sympy's flatten
        assert products.total([x0, 2 * x0]) == 3 * x0 and calls  # these collect: sympy's
    finally:
        sp.Add.flatten = flatten


_NAMED = [*_SYMBOLS, sp.Symbol("k", positive=True), sp.Symbol("x10", real=True), sp.Symbol("Q_i[0]"), sp.Dummy("d"),
          sp.Symbol("a", commutative=False)]
_PRINTED_FACTORS = st.one_of(
    st.sampled_from(_NAMED),
    st.builds(sp.Rational, st.integers(-5, 5), st.integers(1, 4)),
    st.builds(lambda s, e: s ** e, st.sampled_from(_NAMED), st.integers(-3, 3)),
    st.builds(lambda s: s + 1, st.sampled_from(_NAMED)),
    st.builds(lambda s: sp.cos(s), st.sampled_from(_NAMED)),
    st.just(sp.Float(0.5)))


@settings(max_examples=600, deadline=None)
@given(st.lists(_PRINTED_FACTORS, min_size=1, max_size=5), st.booleans())
def test_a_product_is_written_as_sympys_printer_writes_it(factors, evaluate):
    """`readable` and the state equations' terms write a product of numbers and symbols' powers themselves; the
    text is the one sympy's printer and `fraction` give, evaluated products and unevaluated ones alike."""
    from pogc.targets.printers import OWN_SETTINGS, _ReadablePrinter, readable
    from pogc.targets.state_space import _term, _term_by_sympy

    value = sp.Mul(*factors, evaluate=evaluate) if len(factors) > 1 else factors[0]
    assert readable(value) == _ReadablePrinter(dict(OWN_SETTINGS)).doprint(value)
    if evaluate and value != 0:
        for first in (True, False):
            assert _term(value, "v'", first) == _term_by_sympy(value, "v'", first)


def test_the_printing_shortcut_takes_the_terms_of_a_network():
    from pogc.targets.printers import OWN_SETTINGS, _ReadablePrinter, product_parts, readable

    L0, R2, x0, x1 = _SYMBOLS[:4]
    for value, text in [(L0 * x0 ** 2 / 2, "L0*x0**2/2"), (-R2 * x0 ** 2, "-R2*x0**2"), (x1 / (2 * L0), "x1/(2*L0)"),
                        (-sp.Rational(3, 4), "-3/4"), (x0, "x0"), (-x0 / R2 ** 2, "-x0/R2**2"), (2 / L0, "2/L0")]:
        assert product_parts(value) is not None and readable(value) == text
    assert product_parts(1 / L0) is None and product_parts(sp.cos(x0)) is None
    k, positive_k = sp.Symbol("k"), sp.Symbol("k", positive=True)  # one name, two symbols (hypothesis found it)
    assert product_parts(1 / k * positive_k ** -2) is None
    assert readable(1 / k * positive_k ** -2) == _ReadablePrinter(dict(OWN_SETTINGS)).doprint(1 / k * positive_k ** -2)


def test_the_product_shortcut_takes_an_energy_and_a_dissipation_term():
    from pogc.derivation.products import product

    L0, R2, x0 = _SYMBOLS[0], _SYMBOLS[1], _SYMBOLS[2]
    assert product((sp.Rational(1, 2), L0, x0 ** 2)) == L0 * x0 ** 2 / 2
    assert product((-R2, x0 ** 2)) == -R2 * x0 ** 2
    assert product((L0, x0 ** 2, x0)) is None  # a base twice: sympy's rules combine it
    assert product((sp.Integer(0), L0)) == 0
