"""Units (docs/language.md, "Units"): pint parses them, the scheme checks them, the summary counts them.

Each model in tests/invalid/units/ marks the lines where an error is expected with `# error: CODE`;
a file named `strict_*` is checked with `--units strict`, the others with `--units check`.
"""

import json
import os
import re
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import pytest

import pogc
from pogc import units
from pogc.language.diagnostics import PogError, render_json

MARK = re.compile(r"#\s*error:\s*(P\d{3})")
ROOT = Path(__file__).parent.parent
INVALID = Path(__file__).parent / "invalid" / "units"
GOLDEN = Path(__file__).parent / "golden" / "diagnostics" / "units"
SHIPPED_CHECKED = ("rlc", "msd", "dc_motor", "drivetrain", "duffing", "engine", "friction_drive", "ladder",
                   "pendulum", "tank_orifice")


def expected_errors(text: str) -> set[tuple[int, str]]:
    return {(number, code) for number, line in enumerate(text.splitlines(), 1) for code in MARK.findall(line)}


def mode_of(path: Path) -> str:
    return "strict" if path.stem.startswith("strict") else "check"


@pytest.mark.parametrize("path", sorted(INVALID.glob("*.pog")), ids=lambda p: p.stem)
def test_each_unit_error_is_reported_where_it_is_marked(path, update_generated):
    text = path.read_text()
    pogc.compile_source(text, path.name)  # valid apart from its units: the check is what finds the error
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, f"tests/invalid/units/{path.name}", units=mode_of(path))
    found = {(d.span.line, d.code) for d in raised.value.diagnostics if d.span is not None}
    assert found == expected_errors(text)
    rendered = {".txt": raised.value.render(), ".json": render_json(raised.value.diagnostics) + "\n"}
    for suffix, body in rendered.items():
        golden = GOLDEN / (path.stem + suffix)
        if update_generated:
            golden.parent.mkdir(parents=True, exist_ok=True)
            golden.write_text(body)
        assert golden.read_text() == body, f"{golden} differs: refresh with `pytest --update-generated`"


def test_a_misspelt_unit_gets_pints_nearest_name():
    with pytest.raises(PogError) as raised:
        pogc.compile_source((INVALID / "unknown_unit.pog").read_text(), "u.pog", units="check")
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.message == "the unit of `R`: unknown unit `Ohms`"
    assert diagnostic.hints[0].startswith("did you mean `[ohm]")


@pytest.mark.parametrize("name", SHIPPED_CHECKED)
def test_the_shipped_models_check_and_every_quantity_has_a_unit(name):
    model = pogc.load(ROOT / "models" / f"{name}.pog", units="strict")
    assert model.units is not None and model.units.quantities > 0
    assert model.units.checked == model.units.quantities and not model.units.missing


def test_the_engine_reads_the_electrical_analogy_and_its_sections_carry_watts():
    model = pogc.load(ROOT / "models" / "engine.pog", units="check")
    assert model.units.analogy == (("A", "m^3/s"),)
    # without the analogy the same units are not powers: a volt times an ampere is a W, a Pa times an A is not
    text = "\n".join(line for line in (ROOT / "models" / "engine.pog").read_text().splitlines()
                      if not line.startswith("analogy "))
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, str(ROOT / "models" / "engine.pog"), units="check")
    assert {d.code for d in raised.value.diagnostics} == {"P702"}


def test_the_units_change_no_derived_matrix():
    checked = pogc.load(ROOT / "models" / "rlc.pog", units="strict")
    plain = pogc.load(ROOT / "models" / "rlc.pog")
    assert [str(getattr(checked.space, m)) for m in "LAB"] == [str(getattr(plain.space, m)) for m in "LAB"]
    assert plain.units is None


def test_a_unit_that_is_not_si_coherent_is_counted_as_taken_as_written():
    text = (ROOT / "models" / "rlc.pog").read_text().replace("= 0.1    [H]", "= 100    [mH]")
    model = pogc.compile_source(text, "rlc_mh.pog", units="check")
    assert model.units.unconverted == (("L", "mH"),)
    assert model.units.text() == ("units: 7 of 7 quantities; 1 in mH, which pogc takes as written (it does not "
                                  "convert units yet)")


