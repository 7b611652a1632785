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
from math import pi
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.golden import check_golden

import pogc
from pogc.compiler.pipeline import check_source
from pogc.ground import units
from pogc.ground.diagnostics import PogError, render_json
from pogc.running.signals import Signal

MARK = re.compile(r"#\s*error:\s*(P\d{3})")
ROOT = Path(__file__).parent.parent
INVALID = Path(__file__).parent / "invalid" / "units"
GOLDEN = Path(__file__).parent / "golden" / "diagnostics" / "units"
SHIPPED_CHECKED = tuple(sorted(p.stem for p in (ROOT / "models").glob("*.pog")))  # every one, strictly


def expected_errors(text: str) -> set[tuple[int, str]]:
    return {(number, code) for number, line in enumerate(text.splitlines(), 1) for code in MARK.findall(line)}


def mode_of(path: Path) -> str:
    return "strict" if path.stem.startswith("strict") else "check"


@pytest.mark.parametrize("path", sorted(INVALID.glob("*.pog")), ids=lambda p: p.stem)
def test_each_unit_error_is_reported_where_it_is_marked(path, update_generated):
    text = path.read_text()
    # units are read and converted by every compile; the check is what finds the others
    if not {code for _, code in expected_errors(text)} & {"P701", "P704", "P705"}:
        pogc.compile_source(text, path.name)  # valid apart from its units: the check is what finds the error
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, f"tests/invalid/units/{path.name}", units=mode_of(path))
    found = {(d.span.line, d.code) for d in raised.value.diagnostics if d.span is not None}
    assert found == expected_errors(text)
    check_golden(GOLDEN, path.stem, {".txt": raised.value.render(),
                                     ".json": render_json(raised.value.diagnostics) + "\n"}, update_generated)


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


def test_a_value_in_mh_is_converted_into_henry_and_gives_the_same_physics():
    """mH used where H is due is not an error but a conversion: the same RLC in mH derives L/1000 and runs
    exactly as the one written in H."""
    text = (ROOT / "models" / "rlc.pog").read_text()
    in_mh = text.replace("= 0.1  [H]", "= 100  [mH]")
    assert in_mh != text
    henry, milli = pogc.compile_source(text, "rlc.pog"), pogc.compile_source(in_mh, "rlc_mh.pog", units="check")
    assert milli.units.converted == (("L", "mH"),)
    assert milli.units.text() == "units: 7 of 7 quantities; 1 converted from [mH] to SI"
    L = next(p.symbol for p in milli.param_records if p.name == "L")
    assert milli.space.L.matrix[0, 0] == L / 1000
    assert next(p.default for p in milli.param_records if p.name == "L") == 100
    assert milli.space.L.matrix.xreplace(milli.defaults) == henry.space.L.matrix.xreplace(henry.defaults)
    runs = [pogc.simulate(m, "python", 0.02, 1e-4) for m in (henry, milli)]
    moved = np.ptp(runs[0].data[:, 1])
    assert moved > 0 and np.max(np.abs(runs[0].data - runs[1].data)) <= 1e-12 * moved


def test_set_and_input_values_with_a_unit_convert_into_the_declared_unit(tmp_path):
    path = tmp_path / "rl.pog"
    path.write_text('model rl\nparam L: positive = 5 [mH]\nparam R: positive = 2 [ohm]\ninput V = 1 [V]\n'
                    'block i: dynamic(L, R, state = through) [A]\nchain { V -> (1) i (2) <- 0 }\n'
                    'output i_mA = i [mA]\n')
    in_henry = pogc.load(path, L="0.005 H")
    assert next(p.default for p in in_henry.param_records if p.name == "L") == 5
    assert in_henry.conversion("V", "mV") == (Fraction(1, 1000), 0)
    with pytest.raises(PogError) as raised:
        pogc.load(path, L="5 kg")
    assert "`kg` is in kg, but `L` is declared in [mH]" in raised.value.diagnostics[0].message
    with pytest.raises(PogError) as raised:
        pogc.load(path, L="5 kOHM")  # (`kOhm` is Modelica's spelling, read as `kohm`)
    assert "did you mean `kohm`" in raised.value.diagnostics[0].message
    run = pogc.simulate(in_henry, "python", 0.05, 1e-4, signals={"V": Signal((0.0,), (0.5,))})
    # 0.5 V over 2 ohm, shown in mA: the output is converted out of SI
    assert abs(run.data[-1, run.columns.index("i_mA")] - 250) < 1e-3


