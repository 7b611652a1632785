"""`pogc fmt`: one canonical layout, idempotent, that never changes what a file means (docs/formatting.md)."""

import random
import subprocess
import sys
from pathlib import Path

import pytest
from support.fuzzing import FILE, LIBRARY_ROOT, formatting_problem, grammar_case, mutated_case, same_state_space

import pogc
from pogc.ground.diagnostics import PogError
from pogc.source.formatter import format_source
from pogc.source.syntax import parse

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted((ROOT / "models").glob("*.pog")) + sorted((ROOT / "models" / "lib").glob("*.pog"))
TEST_MODELS = sorted((ROOT / "tests" / "models").glob("*.pog"))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_the_shipped_models_and_library_are_kept_formatted(path):
    text = path.read_text(encoding="utf-8")
    assert format_source(text, str(path)) == text, f"run `pogc fmt {path.relative_to(ROOT)}`"


@pytest.mark.parametrize("path", SHIPPED + TEST_MODELS, ids=lambda p: p.name)
def test_formatting_is_idempotent_and_derives_the_same_state_space(path):
    text = path.read_text(encoding="utf-8")
    # their layout undone: every run of spaces one space, so that the formatter has columns to make
    squeezed = "\n".join(" ".join(line.split()) if not line.lstrip().startswith("#") else line
                         for line in text.splitlines()) + "\n"
    formatted = format_source(squeezed, str(path))
    assert format_source(formatted, str(path)) == formatted
    if path.parent.name != "lib":
        model = pogc.load(path, search_path=(str(LIBRARY_ROOT),))
        again = pogc.compile_source(formatted, str(path), search_path=(str(path.parent), str(LIBRARY_ROOT)))
        assert same_state_space(model, again)


def test_comments_and_doc_strings_are_kept_exactly():
    text = ('# a comment   with  spaces\nmodel  m   "a  doc"\n\n\n\nparam a:positive=1[ohm]"x  y"  # trailing\n'
            'param bb : real = -2 [V]\ninput  u=0\nblock i:dynamic(a,R=a)[A]\n   # inside\n'
            'chain{u->(1)i(2)<-0}\n\n')
    formatted = format_source(text)
    assert formatted == ('# a comment   with  spaces\nmodel m "a  doc"\n\n'
                         'param a:  positive = 1 [ohm]  "x  y"  # trailing\n'
                         'param bb: real = -2    [V]\n'
                         'input u = 0\n'
                         'block i: dynamic(a, R = a) [A]\n# inside\n'
                         'chain { u -> (1) i (2) <- 0 }\n')
    assert format_source(formatted) == formatted


def test_continuation_lines_sit_under_their_bracket_and_a_sign_stays_apart_from_an_operator():
    text = ("model m\nparam a = 1\ninput u = 0\nlet x = f(a,\n b,\n      -a)\nlet y = (a\n- a)\n"
            "fn f(p, q, r) = p + q + r\nblock i: dynamic(a, R = a)\nchain {\n u -> (1) i (2) <- 0\n}\n")
    formatted = format_source(text)
    assert "let x = f(a,\n          b,\n          -a)\n" in formatted
    assert "let y = (a\n         - a)\n" in formatted
    assert "chain {\n    u -> (1) i (2) <- 0\n}\n" in formatted


def test_fuzzed_files_that_parse_format_idempotently_to_the_same_model():
    """Grammar derivations and mutations of the shipped models (tests/support/fuzzing.py, which also asks this
    of every case of the long fuzz run, bench/fuzz.py): each that parses is formatted twice to the same
    text, and each that compiles derives the same state space formatted."""
    parsed = compiled = 0
    for seed in range(300):
        rng = random.Random(seed)
        text = grammar_case(rng) if seed % 3 == 0 else mutated_case(rng)
        try:
            parse(text, FILE)
        except PogError:
            continue
        parsed += 1
        try:
            model = pogc.compile_source(text, FILE, search_path=(str(LIBRARY_ROOT),))
            compiled += 1
        except PogError:
            model = None
        assert formatting_problem(text, model) == "", (seed, text)
    assert parsed > 100 and compiled > 20


def _fmt(*args, cwd):
    return subprocess.run([sys.executable, "-m", "pogc", "fmt", *args], capture_output=True, text=True, cwd=cwd)


def test_the_command_checks_diffs_rewrites_and_leaves_a_broken_file_alone(tmp_path):
    messy = tmp_path / "messy.pog"
    rlc = (ROOT / "models" / "rlc.pog").read_text()
    messy.write_text(rlc.replace("param R: positive = 10 ", "param R:positive=10"))
    messy.chmod(0o640)
    neat = tmp_path / "neat.pog"
    neat.write_text((ROOT / "models" / "msd.pog").read_text())
    before = messy.read_text()

    checked = _fmt("--check", "messy.pog", "neat.pog", cwd=tmp_path)
    assert checked.returncode == 1 and "would reformat messy.pog" in checked.stderr
    assert "neat.pog" not in checked.stderr and messy.read_text() == before
    diffed = _fmt("--diff", "messy.pog", cwd=tmp_path)
    assert diffed.returncode == 0 and "-param R:positive=10" in diffed.stdout and messy.read_text() == before

    done = _fmt("messy.pog", "neat.pog", cwd=tmp_path)
    assert done.returncode == 0 and "reformatted messy.pog" in done.stderr
    assert messy.read_text() == format_source(before) and (messy.stat().st_mode & 0o777) == 0o640
    assert _fmt("--check", "messy.pog", cwd=tmp_path).returncode == 0

    broken = tmp_path / "broken.pog"
    broken.write_text("model x\nparam a = (1\n")
    failed = _fmt("broken.pog", cwd=tmp_path)
    assert failed.returncode == 2 and "error[P101]" in failed.stderr and "broken.pog:2" in failed.stderr
    assert "Traceback" not in failed.stderr and broken.read_text() == "model x\nparam a = (1\n"
    missing = _fmt("missing.pog", cwd=tmp_path)
    assert missing.returncode == 2 and "P501" in missing.stderr
