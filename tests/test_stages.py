"""Unit tests of each stage on small inputs: parse, check, lower, derive."""

import random

import pytest
import sympy as sp
from conftest import ROOT
from lark import Lark, Token
from lark.exceptions import UnexpectedInput
from lark.lexer import ContextualLexer
from support.fuzzing import FILE, grammar_case, mutated_case

from pogc.derivation.lower import lower
from pogc.ground.diagnostics import PogError
from pogc.ground.resources import grammar_text
from pogc.semantics.check import check
from pogc.source import ast, driver, parser_tables
from pogc.source.lexer import RootFirstLexer
from pogc.source.syntax import Reparser, _BracketPostLexer, _parser, _statement_chunks, parse

# ---- parse -----------------------------------------------------------------


def test_parse_builds_frozen_nodes_with_spans():
    module = parse("param R: positive = 1.5 [ohm] \"doc\"\n", "a.pog")
    (param,) = module.statements
    assert isinstance(param, ast.ParamDecl)
    assert (param.name.id, param.attribute.id, param.unit, param.doc) == ("R", "positive", "ohm", "doc")
    assert param.value.value == sp.Rational(3, 2)
    assert (param.name.span.line, param.name.span.column) == (1, 7)
    with pytest.raises(AttributeError):
        param.unit = "V"


def test_expression_precedence_and_transpose():
    (let,) = parse("let x = -a + b*c^2' / d\n").statements
    value = let.value
    assert value.op == "+" and value.left.op == "-"
    product = value.right
    assert product.op == "/" and product.left.op == "*"
    assert product.left.right.op == "^" and product.left.right.right.op == "'"


def test_chains_span_lines_inside_braces_and_record_sources():
    module = parse("chain gas {\n  -P -> (1) a (2)\n     b (x) <- 0\n}\n")
    (chain,) = module.statements
    assert chain.name.id == "gas"
    assert chain.left.sign == -1 and chain.left.name.id == "P"
    assert [s.label for s in chain.sections] == ["1", "2", "x"]
    assert [b.id for b in chain.blocks] == ["a", "b"]
    assert chain.right.name is None


def test_statement_chunks_follow_brackets_and_keywords():
    text = "param a = (1 +\n  2)\nblock b: dynamic(1,\nblock c: static(1)\n# comment\n\nlet d = \"(\"\n"
    assert _statement_chunks(text) == [(1, 2), (3, 3), (4, 4), (7, 7)]


# ---- check -----------------------------------------------------------------

def _checked(text, **overrides):
    return check(parse(text, "t.pog"), overrides)


def test_parameter_symbols_carry_the_declared_sign():
    model = _checked("param a: positive = 1\nparam b: nonnegative = 0\nparam c = -2\n")
    a, b, c = (p.symbol for p in model.params)
    assert a.is_positive and b.is_nonnegative and c.is_positive is None and c.is_real


def test_defaults_are_exact_and_may_use_other_parameters_and_dims():
    model = _checked("dim n = 3\nparam a = 0.1\nparam b = a * n + 1/3\n")
    assert [p.default for p in model.params] == [sp.Rational(1, 10), sp.Rational(1, 10) * 3 + sp.Rational(1, 3)]


def test_overrides_set_dims_and_defaults():
    model = _checked("dim n = 3\nparam a = 1\nblock x[n]: dynamic(a)\n", n=5, a="0.25")
    assert model.dims[0].value == 5 and model.params[0].default == sp.Rational(1, 4)
    assert model.block("x").symbols == tuple(sp.Symbol(f"x[{k}]", real=True) for k in range(5))


def test_vectors_and_comprehensions_and_functions():
    model = _checked("dim n = 3\nfn f(a) = a^2\nlet v = [f(k) for k in range(n)]\nlet M = [1, 2; 3, 4]'\n")
    lets = dict(model.lets)
    f = model.functions[0].symbol
    assert lets["v"] == sp.Matrix([f(0), f(1), f(2)])
    assert lets["M"] == sp.Matrix([[1, 3], [2, 4]])


def test_block_arguments_take_canonical_shapes():
    model = _checked("dim n = 2\nparam L: positive = 1\nblock x[n]: dynamic([L, 2*L], R = 3)\n")
    block = model.block("x")
    assert block.arg("L").value == sp.diag(sp.Symbol("L", positive=True), 2 * sp.Symbol("L", positive=True))
    assert block.arg("R").value == 3 * sp.eye(2)