@pytest.mark.parametrize("unit, why", [("mA", "a block's state"), ("degC", "offset")])
def test_a_state_in_a_scaled_unit_is_refused_with_the_si_unit_as_the_fix(unit, why):
    text = ("model m\nparam C: positive = 1 [F]\ninput I: through = 1 [A]\n"
            f"block v: dynamic(C, state = across) [V]\nchain {{ I -> (1) v (2) <- 0 }}\noutput o = v [{unit}]\n")
    if why == "offset":
        with pytest.raises(PogError) as raised:
            pogc.compile_source(text.replace("[V]\nchain", "[V]\nchain").replace(f"[{unit}]", "[degC]"), "m.pog")
        assert raised.value.diagnostics[0].code == "P705"
        return
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text.replace("across) [V]", f"across) [{unit}]").replace(f"o = v [{unit}]", "o = v [V]"),
                            "m.pog")
    [problem] = raised.value.diagnostics
    assert problem.code == "P705" and why in problem.message and "[A]" in problem.hints[0]


def test_an_instance_argument_in_litres_is_converted_into_the_parameters_cubic_metres(tmp_path):
    (tmp_path / "lib.pog").write_text(
        'subsystem tank(C: positive = 1 [m^3/Pa]) "a liquid tank"\n    port (a): through\n    port (b): across\n'
        '    block self: dynamic(C, state = across) [Pa]\n    chain { (a) self (b) }\nend\n')
    model = ('import "lib.pog" as lib\ninput q: through = 1 [m^3/s]\nblock p: lib.tank(C = VALUE)\n'
             'chain { q -> (1) p (2) <- 0 }\n')
    def energy_matrix(value):
        path = tmp_path / "m.pog"
        path.write_text(model.replace("VALUE", value))
        found = pogc.load(path, units="check")
        return found.space.L.matrix.xreplace(found.defaults)
    assert energy_matrix("2.5 [l/Pa]") == energy_matrix("0.0025") == sp.Matrix([[sp.Rational(1, 400)]])
    path = tmp_path / "m.pog"
    path.write_text(model.replace("VALUE", "2.5 [kg]"))
    with pytest.raises(PogError) as raised:
        pogc.load(path, units="check")
    assert {d.code for d in raised.value.diagnostics} == {"P702"}


def test_the_full_engine_is_written_in_degrees_and_rpm_and_checks_strictly():
    model = pogc.load(ROOT / "models" / "engine_full.pog", units="strict")
    assert {unit for _, unit in model.units.converted} == {"deg", "rpm", "bar", "deg/rpm"}
    assert model.units.checked == model.units.quantities


def test_pint_gives_exact_factors_and_dimensions():
    found = units.parse(["mH", "cm^3/Pa", "deg", "degC", "m^3/(s*Pa^0.5)", "1", "m^(1/2)"])
    assert found["m^(1/2)"].dimension[1] == Fraction(1, 2)
    assert found["mH"].factor == Fraction(1, 1000) and found["cm^3/Pa"].factor == Fraction(1, 10**6)
    assert found["degC"].offset == Fraction(27315, 100) and found["deg"].dimension == units.DIMENSIONLESS
    assert units.dimension_text(found["m^3/(s*Pa^0.5)"].dimension) == "m^(7/2)/kg^(1/2)"
    assert found["1"].dimension == units.DIMENSIONLESS


@pytest.mark.parametrize("text", ["9^9^9", "m^(2^80)", "m^(9*9)", "m" * 200, "m; import os", "m^1234567", "(kg*m^2",
                                  "kg)*(m", "kg/m^", "kg*", "m/(s*)", "m^-", "kg**"])
def test_a_hostile_unit_is_refused_before_pint_sees_it(text):
    """`kg/m^` (a mutation of `kg/m^3` the property test found) made pint's evaluator assert: a traceback."""
    assert units.screen(text) is not None
    assert isinstance(units.parse_one(text), units.UnitProblem)


