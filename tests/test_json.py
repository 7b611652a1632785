"""`pogc derive --format json` reads back into exactly the model's matrices, whatever the names are called.

The JSON carries a symbol table; `read_expression, read_matrix(text, table)` — `parse_expr`
with the table as its local names, documented in docs/simulators.md — gives
back the model's own symbols, so sympy's `I`, `E`, `N`, `S`, `gamma` ... are
never taken for the model's, nor the model's for them.
"""

import json

import pytest
import sympy as sp

import pogc
from pogc.targets.state_space import read_expression, read_matrix, to_json

# names sympy's parser knows as something else: numbers, constants, functions, classes
CLASHING = ["I", "E", "N", "Q", "S", "O", "gamma", "beta", "zeta", "Symbol", "Function", "Integer", "Rational",
            "Float", "oo", "nan", "zoo", "Matrix", "Add", "Mul", "Pow", "Eq", "Lambda", "C", "D", "Heaviside"]


def clashing_model(name: str) -> str:
    """A model in which `name` is a parameter, and its variants a state, an input and a vector state."""
    return f"""model clash
param {name}: positive = 2
param {name}_R: positive = 3
input {name}_u: across = 1
block {name}_x: dynamic({name}, {name}_R, state = through)
block {name}_v[2]: dynamic({name} + 1, state = across)
block k: connection(ones(2))
chain {{ {name}_u -> (1) {name}_x (2) k (3) {name}_v (4) <- 0 }}
output {name}_o = {name}_x * exp(1) [A]
"""


def same(parsed, original) -> bool:
    """Equal as matrices of expressions: structurally, or (a rational function reprinted) after cancelling."""
    return parsed == original or all(sp.cancel(a - b) == 0 for a, b in zip(parsed, original))


def read_back(model, key):
    data = json.loads(to_json(model))
    return sp.Matrix(read_matrix(data[key], data["symbols"])), data


@pytest.mark.parametrize("name", CLASHING)
def test_every_matrix_reads_back_exactly_for_a_name_sympy_knows(name):
    model = pogc.compile_source(clashing_model(name), "clash.pog")
    for key in ("L", "A", "B", "A_s", "A_w", "C", "D"):
        parsed, data = read_back(model, key)
        assert same(parsed, sp.Matrix(getattr(model, key))), key
    assert read_expression(data["energy"], data["symbols"]) == model.energy
    assert [read_expression(e, data["symbols"]) for e in data["y"]] == list(model.y)


@pytest.mark.parametrize("path", ["models/engine.pog", "models/rlc.pog", "tests/models/bridge.pog"])
def test_the_models_read_back_exactly(path):
    model = pogc.load(path)
    for key in ("L", "A", "B"):
        parsed, _ = read_back(model, key)
        assert same(parsed, sp.Matrix(getattr(model, key))), key


def test_a_plain_sympify_would_have_misread_the_names():
    # what the symbol table is for: without it, `I**2` is -1
    assert sp.sympify("I**2") == -1
    model = pogc.compile_source(clashing_model("I"), "clash.pog")
    parsed, _ = read_back(model, "L")
    assert parsed[0, 0] == model.checked.params[0].symbol and parsed[0, 0].is_positive


@pytest.mark.parametrize("text", [
    "__import__('os').system('touch MARKER')",
    "(lambda: __import__('os').system('touch MARKER'))()",
    "x.__class__.__base__",
    "[c for c in ().__class__.__base__.__subclasses__()]",
    "exec('import os')",
    "Symbol('x')",
    "sin(x, key=1)",
    "x if x else 1",
    "10**10**10",
    "(" * 5000 + "x" + ")" * 5000,
    "x" + " + x" * 300_000,
])
def test_a_tampered_expression_is_refused_and_nothing_of_it_runs(text, tmp_path, monkeypatch):
    """The documented reader runs nothing of the file (#30): sympy's parse_expr would run these."""
    monkeypatch.chdir(tmp_path)
    table = {"x": {"name": "x", "assumptions": {"real": True}}}
    with pytest.raises(ValueError):
        read_expression(text, table)
    assert not (tmp_path / "MARKER").exists()


def test_the_reader_builds_what_pogc_prints():
    table = {"x": {"name": "x", "assumptions": {"real": True}}, "f": {"function": "f", "assumptions": {"real": True}}}
    x, f = sp.Symbol("x", real=True), sp.Function("f", real=True)
    expression = sp.Piecewise((sp.sqrt(x) * f(x) ** sp.Rational(2, 3), (x > 1) & (x <= 2)), (-sp.pi, True))
    assert read_expression(str(expression), table) == expression
    assert read_expression("0.500000000000000000000000000000", table) == sp.Float("0.5", 30)