# ---- lower -----------------------------------------------------------------

def _graph(text):
    return lower(_checked(text))


def test_sections_record_both_sides_and_parallel_branches():
    graph = _graph("input V = 1\nblock a: dynamic(1)\nblock b: dynamic(1)\nblock c: static(1)\n"
                   "chain { V -> (1) a (2) b (3) <- 0 }\nchain { (2) c (3) }\n")
    section = graph.section("2")
    assert section.left == ("a",) and section.right == ("b", "c")
    assert graph.section("3").left == ("b", "c")


def test_dimensions_flow_through_scalar_connections():
    graph = _graph("dim n = 3\ninput V[n] = 1\nblock k: connection(2)\nblock a[n]: dynamic(1)\n"
                   "chain { V -> (1) k (2) a (3) <- 0 }\n")
    assert [s.dim for s in graph.sections] == [3, 3, 3]
    assert graph.element("k").gain == 2 * sp.eye(3)


def test_kinds_propagate_from_one_declaration():
    graph = _graph("input V: across = 1\nblock i: dynamic(1)\nblock v: dynamic(1)\nblock k: gyrator(2)\n"
                   "block w: dynamic(1)\nchain { V -> (1) i (2) v (3) k (4) w (5) <- 0 }\n")
    assert [s.kind for s in graph.sections] == ["across", "through", "across", "through", "across"]


# ---- derive ----------------------------------------------------------------

def _model(text):
    import pogc
    return pogc.compile_source(text, "t.pog")


def test_adjacent_static_blocks_are_solved_together():
    model = _model("param R1: positive = 1\nparam R2: positive = 2\nparam C: positive = 1\ninput V = 1\n"
                   "block s1: static(R1)\nblock s2: static(R2)\nblock v: dynamic(C)\n"
                   "chain { V -> (1) s1 (2) s2 (3) v (4) <- 0 }\n")
    R1, R2 = sp.symbols("R1 R2", positive=True)
    # y1 = (V - y2)/R1 and y2 = (y1 - v)/R2 give y2 = (V - R1 v)/(1 + R1 R2), and C v' = y2
    assert sp.cancel(model.A[0, 0] + R1 / (1 + R1 * R2)) == 0
    assert sp.cancel(model.B[0, 0] - 1 / (1 + R1 * R2)) == 0
    (name, output), = model.space.static_outputs[1:]
    assert name == "s2"


def test_coupled_inductors_give_a_full_energy_matrix():
    model = _model("param L1: positive = 2\nparam L2: positive = 3\nparam M: positive = 1\ninput V[2] = 1\n"
                   "block i[2]: dynamic([L1, M; M, L2], R = 1)\nchain { V -> (1) i (2) <- 0 }\n")
    L1, L2, M = sp.symbols("L1 L2 M", positive=True)
    assert sp.Matrix(model.L) == sp.Matrix([[L1, M], [M, L2]])
    assert sp.Matrix(model.B) == sp.eye(2)


def test_source_inside_a_summation_enters_B():
    model = _model("param eta: positive = 0.5\ninput Q = 0\ninput P = 1\nblock p: dynamic(1, source = eta*Q)\n"
                   "chain { P -> (1) p (2) <- 0 }\n")
    eta = sp.Symbol("eta", positive=True)
    assert sp.Matrix(model.B) == sp.Matrix([[eta, 1]])


def test_modulated_gain_lands_in_the_skew_part_only():
    model = _model("input V = 1\nblock a: dynamic(1)\nblock k: connection(2 + sin(t))\nblock b: dynamic(1)\n"
                   "chain { V -> (1) a (2) k (3) b (4) <- 0 }\n")
    t = sp.Symbol("t", real=True)
    assert model.A[1, 0] == 2 + sp.sin(t) and model.A[0, 1] == -(2 + sp.sin(t))
    assert model.A_s.nnz() == 0


def test_section_power_is_the_product_of_its_two_signals():
    model = _model("param R: positive = 1\ninput V = 1\nblock i: dynamic(1, R)\nblock v: dynamic(1)\n"
                   "chain { V -> (1) i (2) v (3) <- 0 }\n")
    i, v = sp.symbols("i v", real=True)
    V = sp.Symbol("V", real=True)
    powers = {s.label: s.power for s in model.space.sections}
    assert powers == {"1": V * i, "2": i * v, "3": 0}


