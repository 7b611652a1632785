"""Invalid models: each file marks the lines where an error is expected with `# error: CODE`.

The test asserts the exact set of (line, code) pairs: every expected error is
reported, at its line, and nothing else is.
"""

import re
from pathlib import Path

import pytest

import pogc
from pogc.language.diagnostics import CODES, Diagnostic, PogError, render_all

INVALID = Path(__file__).parent / "invalid"
MARK = re.compile(r"#\s*error:\s*(P\d{3})")


def expected_errors(text: str) -> set[tuple[int, str]]:
    return {(number, code) for number, line in enumerate(text.splitlines(), 1) for code in MARK.findall(line)}


@pytest.mark.parametrize("path", sorted(INVALID.glob("*.pog")), ids=lambda p: p.stem)
def test_invalid_model_reports_exactly_the_marked_errors(path):
    text = path.read_text()
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, path.name)
    found = {(d.span.line, d.code) for d in raised.value.diagnostics if d.span is not None}
    assert found == expected_errors(text)
    for diagnostic in raised.value.diagnostics:
        assert diagnostic.span.file == path.name
        assert diagnostic.span.column >= 1


def test_full_rendering_has_location_source_line_caret_and_help():
    text = (INVALID / "missing_paren.pog").read_text()
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, "models/paren.pog")
    rendered = raised.value.render()
    assert rendered.splitlines()[0] == "error[P101]: expected `)`, found end of line"
    assert "--> models/paren.pog:3:22" in rendered
    assert "3 | block i: dynamic(1, R              # error: P101" in rendered
    assert "  |                      ^ expected `)` here" in rendered
    assert "= help: every `(` needs a matching `)`" in rendered
    assert raised.value.render_short() == "models/paren.pog:3:22: error[P101] expected ')', found end of line"


def test_typo_gets_a_suggestion():
    with pytest.raises(PogError) as raised:
        pogc.compile_source((INVALID / "unknown_name.pog").read_text(), "t.pog")
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.message == "unknown name `Lx`"
    assert diagnostic.hints == ("did you mean `L`?",)


def test_vector_wired_to_scalar_names_both_sides():
    with pytest.raises(PogError) as raised:
        pogc.compile_source((INVALID / "vector_to_scalar.pog").read_text(), "t.pog")
    (diagnostic,) = raised.value.diagnostics
    assert "`Q_i` has 3 elements" in diagnostic.message and "`P_i` has 1 element" in diagnostic.message
    assert "ones(n)" in diagnostic.hints[0]


def test_every_code_is_registered_and_unregistered_ones_are_refused():
    assert all(re.fullmatch(r"P\d{3}", code) for code in CODES)
    with pytest.raises(ValueError):
        Diagnostic("X999", "nope")


def test_rendering_counts_errors():
    d = Diagnostic("P201", "unknown name `x`")
    assert render_all([d, d], {}).endswith("error: 2 errors\n")
