"""Invalid models: each file marks the lines where an error is expected with `# error: CODE`.

The test asserts the exact set of (line, code) pairs: every expected error is
reported, at its line, and nothing else is.
"""

import re
from pathlib import Path

import pytest
from support.golden import check_golden

import pogc
from pogc.ground.diagnostics import CODES, Diagnostic, PogError, render_all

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


GOLDEN = Path(__file__).parent / "golden" / "diagnostics"


@pytest.mark.parametrize("path", sorted(INVALID.glob("*.pog")), ids=lambda p: p.stem)
def test_rendered_diagnostics_match_their_golden_files(path, update_generated):
    """The full, short and JSON renderings of every invalid model, pinned (refresh: pytest --update-generated)."""
    from pogc.ground.diagnostics import render_json

    with pytest.raises(PogError) as raised:
        pogc.compile_source(path.read_text(), f"tests/invalid/{path.name}")
    check_golden(GOLDEN, path.stem, {".txt": raised.value.render(), ".short": raised.value.render_short() + "\n",
                                     ".json": render_json(raised.value.diagnostics) + "\n"}, update_generated)


def test_a_secondary_location_is_drawn_in_the_snippet_with_its_label():
    text = "param x = 1\ninput V = 1\nparam x = 2\nblock i: dynamic(1)\nchain { V -> (1) i (2) <- 0 }\n"
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, "dup.pog")
    assert raised.value.render().splitlines()[:9] == [
        "error[P202]: `x` is declared twice",
        " --> dup.pog:3:7",
        "  |",
        "1 | param x = 1",
        "  |       - first declared",
        "2 | input V = 1",
        "3 | param x = 2",
        "  |       ^ declared again here",
        "  |"]


IMPORTS = INVALID / "imports"


def _marks(directory: Path) -> set[tuple[str, int, str]]:
    return {(path.name, line, code) for path in directory.glob("*.pog")
            for line, code in expected_errors(path.read_text())}


@pytest.mark.parametrize("case", sorted(p for p in IMPORTS.iterdir() if p.is_dir()), ids=lambda p: p.name)
def test_import_errors_are_marked_in_every_file_they_involve(case):
    """Each case is a directory: `model.pog` and what it imports; the marks are in every file an error
    points at, its own place and its secondary labels (the other file of a cycle, of a port mismatch)."""
    with pytest.raises(PogError) as raised:
        pogc.load(case / "model.pog")
    found = set()
    for diagnostic in raised.value.diagnostics:
        found.add((Path(diagnostic.span.file).name, diagnostic.span.line, diagnostic.code))
        found |= {(Path(span.file).name, span.line, diagnostic.code) for _, span in diagnostic.notes}
    assert found == _marks(case)
    rendered = raised.value.render()
    for file in {Path(d.span.file) for d in raised.value.diagnostics}:
        assert f"--> {file}" in rendered or f"::: {file}" in rendered  # each file's lines are shown


@pytest.mark.parametrize("stem", ["control_characters", "control_characters_syntax"])
def test_model_text_reaches_the_terminal_as_text_in_every_form(stem, capsys):
    """A comment, a string or a token holding ESC sequences (retitle, clear, colour, a fake `ok`), BEL, C1, DEL,
    bidi overrides: each is shown as `\\u{1b}` in the full, short and JSON forms (#24), and the snippet's marks
    stay under the token they mark."""
    from pogc.front.cli import main

    path = str(INVALID / f"{stem}.pog")
    for form in ("full", "short", "json"):
        assert main(["check", path, "--error-format", form]) == 2
        err = capsys.readouterr().err
        assert all(c == "\n" or c.isprintable() for c in err), repr(err)
        if form == "full" or stem.endswith("syntax"):  # the snippet; the message quotes the token
            assert "\\u{1b}" in err, err
    golden = (GOLDEN / f"{stem}.txt").read_text(encoding="utf-8")
    assert all(c == "\n" or c.isprintable() for c in golden)


def test_terminal_text_keeps_text_and_shows_the_rest():
    from pogc.ground.diagnostics import terminal_text

    assert terminal_text("Ωmega ü `x`") == "Ωmega ü `x`"
    assert terminal_text("a\x1b[2Jb\u202e\u2028\x7f\x9b\n") == "a\\u{1b}[2Jb\\u{202e}\\u{2028}\\u{7f}\\u{9b}\\u{a}"