def test_a_unit_seen_before_is_read_from_the_cache_without_pint(tmp_path):
    env = {**os.environ, "POGC_CACHE_DIR": str(tmp_path / "cache")}
    program = ("import sys; from pogc.ground import units; u = units.parse(['kg*m^2', 'ohm']); "
               "print(u['ohm'].dimension == units.parse_one('ohm').dimension, 'pint' in sys.modules)")
    first = subprocess.run([sys.executable, "-c", program], env=env, capture_output=True, text=True, check=True)
    second = subprocess.run([sys.executable, "-c", program], env=env, capture_output=True, text=True, check=True)
    assert first.stdout.split() == ["True", "True"]
    assert second.stdout.split() == ["True", "False"]
    (stored,) = (tmp_path / "cache").glob("units-*.json")
    record = json.loads(stored.read_text())
    assert set(record["units"]) == {"kg*m^2", "ohm"}


def test_a_tampered_cache_is_a_miss(tmp_path, monkeypatch):
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path))
    units.parse(["ohm"])
    path = units.store_path()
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
    from pogc.derivation import unit_check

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


def test_every_output_carries_the_units_and_their_readers_get_them_back(tmp_path):
    """The CSV header (read with pyarrow's defaults), the FMU's UnitDefinitions (read by fmpy) and the JSON
    state space (read by json) name the units the model declares."""
    from pogc.front.cli import main

    csv_path = tmp_path / "rlc.csv"
    assert main(["simulate", str(ROOT / "models" / "rlc.pog"), "--t-end", "0.01", "--dt", "1e-3", "--csv",
                 str(csv_path)]) == 0
    pyarrow_csv = pytest.importorskip("pyarrow.csv")
    table = pyarrow_csv.read_csv(csv_path)
    assert table.column_names[:3] == ["t [s]", "i [A]", "v [V]"] and table.column_names[-5:] == [
        "E [J]", "P_diss [W]", "P_in [W]", "W_in [J]", "W_diss [J]"]
    assert str(table.schema.field("i [A]").type) == "double" and table.num_rows == 11
    model = pogc.load(ROOT / "models" / "engine_full.pog")
    data = json.loads(pogc.generate(model, ["state-space"])["engine_full_state_space.json"])
    assert data["symbols"]["omega_m"]["unit"] == "rad/s" and data["symbols"]["alpha"]["unit"] == "deg"
    fmpy = pytest.importorskip("fmpy")
    fmu = tmp_path / "engine_full.fmu"
    fmu.write_bytes(pogc.generate(model, ["fmu"])["engine_full.fmu"])
    description = fmpy.read_model_description(str(fmu))
    defined = {u.name: u.baseUnit for u in description.unitDefinitions}
    assert (defined["rpm"].rad, defined["rpm"].s) == (1, -1) and defined["rpm"].factor == pytest.approx(pi / 30)
    assert (defined["Pa"].kg, defined["Pa"].m, defined["Pa"].s) == (1, -1, -2)
    variables = {v.name: v for v in description.modelVariables}
    assert variables["alpha"].unit == "deg" and variables["speed_rpm"].unit == "rpm"
    assert variables["pogc.E"].unit is None  # its gas chain's pseudo-power: no joules to claim


@pytest.mark.parametrize("library", ["fluid", "mechanical"])
def test_the_block_library_declares_every_parameters_unit(library):
    assert check_source((ROOT / "models" / "lib" / f"{library}.pog").read_text(), f"{library}.pog",
                             units="strict") > 0


def test_a_library_parameter_without_a_unit_is_an_error_under_strict():
    text = 'subsystem s(A: positive = 1)\n    port (a)\n    port (b)\n    block self: static(A)\n' \
           '    chain { (a) self (b) }\nend\n'
    assert check_source(text, "lib.pog") == 1
    with pytest.raises(PogError) as raised:
        check_source(text, "lib.pog", units="strict")
    [problem] = raised.value.diagnostics
    assert problem.code == "P703" and (problem.span.line, problem.span.column) == (1, 13)


