"""`generated/` holds the compiler's output for every model, and must equal what it writes today.

Refresh after a deliberate change (and review the diff) with either of

    pogc gen models/*.pog --target all -o generated
    pytest tests/test_generated.py --update-generated
"""

import functools
import subprocess
import sys

import pytest
from conftest import MODELS, ROOT

import pogc
from pogc.ground.writer import write_files
from pogc.targets import generate as render_all

GENERATED = ROOT / "generated"
STEMS = [path.stem for path in sorted(MODELS.glob("*.pog"))]


@functools.cache  # two tests compare with it; each model is compiled once per session
def produced(stem: str) -> dict[str, str]:
    source = f"models/{stem}.pog"
    return render_all(pogc.compile_source((ROOT / source).read_text(), source), ["all"])


@pytest.mark.parametrize("stem", STEMS)
def test_generated_files_are_current(stem, update_generated):
    files = produced(stem)
    if update_generated:
        write_files(files, GENERATED)
    for name, text in files.items():
        target = GENERATED / name
        assert target.exists(), f"{target} is missing: run `pogc gen models/*.pog --target all -o generated`"
        assert target.read_text() == text, f"{target} is stale: run `pogc gen models/*.pog --target all -o generated`"


def test_generated_holds_nothing_else():
    # the engine's report is checked by tests/test_report.py, against the command in its banner
    expected = {name for stem in STEMS for name in produced(stem)} | {"engine_report.html", "engine_report.md"}
    present = {p.name for p in GENERATED.iterdir() if p.is_file()}
    assert present - expected == set(), "generated/ has files no model produces"


def test_output_does_not_depend_on_hash_seed_or_model_order():
    """The same bytes under different PYTHONHASHSEEDs and when models compile in another order."""
    script = ("import pogc, sys\n"
              "from pogc.targets import generate as render_all\n"
              "out = {}\n"
              "for stem in sys.argv[1:]:\n"
              "    m = pogc.load(f'models/{stem}.pog')\n"
              "    out.update(render_all(m, ['all']))\n"
              "print(''.join(out[k] for k in sorted(out)))\n")
    runs = set()
    for seed, order in (("0", ["engine", "rlc"]), ("1", ["rlc", "engine"]), ("4242", ["engine", "rlc"])):
        result = subprocess.run([sys.executable, "-c", script, *order], cwd=ROOT, capture_output=True, text=True,
                                check=True, env={"PYTHONHASHSEED": seed, "PATH": ""})
        runs.add(result.stdout)
    assert len(runs) == 1


def test_the_generated_files_do_not_depend_on_sympys_global_printing_settings(monkeypatch):
    """Another library in the process may set sympy's printers' global settings: lcapy's import sets `order`
    to 'lex' (`1 - cos(theta)` printed `-cos(theta) + 1`), which changed the pendulum's and the orifice's
    files in a test worker that had run the lcapy referee.  Every printer of pogc gives its own."""
    from sympy.printing.printer import Printer

    monkeypatch.setattr(Printer, "_global_settings", {"order": "lex"})
    for stem in STEMS:
        source = f"models/{stem}.pog"
        files = render_all(pogc.compile_source((ROOT / source).read_text(), source), ["all"])
        for name, text in files.items():
            assert (GENERATED / name).read_text() == text, name


def test_the_api_builds_the_same_model_inside_a_callers_evaluate_false():
    """A notebook may call pogc inside `with sympy.evaluate(False):` (to display an expression as written):
    sympy's constructors then build unevaluated expressions, which gave the models other equations and
    files.  The API's verbs run under sympy's defaults; the caller's setting is back after each."""
    import sympy
    from sympy.core.parameters import distribute, global_parameters

    with sympy.evaluate(False), distribute(False):
        for stem in STEMS:
            source = f"models/{stem}.pog"
            files = pogc.generate(pogc.compile_source((ROOT / source).read_text(), source), ["state-space", "c"])
            for name, text in files.items():
                assert (GENERATED / name).read_text() == text, name
        assert global_parameters.evaluate is False and global_parameters.distribute is False