def test_pint_gives_exact_factors_and_dimensions():
    found = units.parse(["mH", "cm^3/Pa", "deg", "degC", "m^3/(s*Pa^0.5)", "1", "m^(1/2)"])
    assert found["m^(1/2)"].dimension[1] == Fraction(1, 2)
    assert found["mH"].factor == Fraction(1, 1000) and found["cm^3/Pa"].factor == Fraction(1, 10**6)
    assert found["degC"].offset == Fraction(27315, 100) and found["deg"].dimension == units.DIMENSIONLESS
    assert units.dimension_text(found["m^3/(s*Pa^0.5)"].dimension) == "m^(7/2)/kg^(1/2)"
    assert found["1"].dimension == units.DIMENSIONLESS


@pytest.mark.parametrize("text", ["9^9^9", "m^(2^80)", "m^(9*9)", "m" * 200, "m; import os", "m^1234567"])
def test_a_hostile_unit_is_refused_before_pint_sees_it(text):
    assert units.screen(text) is not None


def test_a_unit_seen_before_is_read_from_the_cache_without_pint(tmp_path):
    env = {**os.environ, "POGC_CACHE_DIR": str(tmp_path / "cache")}
    program = ("import sys; from pogc import units; u = units.parse(['kg*m^2', 'ohm']); "
               "print(u['ohm'].dimension == units.parse_one('ohm').dimension, 'pint' in sys.modules)")
    first = subprocess.run([sys.executable, "-c", program], env=env, capture_output=True, text=True, check=True)
    second = subprocess.run([sys.executable, "-c", program], env=env, capture_output=True, text=True, check=True)
    assert first.stdout.split() == ["True", "True"]
    assert second.stdout.split() == ["True", "False"]
    record = json.loads((tmp_path / "cache" / "units.json").read_text())
    assert set(record["units"]) == {"kg*m^2", "ohm"}


def test_a_tampered_cache_is_a_miss(tmp_path, monkeypatch):
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path))
    units.parse(["ohm"])
    path = tmp_path / "units.json"
    record = json.loads(path.read_text())
    record["units"]["ohm"] = [["x"], "1", "0"]
    path.write_text(json.dumps(record))
    assert units.parse(["ohm"])["ohm"].dimension[0] == 1  # asked pint again


def test_check_prints_the_summary_and_strict_fails_on_a_missing_unit():
    ok = subprocess.run([sys.executable, "-m", "pogc", "check", "--units", "check", "models/rlc.pog"], cwd=ROOT,
                        capture_output=True, text=True)
    assert ok.returncode == 0 and "units: 7 of 7 quantities" in ok.stdout
    strict = subprocess.run([sys.executable, "-m", "pogc", "check", "--units", "strict",
                             "tests/models/crank.pog"], cwd=ROOT, capture_output=True, text=True)
    assert strict.returncode == 2 and "error[P703]" in strict.stderr and "Traceback" not in strict.stderr


def test_fns_calling_fns_twice_are_inferred_once_per_argument_unit(monkeypatch):
    """A hostile chain of fns, each calling the one before twice, would be 2^N walks without the memo."""
    from pogc.language import unit_check

    levels = 24
    fns = "fn f0(x) = x\n" + "".join(f"fn f{k}(x) = f{k - 1}(x) + f{k - 1}(x)\n" for k in range(1, levels))
    text = ("model chain_of_fns\nparam L: positive = 1 [H]\ninput V: across = 1 [V]\n" + fns
            + "block i: dynamic(L, state = through) [A]\nchain { V -> (1) i (2) <- 0 }\n"
            + f"output y = f{levels - 1}(V) [V]\n")
    walks = []
    original = unit_check._Units.infer
    monkeypatch.setattr(unit_check._Units, "infer", lambda self, *a, **k: walks.append(1) or original(self, *a, **k))
    model = pogc.compile_source(text, "fns.pog", units="check")
    assert model.units.checked == model.units.quantities
    assert len(walks) < 10 * levels