def test_the_stored_parser_tables_are_current(update_generated):
    """grammars/pog.lark.tables spares each process building the LALR tables (refresh: pytest --update-generated)."""
    from pogc.source import parser_tables
    from pogc.source.syntax import _BracketPostLexer

    if update_generated:
        parser_tables.write(_BracketPostLexer())
    stored = parser_tables.tables_path().read_bytes().split(b"\n")
    assert stored[1] == parser_tables.grammar_key(), "stale: refresh with `pytest --update-generated`"
    loaded = parser_tables.load(_BracketPostLexer())
    built = parser_tables.build(_BracketPostLexer())
    text = (ROOT / "models" / "engine.pog").read_text()
    assert loaded.parse(text) == built.parse(text)
    if stored[2] == parser_tables.environment_key():  # written with this lark and Python: it is used
        assert loaded.source_path == "<deserialized>"


def test_inline_expands_calls_inside_calls_and_takes_the_derivative_of_a_call():
    model = _model("param a: positive = 2\nfn g(y) = y^2 + a\nfn f(y) = sin(g(y)) * g(a)\n"
                   "fn volume(q) = 1 + q^2\ninput V = 1\n"
                   "block i: dynamic(1, R = f(i) + g(f(i)))\nchain { V -> (1) i (2) <- 0 }\n"
                   "output o = i * volume(i)\n")
    a, i = model.symbols["a"], model.symbols["i"]
    f = sp.sin(i ** 2 + a) * (a ** 2 + a)
    assert sp.simplify(model.inline(model.A[0, 0]) + f + f ** 2 + a) == 0
    derivative = sp.Derivative(model.outputs[0].value, i).doit()  # d/di of i * volume(i): a Subs of volume'
    assert model.inline(derivative).free_symbols == {i} and sp.expand(model.inline(derivative)) == 1 + 3 * i ** 2


def _lark_outcome(parser, text: str):
    """lark's parse tree with every token's type, text and place, or its error as data."""
    def flat(node):
        if isinstance(node, Token):
            return (node.type, str(node), node.line, node.column, node.end_line, node.end_column, node.start_pos)
        if node is None:
            return None
        return (node.data, tuple(flat(child) for child in node.children))
    try:
        return flat(parser.parse(text))
    except UnexpectedInput as error:
        token = getattr(error, "token", None)
        return (type(error).__name__, error.line, error.column, sorted(getattr(error, "expected", None) or ()),
                sorted(getattr(error, "allowed", None) or ()), token and (token.type, str(token)))


def test_the_root_first_lexer_reads_every_text_as_lark_s_contextual_lexer():
    """pogc.source.lexer against lark's own contextual lexer, with the bracket post-lexer of each: the
    same tree, tokens and places, or the same error, on every shipped, test and invalid file and on 600
    fuzzed texts; the shipped models are read without compiling any state's own scanner."""
    ours = parser_tables.load(_BracketPostLexer())
    theirs = Lark(grammar_text(), postlex=_BracketPostLexer(), **parser_tables.OPTIONS)
    assert type(ours.parser.lexer.lexer).__name__ == "RootFirstLexer"
    assert type(theirs.parser.lexer.lexer) is ContextualLexer
    files = sorted(ROOT.glob("models/**/*.pog")) + sorted(ROOT.glob("tests/*/*.pog"))
    texts = [p.read_text(encoding="utf-8", errors="replace") for p in files]
    texts += [grammar_case(random.Random(seed)) if seed % 3 == 0 else mutated_case(random.Random(seed))
              for seed in range(1000, 1600)]
    outcomes = {"tree": 0, "error": 0}
    for text in texts:
        expected = _lark_outcome(theirs, text)
        assert _lark_outcome(ours, text) == expected, text
        outcomes["tree" if expected and expected[0] == "start" else "error"] += 1
    assert min(outcomes.values()) > 100, outcomes
    fresh = parser_tables.load(_BracketPostLexer())
    for path in sorted(ROOT.glob("models/**/*.pog")):
        fresh.parse(path.read_text(encoding="utf-8"))
    state_lexers = set(fresh.parser.lexer.lexer.lexers.values())
    assert len(state_lexers) > 40 and not [lexer for lexer in state_lexers if lexer._scanner is not None]


_TOY_GRAMMAR = r"""
start: NAME ":" item
item: K | T
K.2: "ab"
NAME.2: /ab(?!c)|[d-z]+/
T: /abc!/
%ignore " "
"""