def test_the_command_line_converts_values_with_units_and_refuses_the_wrong_dimension(tmp_path, capsys):
    """As a user types it: `--set` and `--input` with a unit, cold and then warm (a warm start cannot convert,
    so a value with a unit takes the cold path and gives the same rows)."""
    from pogc.front.cli import main

    model = tmp_path / "rl.pog"
    model.write_text('model rl\nparam L: positive = 5 [mH]\nparam R: positive = 2 [ohm]\ninput V = 1 [V]\n'
                     'block i: dynamic(L, R, state = through) [A]\nchain { V -> (1) i (2) <- 0 }\n')
    tables = []
    for _ in range(2):
        out = tmp_path / "run.csv"
        assert main(["simulate", str(model), "--t-end", "0.05", "--dt", "1e-4", "--set", "R=2000 mohm",
                     "--input", "V=500 mV", "--csv", str(out)]) == 0
        tables.append(out.read_text())
    assert tables[0] == tables[1]
    out = tmp_path / "bracketed.csv"  # the unit in brackets, as a model writes it: the same run
    assert main(["simulate", str(model), "--t-end", "0.05", "--dt", "1e-4", "--set", "R=2000 [mohm]",
                 "--input", "V=500 [mV]", "--csv", str(out)]) == 0
    assert out.read_text() == tables[0]
    rows = tables[0].splitlines()
    assert rows[0].startswith("t [s],i [A]") and float(rows[-1].split(",")[1]) == pytest.approx(0.25, rel=1e-4)
    capsys.readouterr()
    assert main(["check", str(model), "--set", "L=5 kg"]) == 2
    err = capsys.readouterr().err
    assert "error[P502]" in err and "`kg` is in kg, but `L` is declared in [mH]" in err and "Traceback" not in err
    assert main(["simulate", str(model), "--t-end", "0.01", "--dt", "1e-4", "--input", "V=5 m"]) == 2
    assert "`m` is in m, but `V` is declared in [V]" in capsys.readouterr().err


# ---- a change of units changes no physics -------------------------------------------------------------

_PARAM_LINE = re.compile(r"^(param\s+\w+\s*:\s*\w+\s*=\s*)([0-9.eE+-]+)(\s+\[)([^\]]+)(\].*)$", re.M)
_PREFIXES = ("m", "k", "u", "M")
RESCALED = ("rlc", "msd", "dc_motor", "drivetrain", "pendulum", "duffing", "ladder", "engine", "tank_orifice",
            "friction_drive")


def _rescaled_unit(unit: str, prefix: str) -> str | None:
    """The unit with an SI prefix on its leading symbol (`N*s/m` -> `kN*s/m`, `kg*m^2` -> `g*m^2`), or None."""
    if unit.startswith("kg"):
        return "g" + unit[2:]
    head = re.match(r"[A-Za-z]+", unit)
    if head is None or head.group() in ("rad", "deg", "rpm") or len(head.group()) > 3 and head.group() != "ohm":
        return None
    candidate = prefix + unit
    return candidate if isinstance(units.parse_one(candidate), units.Unit) else None


def _rescale(text: str, choices: list[int]) -> tuple[str, int]:
    """Every `param NAME: sign = VALUE [UNIT]` written in another unit of its dimension, its value converted
    (exactly, as a decimal with 17 digits)."""
    changed = 0

    def one(match: re.Match) -> str:
        nonlocal changed
        new_unit = _rescaled_unit(match.group(4), _PREFIXES[choices[changed % len(choices)] % len(_PREFIXES)])
        if new_unit is None:
            return match.group(0)
        old, new = units.parse_one(match.group(4)), units.parse_one(new_unit)
        value = Fraction(match.group(2)) * old.factor / new.factor
        changed += 1
        return f"{match.group(1)}{float(value)!r}{match.group(3)}{new_unit}{match.group(5)}"
    return _PARAM_LINE.sub(one, text), changed


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(RESCALED), choices=st.lists(st.integers(0, 3), min_size=1, max_size=6))
def test_a_model_rescaled_into_other_units_gives_the_same_trajectories(name, choices):
    """Every parameter of a shipped model written in another unit (mH for H, kN*s/m for N*s/m, g*m^2 for
    kg*m^2), its value converted: the equations read the same SI values, so the states (in SI) and the
    outputs (in their own units) are those of the original, to rounding of the range they sweep."""
    path = ROOT / "models" / f"{name}.pog"
    text = path.read_text()
    rescaled, changed = _rescale(text, choices)
    assert changed > 0 and rescaled != text
    runs = []
    for source in (text, rescaled):
        model = pogc.compile_source(source, str(path), units="check")
        runs.append(pogc.simulate(model, "python", 0.02, 1e-4, "rk4"))
    original, other = runs
    assert original.columns == other.columns
    ranges = np.ptp(original.data, axis=0)
    assert ranges[1:len(model.z) + 1].max() > 0  # the states moved
    # rounding: a parameter's value converted and back is a few ulps off, so a column may differ by ulps of
    # its size (the engine's E, 1.6e4 J, sweeps 8e-5 J in 20 ms) besides 1e-9 of what it sweeps
    allowed = 1e-9 * ranges + 1e-13 * np.abs(original.data).max(axis=0)
    assert np.all(np.abs(original.data - other.data) <= allowed)