@pytest.mark.parametrize("text", ["x:abc!", "x: ab", "ab:ab", "x:abd", "x:"])
def test_the_root_first_lexer_keeps_lark_s_answer_where_a_left_out_keyword_comes_first(text):
    """Where the state after `:` has the keyword `ab` but not NAME, its scanner tries `ab` before T although
    the whole scanner leaves `ab` to NAME (which fails here): "x:abc!" is `ab` and then an error, not T."""
    def outcome(plugins):
        try:
            return Lark(_TOY_GRAMMAR, parser="lalr", lexer="contextual", _plugins=plugins).parse(text)
        except UnexpectedInput as error:
            return type(error).__name__, error.line, error.column
    assert outcome({"ContextualLexer": RootFirstLexer}) == outcome({})


def _parsed(parser, text: str, file: str):
    """A parse's module, or its errors as data (code, message, span) and how many were left out."""
    try:
        return parser(text, file)
    except PogError as error:
        return ("errors", tuple((d.code, d.message, d.span) for d in error.diagnostics), error.omitted)


def test_the_driver_builds_what_lark_s_own_loop_builds():
    """pogc.source.driver (lark's tables run by pogc's loop, the `?rule`s' steps skipped) against lark's own
    loop on the same parser: the same module, or the same errors at the same places, on every shipped, test,
    invalid and fuzz-found file and on 600 fuzzed texts."""
    files = sorted(ROOT.glob("models/**/*.pog")) + sorted(ROOT.glob("tests/*/*.pog"))
    texts = [(p.read_text(encoding="utf-8", errors="replace"), str(p)) for p in files]
    for seed in range(2000, 2600):
        rng = random.Random(seed)
        texts.append((grammar_case(rng) if seed % 3 == 0 else mutated_case(rng), FILE))
    ours = [_parsed(parse, text, file) for text, file in texts]
    parser, _ = _parser()
    lalr = parser.parser.parser.parser
    assert "parse_from_state" in vars(lalr)  # the driver is installed on the parser `parse` uses
    facts = driver.rule_facts(parser, lalr.callbacks)
    assert sum(passes for *_, passes in facts.values()) >= 10  # the precedence levels' `?rule`s are skipped
    loop = vars(lalr).pop("parse_from_state")
    try:
        theirs = [_parsed(parse, text, file) for text, file in texts]
    finally:
        lalr.parse_from_state = loop
    assert sum(isinstance(outcome, ast.Module) for outcome in ours) > 300
    assert sum(not isinstance(outcome, ast.Module) for outcome in ours) > 200
    for outcome, expected, (_, file) in zip(ours, theirs, texts):
        assert outcome == expected, file


def test_the_reparser_gives_parse_s_module_and_errors_on_every_file_and_edit():
    """syntax.Reparser (the language server's) against parse: every shipped, test, invalid and fuzz-found
    file, each fuzzed text of 300 seeds, and a model edited a statement at a time (inserted, changed and
    removed lines) through one Reparser, so that kept statements meet new ones."""
    files = sorted(ROOT.glob("models/**/*.pog")) + sorted(ROOT.glob("tests/*/*.pog"))
    texts = [(p.read_text(encoding="utf-8", errors="replace"), str(p)) for p in files]
    for seed in range(300):
        rng = random.Random(seed)
        texts.append((grammar_case(rng) if seed % 3 == 0 else mutated_case(rng), FILE))
    assert len(texts) > 350
    for text, file in texts:
        assert _parsed(Reparser().parse, text, file) == _parsed(parse, text, file), file
    kept = Reparser()
    lines = (ROOT / "models" / "engine_full.pog").read_text().split("\n")
    rng = random.Random(7)
    reused = 0
    for step in range(60):
        k = rng.randrange(len(lines))
        choice = step % 4
        if choice == 0:
            lines[k] = lines[k].replace("=", "= 1 +", 1)  # a changed value (or, on some lines, an error)
        elif choice == 1:
            lines.insert(k, f"param extra_{step} = 2")  # the statements below move
        elif choice == 2 and lines[k].startswith("#"):
            del lines[k]
        else:
            lines[k] = lines[k] + "  # a comment"
        text = "\n".join(lines)
        before = sum(len(kept_file) for kept_file in kept.kept.values())
        assert _parsed(kept.parse, text, "edited.pog") == _parsed(parse, text, "edited.pog"), step
        reused += before > 0
    assert reused > 30  # the statements were kept and met the next texts