def test_the_diagrams_name_each_states_signal_with_its_unit():
    model = pogc.load(ROOT / "models" / "rlc.pog")
    files = pogc.generate(model, ["simulink", "xcos"])
    assert re.search(r'Line \{\s+Name\s+"i \[A\]"\s+SrcBlock\s+"i"', files["rlc.mdl"])
    assert "set_param(pogc_ports.Outport(1), 'Name', 'v [V]');" in files["rlc_build.m"]
    assert 'value="i [A]"' in files["rlc.xcos"] and 'value="v [V]"' in files["rlc.xcos"]


@pytest.mark.parametrize("name", ["rlc", "msd", "dc_motor", "tank_orifice", "pendulum"])
def test_a_rescaled_model_has_the_same_equilibrium_and_the_gradient_method_the_same_balance(name):
    """#32's property for declared units: the parameters written in other units (values converted) give the
    same operating point and the same class of energy-balance residual for the discrete gradient."""
    path = ROOT / "models" / f"{name}.pog"
    text = path.read_text()
    rescaled, changed = _rescale(text, [1, 0, 2, 3])
    assert changed > 0
    points, residuals = [], []
    for source in (text, rescaled):
        model = pogc.compile_source(source, str(path))
        points.append(pogc.equilibrium(model))
        run = pogc.simulate(model, "python", 0.05, 1e-3, "gradient")
        energy, supplied, dissipated = (run.column(c) for c in ("E", "W_in", "W_diss"))
        moved = max(np.ptp(energy), np.abs(supplied).max(), np.abs(dissipated).max())
        residuals.append(abs(energy[-1] - energy[0] - supplied[-1] + dissipated[-1]) / moved)
    first, second = points
    assert first.states.keys() == second.states.keys() and first.stability == second.stability
    for state, value in first.states.items():
        assert second.states[state] == pytest.approx(value, rel=1e-9, abs=1e-12 * (1 + abs(value)))
    assert max(residuals) < 1e-8  # the gradient method's balance (exact to its Newton tolerance), in both


@pytest.mark.parametrize("value, written", [("5", True), ("2 * pi / 3", True), ("sqrt(2) * n", True),
                                            ("[2 * k for k in range(n)]", True), ("2 * L", False),
                                            ("[k * L for k in range(n)]", False), ("f(2)", False)])
def test_a_value_of_numbers_is_written_in_its_unit_and_one_of_quantities_is_computed(value, written):
    """The rule that decides whether a declaration's value is a magnitude in its unit (`5 [mH]`) or a
    quantity computed in SI and shown in the unit (`2 * L [mH]`)."""
    from pogc.semantics.values import numbers_only
    from pogc.source.syntax import parse

    (let,) = parse(f"let a = {value}\n", "t.pog").statements
    assert numbers_only(let.value, {"n"}) is written


@pytest.mark.parametrize("document", ["README.md", "docs/language.md"])
def test_the_documented_models_compile_and_check_their_units(document):
    """A whole model shown in the docs is one a user may paste: it compiles, and its units check (the README's
    RLC wrote `[Ohm]`, which is P701 since units are read by every compile)."""
    blocks = re.findall(r"```pog\n(.*?)```", (ROOT / document).read_text(), re.S)
    models = [block for block in blocks if block.startswith("model ")]
    assert models
    for text in models:
        assert pogc.compile_source(text, "doc.pog", units="check").units.checked > 0


@pytest.mark.parametrize("modelica, pint_spelling", [("N.m", "N*m"), ("m/s2", "m/s^2"), ("kg.m2", "kg*m^2"),
                                                     ("s-1", "1/s"), ("Ohm", "ohm"), ("kOhm", "kohm"),
                                                     ("m3/s", "m^3/s")])
def test_modelica_unit_strings_read_as_pints_spelling(modelica, pint_spelling):
    """#49 item 4, in part: the field's convention (Modelica, FMI) beside pint's: the same dimension and factor,
    the text kept as the user wrote it."""
    from pogc.ground.units import parse

    found = parse([modelica, pint_spelling])
    assert found[modelica].text == modelica
    assert (found[modelica].dimension, found[modelica].factor) == (found[pint_spelling].dimension,
                                                                 found[pint_spelling].factor)
